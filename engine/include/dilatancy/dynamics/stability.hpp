#pragma once
/// Will this scene run? The explicit stability and overlap figures of SPEC §6, per pair class,
/// from the scene alone (before any step), and the decisions that follow from them: how many
/// sub-steps the grains need, whether the piston goes to SUNDIALS, and what is refused.
/// `dilatancy-sim check` prints this report; every run stores it (/parameters/stability_*)
/// and stops before its first step when the report refuses the scene (unless forced).
///
/// The estimates (docs/numerics.md, "Stability check"):
/// - A Hookean pair class (m_eff, k, γ) alone is stable for Δt < Δt_crit = 2(sqrt(1+ζ²) − ζ)/ω0
///   (contact::PairClass::critical_time_step). With z contacts per grain the stiffness matrix K
///   has λ_max = c·k/m_eff with c ≤ z (Gershgorin: each grain's row holds 2z blocks of norm
///   k/m; c = z for a straight chain) and c ≈ z/2 for contacts spread evenly in angle
///   (Σ n nᵀ = (z/2) I); with the same γ/k in every contact the damping matrix is proportional
///   to K, so the fastest mode has ω = sqrt(c)·ω0 and ζ = sqrt(c)·ζ0. We use c = z/2
///   (kIsotropicModeShare), z the measured largest coordination when a packing exists, else
///   the geometric largest number of disks that can touch one. Measured (docs/numerics.md):
///   a prepared N = 300 packing at Δt = 1e-4 without sub-steps runs at γ' = 6e3 and fails at
///   1e4; c = z/2 = 3.5 puts the limit at 5.7e3, the Gershgorin c = 7 at 2.9e3.
/// - Hertz: the tangent stiffness 1.5 k' sqrt(R ξ) and damping γ' sqrt(R ξ) at the largest
///   overlap ξ expected (below), in the same formulas.
/// - Overlaps: the static one at the floor, where the largest contact force is taken as
///   kForceSpread × the mean force per floor contact (N m g + P Lx + M g)/(Lx/d̄); the impact
///   one at speed U (the shear's relative speed): Hooke ξ = U/ω0, Hertz
///   ξ = (5 m_eff U²/(4 k' sqrt R))^(2/5) (energy conservation, damping neglected: an upper bound).
/// - The piston: n_c ≈ Lx/d̄ contacts in parallel against its mass, ω_p = sqrt(n_c k/M),
///   ζ_p = n_c (γ/2) / (2 sqrt(n_c k M)); its explicit Δt_crit is the damped formula with those.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/core/parameter.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/scene/scene_config.hpp"

namespace dilatancy::dynamics {

/// Δt/Δt_crit above which the check warns (a quarter of the stability margin is gone: the
/// damped Verlet error grows fast as the limit nears).
inline constexpr double kStabilityWarnFraction = 0.5;
/// c/z of the fastest mode (see above): contacts spread evenly in angle.
inline constexpr double kIsotropicModeShare = 0.5;
/// Δt/Δt_crit above which the explicit step diverges: refused, or sub-stepped when
/// integrator.substeps = 0 (auto).
inline constexpr double kStabilityLimit = 1.0;
/// Sub-steps are chosen so that the sub-step sits at this fraction of Δt_crit.
inline constexpr double kSubstepTarget = 0.5;
/// Overlap / smaller diameter above which the check warns (the contact law is no longer small-
/// deformation; 10% is SPEC §4's "deep Hertz" regime).
inline constexpr double kOverlapWarnFraction = 0.05;
/// Largest contact force at the floor over the mean one (force chains: the tail of the force
/// distribution in a packing reaches ~3× the mean).
inline constexpr double kForceSpread = 3.0;
/// The explicit piston is accurate while ω_p Δt ≤ this (≥ 30 steps an oscillation).
inline constexpr double kPistonOmegaDtMax = 0.2;
/// One CVODE piston advance costs about this many grain-steps (measured, docs/numerics.md:
/// N = 100, 11.6e3 steps/s with it against 50e3 without, i.e. ~66 μs ≈ 1,600 grain-steps of
/// ~40 ns). piston.integrator = "auto" takes SUNDIALS when the explicit piston's extra
/// sub-steps, times N, cost more than this.
inline constexpr double kCvodeAdvanceCost = 1600.0;

enum class Severity { note, warning, refusal };

/// One finding of the check: what, which parameter, its value, the limit.
struct Finding {
  Severity severity = Severity::note;
  std::string parameter;  // the scene key to change, e.g. "integrator.dt"
  std::string message;    // one line, naming the value and the limit
};

/// One pair class: grain–grain by species, grain–wall, grain–piston.
struct PairClassFigures {
  std::string name;             // "grain_grain_small_small", "grain_wall", "grain_piston", …
  double k = 0.0;               // (tangent) stiffness used [m g/σ1]
  double gamma = 0.0;           // damping coefficient used (the law's γ; the dashpot is γ/2)
  double m_eff = 0.0;           // [m]
  double reduced_radius = 0.0;  // R_ij (for Hertz) [σ1]
  double zeta = 0.0;            // damping ratio of one contact
  double restitution = 0.0;     // e of one head-on contact (Hertz: at v0 = max(U, 1))
  double contact_time = 0.0;    // t_c (∞ overdamped)
  double steps_per_contact = 0.0;  // t_c/Δt (on the sub-step)
  double coordination = 0.0;    // z used in Δt_crit(z)
  double dt_crit_single = 0.0;  // one contact alone
  double dt_crit = 0.0;         // with z contacts
  double dt_ratio = 0.0;        // Δt_sub/Δt_crit(z)
  double overlap_static = 0.0;  // expected largest static overlap / smaller diameter
  double overlap_impact = 0.0;  // impact overlap at speed U / smaller diameter
};
template <class F>
void describe(PairClassFigures& c, F&& field) {
  field("k", c.k, "(tangent) contact stiffness [m g/sigma1]", core::bounds::finite);
  field("gamma", c.gamma, "damping coefficient of the law (the dashpot is gamma/2)", core::bounds::finite);
  field("m_eff", c.m_eff, "effective mass [m]", core::bounds::finite);
  field("reduced_radius", c.reduced_radius, "reduced radius R_ij [sigma1]", core::bounds::finite);
  field("zeta", c.zeta, "damping ratio of one contact", core::bounds::finite);
  field("restitution", c.restitution, "restitution e of one head-on contact", core::bounds::finite);
  field("contact_time", c.contact_time, "contact time t_c (inf: overdamped)", core::bounds::finite);
  field("steps_per_contact", c.steps_per_contact, "t_c / dt of the (sub-)step", core::bounds::finite);
  field("coordination", c.coordination, "contacts per grain z used in dt_crit", core::bounds::finite);
  field("dt_crit_single", c.dt_crit_single, "explicit limit of one contact", core::bounds::finite);
  field("dt_crit", c.dt_crit, "explicit limit with z contacts", core::bounds::finite);
  field("dt_ratio", c.dt_ratio, "dt of the (sub-)step / dt_crit", core::bounds::finite);
  field("overlap_static", c.overlap_static, "largest static overlap / smaller diameter (estimate)",
        core::bounds::finite);
  field("overlap_impact", c.overlap_impact, "overlap of an impact at speed U / smaller diameter",
        core::bounds::finite);
}

struct PistonFigures {
  bool present = false;  // walls.top
  bool free = false;     // piston.motion = "free"
  double contacts = 0.0; // n_c, contacts in parallel under it
  double omega = 0.0;    // ω_p [1/time]
  double zeta = 0.0;     // ζ_p
  double omega_dt = 0.0; // ω_p Δt_sub
  double dt_crit = 0.0;  // explicit limit of the piston
  double dt_ratio = 0.0; // Δt_sub / dt_crit
};
template <class F>
void describe(PistonFigures& c, F&& field) {
  field("present", c.present, "the scene has a piston (walls.top)");
  field("free", c.free, "the piston moves in y");
  field("contacts", c.contacts, "grain contacts under the piston (estimate)", core::bounds::finite);
  field("omega", c.omega, "piston frequency omega_p = sqrt(n_c k / M)", core::bounds::finite);
  field("zeta", c.zeta, "piston damping ratio", core::bounds::finite);
  field("omega_dt", c.omega_dt, "omega_p * dt of the (sub-)step", core::bounds::finite);
  field("dt_crit", c.dt_crit, "explicit limit of the piston", core::bounds::finite);
  field("dt_ratio", c.dt_ratio, "dt of the (sub-)step / the piston's dt_crit", core::bounds::finite);
}

/// The decisions, as they are stored in the run file.
struct StabilityDecision {
  std::int64_t substeps = 1;           // grain sub-steps per integrator.dt
  double step = 0.0;                   // integrator.dt / substeps: the step actually taken
  std::string piston_integrator;       // "explicit", "sundials" or "none" (no free piston)
  std::int64_t warnings = 0, refusals = 0;
  double coordination = 0.0;           // z used
  std::string coordination_source;     // "measured" or "geometric bound"
};
template <class F>
void describe(StabilityDecision& c, F&& field) {
  field("substeps", c.substeps, "grain sub-steps per integrator.dt",
        core::Bound{1.0, 1e9, false, false, "an integer >= 1"});
  field("step", c.step, "the step taken: integrator.dt / substeps", core::bounds::finite);
  field("piston_integrator", c.piston_integrator, "resolved piston integrator");
  field("warnings", c.warnings, "warnings of the stability check",
        core::Bound{0.0, 1e9, false, false, "an integer >= 0"});
  field("refusals", c.refusals, "refusals of the stability check (forced when > 0)",
        core::Bound{0.0, 1e9, false, false, "an integer >= 0"});
  field("coordination", c.coordination, "contacts per grain z used", core::bounds::finite);
  field("coordination_source", c.coordination_source, "where z came from");
}

struct StabilityReport {
  std::vector<PairClassFigures> classes;
  PistonFigures piston;
  StabilityDecision decision;
  std::vector<Finding> findings;
  [[nodiscard]] bool refused() const noexcept { return decision.refusals > 0; }
};

/// The check of a validated scene. `measured_coordination`: the largest number of contacts of
/// one grain in the actual starting packing, when there is one.
[[nodiscard]] StabilityReport check_stability(const scene::SceneConfig& scene,
                                              std::optional<double> measured_coordination = {});

/// The largest number of contacts (grains and wall disks, ξ > 0) of one grain at q.
[[nodiscard]] double max_coordination(const state::Coords& q, const SceneGeometry& geometry);

/// The largest geometric coordination: how many disks of the smallest diameter can touch one
/// of the largest (6 for equal disks).
[[nodiscard]] int kissing_number(double d_small, double d_large) noexcept;

/// Throws core::ConfigError with every refusal, one per line, and how to override it (when the
/// command offers --force: `force_offered`), unless `force` (then the refusals stay in the
/// report as warnings of what was forced).
void enforce(const StabilityReport& report, bool force, bool force_offered = true);

/// Text: one table of pair classes, the piston, the decisions, the findings.
[[nodiscard]] std::string stability_text(const StabilityReport& report);
/// The same as fields of an open JSON object.
void stability_json(core::JsonWriter& j, const StabilityReport& report);

}  // namespace dilatancy::dynamics
