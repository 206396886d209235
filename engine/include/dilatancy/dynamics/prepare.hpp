#pragma once
/// The preparation protocol of SPEC §2, and the scene geometry every run starts from.
///   1. N disks placed at random without overlap (area fraction prepare.insert_area_fraction),
///      species mixed, zero gravity, at rest.
///   2. The piston pushed down (prescribed speed, slowing as the force on it grows) with a mild
///      global drag until the contact force on it reaches P0·Lx.
///   3. Gravity on, the piston free under P·Lx + M·g, a stronger drag, until at rest: kinetic
///      energy per grain < prepare.rest_kinetic_energy and |Ẏ| < prepare.rest_piston_speed.
///   4. Ly(0) := Y. The state is kept in a file keyed by every parameter it depends on, so a
///      second run with the same preparation (a sweep over U) reuses it.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <random>
#include <string>

#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/scene/scene_config.hpp"

namespace dilatancy::dynamics {

/// The random numbers of a scene, drawn in a fixed order from one seed: bottom row, top row,
/// species, insertion. Integers are mapped with our own code (not std distributions), so a
/// seed gives the same scene with any standard library.
class SceneRandom {
 public:
  explicit SceneRandom(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1) from the top 53 bits.
  double uniform() noexcept { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform integer in [0, n).
  std::size_t index(std::size_t n) noexcept {
    return static_cast<std::size_t>(uniform() * static_cast<double>(n));
  }
  std::mt19937_64& engine() noexcept { return engine_; }

 private:
  std::mt19937_64 engine_;
};

/// Grains (radius, species, mass), box, walls, piston constants from the scene; explicit grains
/// as listed, otherwise N grains with round(N·fraction_large) large ones in random order.
/// Gravity, load and U are the shear phase's; the preparation changes them for its phases.
[[nodiscard]] SceneGeometry build_geometry(const scene::SceneConfig& scene, SceneRandom& random);

/// Random sequential insertion without overlap above the bottom wall (area fraction
/// `area_fraction` of the region grains occupy); returns q (with the piston tail, the piston
/// just above the top grain when the scene has one) and sets v to zeros.
[[nodiscard]] state::Coords insert_grains(const SceneGeometry& geometry, double area_fraction,
                                          SceneRandom& random);

/// The preparation renumbers the grains into cell order (Simulation::set_sort_every) at its first
/// list rebuild and every this many after it, whatever integrator.sort_every says, so that one
/// prepared state serves runs of any sort_every. The random insertion leaves the grains in random
/// order, and with every thread's grains spread over all of q, v and a a two-thread step of
/// N = 4000 took 2.5x as long (one thread: 0-10 % longer; docs/performance.md, "Session 7").
/// The state is returned in the scene's grain ids. Part of the preparation key: the cadence
/// changes the bits.
inline constexpr std::int64_t kPreparationSortEvery = 10;

/// Raised whenever a change of the engine alters the bits a preparation produces (the order of
/// its sums, the force kernel's arithmetic), so that packings prepared before are not reused;
/// part of the preparation key. 2 (session 7): the grains in cell order, and unit normals as
/// (dx, dy) · (1 / r).
inline constexpr int kPreparationRevision = 2;

struct PreparedState {
  state::Coords q, v;          // at rest, with the piston tail
  double rest_height = 0.0;    // Ly(0) = Y at rest [σ1]
  double prepare_time = 0.0;   // simulated time the preparation took
  double compress_time = 0.0;  // … of which the compression (step 2)
  std::int64_t steps = 0;
  bool reused = false;         // read from the cache rather than computed
  std::filesystem::path file;  // where it is kept
};

/// The text every prepared state depends on (TOML of the relevant tables), and its file name.
[[nodiscard]] std::string preparation_key(scene::SceneConfig scene);
[[nodiscard]] std::filesystem::path preparation_file(const std::filesystem::path& folder,
                                                     const std::string& key);

/// Reads a prepared state whose stored key equals `key`; nullopt when absent or different.
[[nodiscard]] std::optional<PreparedState> load_prepared(const std::filesystem::path& file,
                                                         const std::string& key,
                                                         const SceneGeometry& geometry);
void save_prepared(const std::filesystem::path& file, const std::string& key,
                   const PreparedState& state, const SceneGeometry& geometry);

/// Progress of a long phase: (phase name, simulated time, a figure to show).
using ProgressCallback = std::function<void(std::string_view, double, double)>;

/// True once SIGINT/SIGTERM arrived (see run.hpp install_stop_handlers).
[[nodiscard]] bool stop_requested() noexcept;

}  // namespace dilatancy::dynamics
