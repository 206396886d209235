#pragma once
/// `dilatancy-sim damping-study`: for damping-dominated scenes (ζ ≫ 1, SPEC §6, issue 4), is
/// the explicit half-step Verlet with the grain step split into n sub-steps, or the ARKODE IMEX
/// integrator with the damping implicit (imex_grains.hpp), cheaper at equal error?
///
/// The scene: a small sheared packing (the built-in scene with N = 300, Lx = 8, U = 14, as
/// tests/regression/scenes/small_shear.toml), prepared once at γ' = 10 and kept in DIR/prepared;
/// then, per studied γ', a warm-up of the shear at that γ' (sub-stepped far inside the explicit
/// limit) so the comparison starts from a sheared, damping-dominated state. From that state
/// every integrator runs the same horizon T; the error is the short-horizon trajectory error at
/// T against a reference (half-step Verlet at Δt/n_ref): RMS and max over grains of the
/// minimum-image position difference, and the piston's |ΔY|. The cost is the run's CPU time on
/// one core (so that other load on a shared machine does not count; wall time is kept too) and
/// the number of passes over the contact list (force evaluations: one per Verlet step, one per
/// f_E, f_I or Jacobian product for ARKODE). "Equal error": for each sub-stepped run, the IMEX
/// cost at the same RMS error, interpolated (log–log) along the IMEX runs' Pareto front.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace dilatancy::dynamics {

struct DampingStudyOptions {
  bool quick = false;               // fewer settings, shorter horizon (a CI smoke test)
  std::filesystem::path out;        // DIR for damping_study.{md,h5,png} and the prepared state
  std::vector<std::string> overrides;  // --set table.key=value on the base scene
  std::function<void(const std::string&)> log;  // progress lines (stderr), may be empty
};

/// One integrator setting on one scene.
struct StudyRun {
  std::string family;      // "substep" (half-step Verlet at Δt/n) or "imex" (ARKODE)
  std::string label;       // e.g. "HS n=4", "ark324 rtol=1e-05", "ars222 h=dt/2"
  std::string method;      // half_step_verlet, ark324, ark436, ars222
  double parameter = 0.0;  // n, rtol, or the fixed step [τ]
  bool completed = false;  // reached T with a finite state and an error below 1 σ1
  std::string failure;     // why not, when not
  double error_rms = 0.0;     // [σ1] RMS over grains of |r_i − r_i,ref| at T
  double error_max = 0.0;     // [σ1] max over grains
  double error_piston = 0.0;  // [σ1] |Y − Y_ref| at T
  double cpu_seconds = 0.0;   // CPU time of the run (the cost compared)
  double wall_seconds = 0.0;
  std::int64_t force_passes = 0;
  std::int64_t steps = 0;  // Verlet sub-steps, or ARKODE's accepted internal steps
  // ARKODE only (0 for sub-stepping):
  std::int64_t explicit_evaluations = 0, implicit_evaluations = 0, jacobian_products = 0;
  std::int64_t linear_iterations = 0, nonlinear_iterations = 0, error_test_failures = 0;
};

/// The IMEX cost at the error of one sub-stepped run.
struct EqualErrorRow {
  std::string substep_label;
  double error = 0.0;              // the sub-stepped run's RMS error [σ1]
  double substep_seconds = 0.0, substep_passes = 0.0;  // CPU seconds, force passes
  bool imex_reached = false;       // some IMEX run is at least this accurate
  double imex_seconds = 0.0, imex_passes = 0.0;  // interpolated on the IMEX Pareto front
  [[nodiscard]] double ratio_seconds() const { return imex_seconds / substep_seconds; }
  [[nodiscard]] double ratio_passes() const { return imex_passes / substep_passes; }
};

struct StudyScene {
  double gamma = 0.0;                 // γ'
  double zeta_grain_grain = 0.0, zeta_grain_wall = 0.0;
  double dt_crit_grain_grain = 0.0, dt_crit_grain_wall = 0.0;  // one contact, SPEC §6
  double contacts_per_grain = 0.0;    // 2 × contacts / N at the start of the horizon
  std::int64_t warmup_substeps = 0;   // n of the warm-up
  std::int64_t substeps_single_contact = 0;  // ceil(Δt / Δt_crit) of the grain–grain class
  std::int64_t substeps_min_completed = 0;   // smallest n that completed (0: none)
  std::int64_t substeps_auto = 0;  // what a run chooses itself (integrator.substeps = 0)
  std::string reference_label;
  double reference_self_error = 0.0;  // RMS |ref(n_ref) − ref(n_ref/2)|: the reference's own error
  std::vector<StudyRun> runs;
  std::vector<EqualErrorRow> comparison;
};

struct DampingStudyResult {
  std::int64_t N = 0;
  double Lx = 0.0, U = 0.0, k = 0.0, dt = 0.0;
  double horizon = 0.0, warmup = 0.0;  // [τ]
  bool quick = false;
  std::string prepared_file;
  std::vector<StudyScene> scenes;
};

/// Prepares (or reuses) the packing and runs every setting. Throws core::ConfigError for bad
/// overrides; integrator failures are results (completed = false), not errors.
[[nodiscard]] DampingStudyResult run_damping_study(const DampingStudyOptions& options);

[[nodiscard]] std::string damping_study_table(const DampingStudyResult& result);
[[nodiscard]] std::string damping_study_json(const DampingStudyResult& result);
[[nodiscard]] std::string damping_study_markdown(const DampingStudyResult& result,
                                                 const std::string& command_line);
/// DIR/damping_study.md and DIR/damping_study.h5, each written atomically; then the
/// work-precision plot DIR/damping_study.png (engine/plots/damping_study.py). Returns the
/// plot's error message, empty when it was drawn (the .md and .h5 are complete either way).
std::string write_damping_study(const DampingStudyResult& result, const std::filesystem::path& folder,
                                const std::string& command_line);

}  // namespace dilatancy::dynamics
