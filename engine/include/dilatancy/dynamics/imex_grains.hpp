#pragma once
/// The grains (and the explicit piston) integrated by SUNDIALS ARKODE as an IMEX
/// additive Runge–Kutta method with the contact damping implicit (SPEC §6, issue 4: for
/// damping-dominated scenes, ζ ≫ 1). A prototype measured against sub-stepped half-step
/// Verlet by `dilatancy-sim damping-study` (docs/numerics.md "Damping-dominated scenes").
///
/// The first-order system y = (q, v), split as ẏ = f_E(y) + f_I(y) with the accelerations
///   a_E = (elastic forces + gravity + load)/m  in f_E (explicit: the springs, ω0 Δt ≈ 0.06 at
///         SPEC's Δt, far inside any explicit limit),
///   a_I = (damping forces + drag)/m             in f_I (implicit: the dashpots, whose rate
///         γ/(2 m_eff) makes the explicit limit Δt_crit = 2(sqrt(1+ζ²) − ζ)/ω0 ≈ 4 m_eff/γ for
///         ζ ≫ 1, pair_class.hpp),
/// and the kinematics q̇ = v in one half or the other (ImexPartition; the usual split f_E = (v, a_E),
/// f_I = (0, a_I) is kinematics_explicit). Both accelerations are the engine's own force code:
/// GranularSystem<Law> with the damping set to zero gives a_E, with the spring set to zero (and
/// gravity, load removed from its geometry so they count once) gives a_I. The dashpot is linear
/// in v for a fixed contact set, so the Newton systems' Jacobian–vector product is
/// J_I w = (0 or w_v, F_damp(q, w_v)/m), the same damping-only evaluation at the velocities w_v:
/// no matrix is formed, SPGMR (GMRES, no preconditioner) solves the linear systems. The
/// dependence of the dashpot on q (its normals and which contacts exist) is left out of J_I.
///
/// Measured (docs/numerics.md "Damping-dominated scenes: IMEX vs sub-stepping"): on a sheared
/// packing at ζ = 16 and 79 this takes 1–8× the force evaluations of the sub-stepped explicit
/// half-step Verlet at equal trajectory error, and 2–17× its CPU time (4× and 7–9× at the
/// engine's automatic sub-step count); the engine sub-steps. The reasons are structural: GMRES needs ~sqrt(h γ z/m) iterations (one force pass each) per
/// Newton iteration, times ≥ 2 Newton iterations, times 2–3 implicit stages, against the
/// h γ z/(2m) passes of sub-stepping; contacts that open or close between Newton iterations make
/// the dashpot discontinuous in q; and an impact at ζ ≫ 1 relaxes within m_eff/(γ/2) ≈ Δt_crit/2,
/// so steps much above the explicit limit lose its penetration (an accuracy limit, not only a
/// stability one).
///
/// Neighbours: a Verlet list, checked once per interval (the outer Δt, `interval`) with the
/// engine's look-ahead test and rebuilt when stale. ARKODE runs with a stop time at the end of
/// each interval, so no internal step or stage crosses an interval, and every stage's positions
/// are within the first-order motion the test allowed for.
///
/// ARKODE integrates u = q − q_ref rather than q (q_ref: positions at the last neighbour
/// rebuild), for the reason CvodePiston does: the error weights 1/(rtol |y| + atol) would see
/// heights of ~50–100 σ1 and allow errors of rtol × 100 σ1, far above an overlap (~1e-4 σ1).
/// At each rebuild u is folded into q_ref and ARKODE is reset there (ARKStepReset, with its last
/// step size as the next initial step).
///
/// The laws: those whose net force is elastic(ξ) + damping linear in v_n, with the two parts
/// expressible as laws of the same type (Hooke, Hertz). NoTension is not: its clipping makes
/// the damping nonlinear in v.
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <string>
#include <utility>

#include "dilatancy/contact/hertz.hpp"
#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/dynamics/granular_system.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::dynamics {

// ---------------------------------------------------------------------------------------------
// The split of a law into its elastic and damping parts.

/// Hooke F = k ξ − (γ/2) v_n:  elastic part {k, 0}, damping part {0, γ}.
[[nodiscard]] inline contact::Hooke elastic_part(const contact::Hooke& law) noexcept {
  return {law.k, 0.0};
}
[[nodiscard]] inline contact::Hooke damping_part(const contact::Hooke& law) noexcept {
  return {0.0, law.gamma};
}
/// Hertz F = sqrt(ξ R_ij) (k' ξ − (γ'/2) v_n): the same split; the damping stays linear in v_n.
[[nodiscard]] inline contact::Hertz elastic_part(const contact::Hertz& law) noexcept {
  return {law.k, 0.0};
}
[[nodiscard]] inline contact::Hertz damping_part(const contact::Hertz& law) noexcept {
  return {0.0, law.gamma};
}

/// A law whose force splits into an elastic part and a part linear in v_n, each a law of the
/// same type (so GranularSystem<Law> evaluates either).
template <class L>
concept DampingSplittable = contact::NormalLaw<L> && requires(const L& l) {
  { elastic_part(l) } -> std::same_as<L>;
  { damping_part(l) } -> std::same_as<L>;
};

/// The two accelerations the IMEX integrator needs, as an interface so that the integrator
/// (imex_grains.cpp, where SUNDIALS lives) is one compiled type for every law; one virtual call
/// per evaluation is nothing beside the pair loop behind it. Vectors are the engine's q, v, a
/// (geometry.state_size() long, piston tail included).
class SplitForces {
 public:
  virtual ~SplitForces() = default;
  /// a = (elastic contact forces + gravity + load on the piston)/m.
  virtual void explicit_acceleration(const state::Coords& q, const state::Coords& v,
                                     state::Coords& a) const = 0;
  /// a = (damping forces + drag)/m, linear in v at fixed q (the Jacobian–vector product too).
  virtual void damping_acceleration(const state::Coords& q, const state::Coords& v,
                                    state::Coords& a) const = 0;

 protected:
  SplitForces() = default;
  SplitForces(const SplitForces&) = default;
  SplitForces& operator=(const SplitForces&) = default;
};

/// The engine's system split in two. The damping half runs on a copy of the geometry with
/// g = 0 and no load, so gravity and P Lx are counted once (in the explicit half); the drag η
/// (preparation) goes to the damping half, being linear in v. Holds references to the Verlet
/// list; not movable (the systems refer to the geometries held here).
template <DampingSplittable Law>
class GranularSplit final : public SplitForces {
 public:
  GranularSplit(const SceneGeometry& geometry, Law law, const neighbor::VerletList& neighbors,
                double drag = 0.0)
      : damping_geometry_(without_body_forces(geometry)),
        elastic_(geometry, elastic_part(law), neighbors, 0.0),
        damping_(damping_geometry_, damping_part(law), neighbors, drag) {}
  GranularSplit(const GranularSplit&) = delete;
  GranularSplit& operator=(const GranularSplit&) = delete;

  void explicit_acceleration(const state::Coords& q, const state::Coords& v,
                             state::Coords& a) const override {
    elastic_(q, v, a, 0.0);
  }
  void damping_acceleration(const state::Coords& q, const state::Coords& v,
                            state::Coords& a) const override {
    damping_(q, v, a, 0.0);
  }

 private:
  static SceneGeometry without_body_forces(SceneGeometry g) {
    g.g = 0.0;
    g.piston_load = 0.0;
    return g;
  }
  SceneGeometry damping_geometry_;
  GranularSystem<Law> elastic_;
  GranularSystem<Law> damping_;
};

// ---------------------------------------------------------------------------------------------
// The integrator.

/// ARKODE's method pair.
///   ark324: ARK3(2)4L[2]SA (Kennedy & Carpenter), order 3, embedded 2: adaptive or fixed step.
///   ark436: ARK4(3)6L[2]SA, order 4, embedded 3.
///   ars222: ARS(2,2,2) (Ascher, Ruuth & Spiteri 1997), order 2, 2 implicit stages, L-stable,
///           no embedding: fixed step only (the cheapest second-order IMEX pair).
enum class ImexMethod { ark324, ark436, ars222 };

[[nodiscard]] const char* method_name(ImexMethod method) noexcept;

/// Which half the kinematics q̇ = v belongs to.
///   kinematics_explicit: f_E = (v, a_elastic), f_I = (0, a_damping). Each stage's q follows from
///     the explicit data alone, so J_I w = (0, a_damping(q, w_v)) is exact in its q row and
///     Newton meets a fixed contact set. But q is then the explicit quadrature of the stage
///     velocities, which jump when a dashpot relaxes them within a step (an impact at ζ ≫ 1
///     decays at γ/(2 m_eff), far faster than 1/h): the explicit weights (ARS(2,2,2) has a
///     negative one) turn that jump into an O(h v) position error.
///   kinematics_implicit: f_E = (0, a_elastic), f_I = (v, a_damping). q follows the implicit
///     (L-stable, stiffly accurate) weights, so a relaxed velocity moves the grains as the
///     relaxed one, and the position error of an unresolved impact is the lost penetration
///     v m_eff/(γ/2), not O(h v). J_I w = (w_v, a_damping(q, w_v)) without the q-dependence
///     of the normals, whose block now enters Newton: a few iterations instead of two.
/// The default is kinematics_implicit (the closed-form test: 18× smaller error at h = Δt). In a
/// packing with a fixed step it fails, though: a stage's q then moves with the Newton iterate,
/// contacts open and close between iterations and Newton cycles (measured: ARK_CONV_FAILURE
/// within 15 steps even with 10 iterations); kinematics_explicit, with max_newton_iterations =
/// 10 and no divergence test, completes. Adaptive steps work with either (a failed Newton
/// shrinks the step).
enum class ImexPartition { kinematics_explicit, kinematics_implicit };

[[nodiscard]] const char* partition_name(ImexPartition partition) noexcept;

/// Tolerances: ARKODE's local error test per internal step, weights 1/(rtol |y_i| + atol_i),
/// with y = (u, v), u the displacement since the last rebuild (small: rtol |u| ≪ atol_position).
struct ImexOptions {
  ImexMethod method = ImexMethod::ark324;
  ImexPartition partition = ImexPartition::kinematics_implicit;
  double rtol = 1e-6;
  double atol_position = 1e-9;  // [σ1]
  double atol_velocity = 1e-7;  // [σ1/τ]
  /// > 0: that fixed internal step (no error control; must divide the interval into a whole
  /// number of steps up to round-off); 0: adaptive (needs an embedded method).
  double fixed_step = 0.0;      // [τ]
  int krylov_dimension = 30;    // SPGMR's maximum Krylov subspace size (no restarts)
  long max_steps_per_interval = 100000;
  int max_newton_iterations = 3;  // per stage (ARKODE's default); a failure shrinks the step
  /// Newton is declared divergent when an update grows by more than this (ARKODE's 2.3). A
  /// contact that opens or closes between iterations (its damping jumps by (γ/2)|v_n|) makes
  /// one update large without the iteration diverging.
  double newton_divergence_ratio = 2.3;
  /// Replace SUNDIALS's serial vector kernels (built without optimisation in Debian 12) with
  /// ours (imex_grains.cpp); off only to measure the difference.
  bool fast_vector_kernels = true;
};

/// Counters since construction (ARKODE's own, summed across its resets).
struct ImexStatistics {
  std::int64_t intervals = 0;
  std::int64_t steps = 0;                 // accepted internal steps
  std::int64_t step_attempts = 0;
  std::int64_t error_test_failures = 0;
  std::int64_t explicit_evaluations = 0;  // f_E calls: one elastic force pass each
  std::int64_t implicit_evaluations = 0;  // f_I calls: one damping force pass each
  std::int64_t jacobian_products = 0;     // J_I w calls: one damping force pass each
  std::int64_t nonlinear_iterations = 0;
  std::int64_t nonlinear_failures = 0;
  std::int64_t linear_iterations = 0;     // GMRES iterations
  std::int64_t linear_failures = 0;
  std::int64_t rebuilds = 0;              // neighbour-list rebuilds (each an ARKODE reset)
  /// Passes over the contact list, the engine's unit of force work (a Verlet step makes one).
  [[nodiscard]] std::int64_t force_passes() const noexcept {
    return explicit_evaluations + implicit_evaluations + jacobian_products;
  }
};

/// ARKODE's ARKStep with SPGMR over (u, v), created once and advanced interval by interval.
/// Not copyable or movable: ARKODE's user data points at *this. Never throws across the C
/// boundary (callbacks catch, return −1, advance rethrows).
class ImexIntegrator {
 public:
  /// q, v: the engine's vectors (same length, the forces' layout). Throws core::ConfigError
  /// naming the option when one is out of range, core::NumericalError when SUNDIALS cannot be
  /// set up or the state is not finite.
  ImexIntegrator(const SplitForces& forces, const state::Coords& q, const state::Coords& v,
                 double t0, const ImexOptions& options);
  ~ImexIntegrator();
  ImexIntegrator(const ImexIntegrator&) = delete;
  ImexIntegrator& operator=(const ImexIntegrator&) = delete;
  ImexIntegrator(ImexIntegrator&&) = delete;
  ImexIntegrator& operator=(ImexIntegrator&&) = delete;

  /// ARKODE from time() to t_stop with a stop time (lands on t_stop exactly); positions() and
  /// velocities() then hold the state there. Throws core::NumericalError naming ARKODE's flag
  /// and message, or a non-finite result; whatever the forces threw.
  void advance(double t_stop);
  /// Folds the displacement into q_ref (u = 0) and resets ARKODE at the current state, the
  /// last step size kept as the next initial one. The state does not change.
  void rebase();

  [[nodiscard]] const state::Coords& positions() const noexcept { return q_; }
  [[nodiscard]] const state::Coords& velocities() const noexcept { return v_; }
  [[nodiscard]] double time() const noexcept { return t_; }
  [[nodiscard]] ImexStatistics statistics() const;

 private:
  struct Solver;     // the SUNDIALS handles (imex_grains.cpp)
  struct Callbacks;  // the static C callbacks

  /// Reads y = (u, v) into the scratch q_eval_ = q_ref_ + u, v_eval_ = v.
  void load(const double* y);

  const SplitForces& forces_;
  ImexOptions options_;
  std::size_t size_;          // length of q (and of v)
  double t_;
  state::Coords q_ref_;
  state::Coords q_, v_;        // the state at t_ (materialised after each advance)
  state::Coords q_eval_, v_eval_, a_eval_;  // scratch of the callbacks
  std::int64_t own_explicit_ = 0, own_implicit_ = 0, own_products_ = 0;
  std::int64_t intervals_ = 0, rebuilds_ = 0;
  ImexStatistics before_reset_;  // ARKODE's counters accumulated over earlier resets
  std::exception_ptr callback_error_;
  std::string arkode_message_;
  std::unique_ptr<Solver> solver_;  // last: built after what the callbacks read
};

/// The engine's step loop for the IMEX integrator (STYLE P5): per interval, the neighbour
/// check (rebuild + rebase when stale), then ARKODE over the interval. The same scene
/// constants, law and vectors as Simulation; the piston is the explicit one (in the vector).
template <DampingSplittable Law>
class ImexSimulation {
 public:
  ImexSimulation(SceneGeometry geometry, Law law, double interval, double skin, state::Coords q,
                 state::Coords v, double t0, const ImexOptions& options, double drag = 0.0)
      : geometry_(std::move(geometry)),
        neighbors_(skin),
        forces_(geometry_, law, neighbors_, drag),
        interval_(interval),
        t0_(t0) {
    rebuild_at(q);
    integrator_ = std::make_unique<ImexIntegrator>(forces_, q, v, t0, options);
  }
  ImexSimulation(const ImexSimulation&) = delete;
  ImexSimulation& operator=(const ImexSimulation&) = delete;

  void step() {
    const state::Coords& q = integrator_->positions();
    const state::Coords& v = integrator_->velocities();
    const bool piston = geometry_.has_piston();
    const std::size_t ix = geometry_.piston_x_index(), iy = geometry_.piston_y_index();
    const double X_next = piston ? q[ix] + v[ix] * interval_ : 0.0;
    const double Y_next = piston ? q[iy] + v[iy] * interval_ : 0.0;
    if (neighbors_.is_stale_for_next_step(q, v, interval_, X_next, Y_next)) {
      rebuild_at(q);
      integrator_->rebase();
    }
    ++steps_;
    // From the interval count, not by summing: the same t as Simulation at the same step.
    integrator_->advance(t0_ + static_cast<double>(steps_) * interval_);
  }

  [[nodiscard]] const state::Coords& positions() const noexcept { return integrator_->positions(); }
  [[nodiscard]] const state::Coords& velocities() const noexcept { return integrator_->velocities(); }
  [[nodiscard]] double time() const noexcept { return integrator_->time(); }
  [[nodiscard]] std::int64_t step_count() const noexcept { return steps_; }
  [[nodiscard]] const SceneGeometry& geometry() const noexcept { return geometry_; }
  [[nodiscard]] const neighbor::VerletList& neighbors() const noexcept { return neighbors_; }
  [[nodiscard]] ImexStatistics statistics() const { return integrator_->statistics(); }

 private:
  void rebuild_at(const state::Coords& q) {
    const bool piston = geometry_.has_piston();
    neighbors_.rebuild(q, geometry_.grains, geometry_.box, geometry_.bottom, geometry_.top,
                       piston ? q[geometry_.piston_x_index()] : 0.0,
                       piston ? q[geometry_.piston_y_index()] : 0.0);
  }

  SceneGeometry geometry_;
  neighbor::VerletList neighbors_;
  GranularSplit<Law> forces_;
  double interval_;  // [τ] the outer Δt
  double t0_;
  std::int64_t steps_ = 0;
  std::unique_ptr<ImexIntegrator> integrator_;  // last: refers to forces_
};

}  // namespace dilatancy::dynamics
