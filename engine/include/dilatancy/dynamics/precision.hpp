#pragma once
/// The measurements of the work-precision study (SPEC §6, issue 4; `dilatancy-sim precision`,
/// docs/numerics.md "Error against run time"): for each stepper family the error of three
/// tiers against its cost (wall time and force evaluations).
///
///   Tier 1  two disks head-on (Hookean, the scene's k'): the restitution e against the
///           closed form of SPEC §7 (contact::PairClass), worst of several contact phases
///           within a step, for γ' = 0, 1, 10, 100.
///   Tier 2  the trajectory of the sheared scene over a short horizon T2 (chosen where a
///           perturbation is not yet amplified much, measured here): max over grains of the
///           position error and the piston's Y error against a reference of the same family
///           at Δt_min / 16 (dopri5: its tightest tolerance / 100), for the scene's γ'
///           ("damped") and for γ' = 0 ("elastic", where McLachlan applies).
///   Tier 3  long sheared runs through dynamics::run_scene (the user's path): the
///           energy-balance residual and the δ series, whose mean and error bar the caller
///           computes (fitting library), for the two Verlet steppers and the SUNDIALS piston.
///
/// Stepper families: the engine's half_step_verlet and odeint's velocity_verlet (through
/// Simulation, as in a run), odeint's runge_kutta4, the controlled runge_kutta_dopri5
/// (controlled_runge_kutta with an absolute tolerance on positions [σ1] and velocities [σ1/τ],
/// relative 0: a relative tolerance would weigh a grain's position by its distance from the
/// origin), and symplectic_rkn_sb3a_mclachlan for γ' = 0 only (precision_systems.hpp).
/// The SUNDIALS piston (piston/cvode_piston.hpp) is measured with the half-step grains at
/// several CVODE tolerances (tier 2) and at its defaults through run_scene (tier 3).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "dilatancy/scene/scene_config.hpp"

namespace dilatancy::dynamics {

/// What to measure. Time steps are factors of the scene's integrator.dt (1e-4 by default).
struct PrecisionPlan {
  bool quick = false;
  // Tier 1
  std::vector<double> restitution_gammas{0.0, 1.0, 10.0, 100.0};
  std::vector<double> restitution_dt_factors{4.0, 2.0, 1.0, 0.5, 0.25};
  std::vector<double> restitution_tolerances{1e-4, 1e-6, 1e-8, 1e-10};  // dopri5 (abs)
  int contact_phases = 32;  // contact onsets spread uniformly over one step (docs/numerics.md: 32)
  // Tier 2
  std::vector<double> trajectory_dt_factors{4.0, 2.0, 1.0, 0.5, 0.25};
  int reference_divisor = 16;                                          // Δt_ref = Δt_min / 16
  std::vector<double> trajectory_tolerances{1e-3, 1e-5, 1e-7};  // dopri5 (abs)
  double dopri5_reference_factor = 1e-2;  // reference tolerance = tightest × this
  std::vector<double> horizon_candidates{0.2, 0.1, 0.05, 0.025};      // [τ]
  /// Largest amplification of a perturbation accepted at T2. Measured on the default scene: a
  /// random 1e-9 displacement grows ~linearly (the contact network's elastic response: ×20 at
  /// 0.05), then exponentially (e-folding ≈ 0.015 τ: ×1e3 at 0.1, ×3e5 at 0.2, saturating
  /// near 0.3); the limit keeps T2 in the first regime.
  double chaos_limit = 50.0;
  double chaos_duration = 0.25;  // [τ] of the divergence record
  std::vector<double> cvode_rtols{1e-4, 1e-6, 1e-8, 1e-10};  // atol_y = 1e-4 rtol, atol_ẏ = 1e-2 rtol
  // Tier 3. The half-step run at the scene's Δt runs longer: it also gives the statistics and
  // the tier-2 state; every run is compared at long_duration (its energy residual then, its
  // ⟨δ⟩ over its own steady part). About 2 minutes of one core for the default scene.
  double statistics_duration = 100.0;  // [τ]
  double long_duration = 60.0;         // [τ]
  std::vector<double> long_half_step_factors{4.0, 2.0};  // beside the statistics run (factor 1)
  std::vector<double> long_velocity_verlet_factors{4.0, 2.0, 1.0};
  std::vector<double> long_sundials_factors{1.0};
};

/// The default report (the built-in scene in about 8 minutes on one core) and the CI version.
[[nodiscard]] PrecisionPlan full_precision_plan();
[[nodiscard]] PrecisionPlan quick_precision_plan();

/// Tier 1: one (stepper, γ', Δt or tolerance) over `contact_phases` collisions.
struct RestitutionResult {
  std::string stepper;
  double gamma = 0.0;           // γ'
  double dt = 0.0;              // fixed step [τ]; 0 for dopri5
  double tolerance = 0.0;       // dopri5 absolute tolerance; 0 for fixed steps
  bool applicable = true;       // false: McLachlan with γ' > 0 (not run)
  double e_exact = 0.0;         // SPEC §7 closed form, m_eff = 1/2
  double error_max = 0.0;       // max over phases |e − e_exact|
  double error_mean = 0.0;      // mean over phases of e − e_exact (signed: the bias)
  double steps_per_contact = 0.0;     // t_c / Δt (fixed steps) or accepted steps in contact
  double force_evaluations = 0.0;     // per collision, mean over phases
  double wall_seconds = 0.0;          // per collision, mean over phases
};

/// Tier 2: one run over the horizon from the common sheared state.
struct TrajectoryResult {
  std::string group;     // "damped" (the scene's γ') or "elastic" (γ' = 0)
  std::string stepper;   // family
  std::string piston;    // "explicit" or "sundials"
  double dt = 0.0;       // [τ]; for dopri5 the mean accepted step
  double tolerance = 0.0;  // dopri5 abs tolerance or CVODE rtol; 0 otherwise
  bool is_reference = false;
  std::string reference;   // the run this one is compared with
  double position_error = 0.0;  // max_i |r_i − r_i,ref| (minimum image in x) [σ1]
  double position_error_rms = 0.0;  // sqrt(mean_i |r_i − r_i,ref|²) [σ1]: a smoother measure
  double piston_error = 0.0;    // |Y − Y_ref| [σ1]
  double wall_seconds = 0.0;
  double cpu_seconds = 0.0;        // process CPU time (the machine may be shared)
  int timing_repeats = 1;          // runs shorter than 0.2 s: best of this many repeats
  std::int64_t force_evaluations = 0;
  std::int64_t steps = 0;          // accepted steps
  std::int64_t rejected_steps = 0; // dopri5
  std::int64_t rebuilds = 0;       // Verlet-list rebuilds
  std::int64_t cvode_steps = 0;    // internal BDF steps (SUNDIALS piston)
  std::vector<double> q;           // final positions (engine layout), for comparisons
};

/// How fast the sheared state amplifies a perturbation (the limit of tier 2's horizon).
struct ChaosCheck {
  double perturbation = 0.0;      // initial max_i |Δr_i| [σ1] (random, every grain)
  std::vector<double> time;       // [τ] since the common state
  std::vector<double> divergence; // max_i |Δr_i| [σ1]
  double horizon = 0.0;           // T2 chosen
  double amplification = 0.0;     // divergence(T2) / perturbation
  bool within_limit = true;       // false: even the shortest candidate exceeds chaos_limit
  double e_folding_time = 0.0;    // of the divergence over [T2, T2 + 0.1] [τ] (0: not growing)
};

/// Distance between two references of tier 2 (they approximate the same trajectory).
struct ReferenceComparison {
  std::string group, first, second;
  double position_difference = 0.0;  // [σ1]
  double piston_difference = 0.0;    // [σ1]
};

/// Tier 3: one long sheared run.
struct LongRunResult {
  std::string stepper;   // "half_step_verlet" or "velocity_verlet"
  std::string piston;    // "explicit" or "sundials" (CVODE defaults)
  double dt = 0.0;
  double duration = 0.0;          // [τ]
  double sample_dt = 0.0;         // δ sampling [τ]
  std::vector<double> delta;      // δ(t) samples from t = 0 [σ1]
  std::vector<double> energy_residual_series;  // E(t) − E(0) − ∫(P_in − D) at the same samples
  std::vector<double> dissipated_series;       // ∫ D dt at the same samples
  double rest_height = 0.0;       // Ly(0) [σ1]
  double energy_residual = 0.0;   // E(T) − E(0) − ∫(P_in − D) dt [m g σ1]
  double dissipated = 0.0;        // ∫ D dt [m g σ1]
  double wall_seconds = 0.0;      // of the shear phase
  double cpu_seconds = 0.0;       // process CPU time of the whole run_scene call
  double steps_per_second = 0.0;
  std::filesystem::path file;     // the run file (kept)
};

struct PrecisionMeasurements {
  std::size_t grains = 0;
  double scene_dt = 0.0;
  double gamma = 0.0;             // the scene's γ' (resolved)
  double k = 0.0;                 // k'
  std::string law;
  double state_time = 0.0;        // tier 2 starts from the long reference run's end (t) [τ]
  double horizon = 0.0;           // T2 [τ]
  std::vector<RestitutionResult> restitution;
  ChaosCheck chaos;
  std::vector<TrajectoryResult> trajectory;
  std::vector<ReferenceComparison> references;
  std::vector<LongRunResult> long_runs;
  double prepare_seconds = 0.0;   // preparation (or reading it back)
};

struct PrecisionContext {
  std::filesystem::path out_dir;  // runs/ and prepared/ go below it
  std::string command_line;
  /// Progress lines (stderr in the tool); may be empty.
  std::function<void(const std::string&)> log;
};

/// Runs the three tiers on the validated scene (it needs a free piston and a shear; ConfigError
/// otherwise). Throws what run_scene throws; NumericalError if a stepper goes non-finite.
[[nodiscard]] PrecisionMeasurements measure_precision(const scene::SceneConfig& scene,
                                                      const PrecisionPlan& plan,
                                                      const PrecisionContext& context);

/// Tier 1 for one stepper family ("half_step_verlet", "velocity_verlet", "runge_kutta4",
/// "dopri5", "mclachlan"): Hookean k', γ', two unit-mass disks of diameter 1 meeting head-on
/// at relative speed 1, the contact starting at `phases` evenly spread fractions of a step.
/// `step` is Δt, or the absolute tolerance for dopri5. Throws ConfigError for an unknown
/// family or McLachlan with γ' > 0.
[[nodiscard]] RestitutionResult measure_restitution(const std::string& stepper, double k,
                                                    double gamma, double step, int phases);

/// Least-squares slope of log(error) against log(h) over the points with error > 0
/// (h: Δt or tolerance); 0 when fewer than two such points.
[[nodiscard]] double observed_order(std::span<const double> h, std::span<const double> error);

/// The nominal order of a family (for forces smooth in q and v): 2, 2, 4, 5, 4.
[[nodiscard]] int nominal_order(const std::string& stepper);

/// The families in report order.
[[nodiscard]] const std::vector<std::string>& stepper_families();

}  // namespace dilatancy::dynamics
