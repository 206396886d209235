#pragma once
/// A whole run of `dilatancy-sim run`: the scene's initial state (explicit grains, insertion,
/// or the preparation of SPEC §2, reused from its file when it exists), then the shear at U
/// with the observables of SPEC §3 sampled into the run's HDF5 file, checkpoints, and resume.
/// The law and the stepper are chosen here, once (STYLE P2), by std::visit.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "dilatancy/scene/scene_config.hpp"

namespace dilatancy::dynamics {

struct RunOptions {
  std::filesystem::path out;  // RUN.h5; RUN.h5.partial while running, RUN.h5.checkpoint beside
  bool resume = false;        // continue from RUN.h5.checkpoint if there is one
  bool progress = false;      // a progress line on stderr
  bool force = false;         // run a scene the stability check refuses (dynamics/stability.hpp)
  std::string command_line;
  /// Called with lines of text to print at start (the resolved scene and derived numbers).
  std::function<void(const std::string&)> report;
};

/// One plateau of the hysteresis protocol (shear.ramp): ⟨δ⟩ over the plateau's second half, so
/// that the transient after the change of U is left out.
struct RampPlateau {
  double U = 0.0;
  int direction = 0;          // +1 U went up into this plateau, −1 down, 0 the first one
  double t_start = 0.0, t_end = 0.0;
  double mean_delta = 0.0;        // [σ1]
  double mean_delta_error = 0.0;  // standard error from 10 blocks, as the run's
  std::int64_t samples = 0;       // samples averaged
};

/// A U visited on the way up and again on the way down: the two branches' ⟨δ⟩ compared.
struct HysteresisPair {
  double U = 0.0;
  std::size_t up = 0, down = 0;  // plateau indices
  double difference = 0.0;       // ⟨δ⟩_down − ⟨δ⟩_up [σ1]
  double error = 0.0;            // sqrt(e_up² + e_down²), the plateaus taken as independent
};
/// For every plateau reached going down (direction −1), the latest earlier plateau at the same
/// U reached going up or the first one (direction ≥ 0), if any.
std::vector<HysteresisPair> hysteresis_pairs(const std::vector<RampPlateau>& plateaus);

struct RunSummary {
  std::filesystem::path file;
  std::int64_t grains = 0;
  bool has_piston = false;        // δ and Ly(0) mean something only with a piston
  double rest_height = 0.0;       // Ly(0) [σ1]
  double mean_delta = 0.0;        // ⟨δ⟩ over the second half of the run [σ1]
  double mean_delta_error = 0.0;  // its standard error from 10 blocks (crude; see fitting/)
  std::int64_t averaged_samples = 0;
  double final_time = 0.0;
  std::int64_t steps = 0;          // steps of the shear phase
  double wall_seconds = 0.0;       // of the shear phase in this process
  double steps_per_second = 0.0;
  double energy_residual = 0.0;    // E(T) − E(0) − ∫(power in − dissipated) dt
  double dissipated = 0.0;         // ∫ dissipated power dt
  double work_in = 0.0;            // ∫ (power of the drive + power of the load) dt
  bool prepared_reused = false;
  std::filesystem::path prepared_file;
  double prepare_seconds = 0.0;
  bool resumed = false;
  bool interrupted = false;        // stopped by SIGINT/SIGTERM after a checkpoint
  std::int64_t substeps = 1;       // grain sub-steps per integrator.dt (stability check)
  std::string piston_integrator;   // "explicit", "sundials" or "none", as resolved
  std::int64_t stability_warnings = 0;
  std::vector<RampPlateau> ramp;   // empty unless shear.ramp is set
};

/// Runs the scene (already validated by scene::load_scene). Throws core::ConfigError,
/// NumericalError or IoError with a message naming what failed.
RunSummary run_scene(scene::SceneConfig& scene, const RunOptions& options);

/// The resolved scene as TOML, followed by its stability report (dynamics/stability.hpp) as
/// comments.
std::string describe_scene(scene::SceneConfig& scene);

/// SIGINT/SIGTERM make a running run_scene write a checkpoint and return (interrupted).
void install_stop_handlers();

}  // namespace dilatancy::dynamics
