#pragma once
/// The piston's equation of motion (SPEC §1) integrated by SUNDIALS CVODE (BDF, Newton with a
/// dense 2×2 analytic Jacobian), for the stiff regime of SPEC §6: ω_p ≈ sqrt(n_contacts k / M)
/// large enough that ω_p Δt approaches the explicit limit 2(sqrt(1+ζ²) − ζ).
///
///   M Ÿ = F(Y, Ẏ) − P Lx − M g − η M Ẏ,     F = Σ_(i, w∈top) F_wi·ŷ   (grains frozen)
///
/// Partitioned scheme (docs/numerics.md "SUNDIALS piston"). One grain step t_n → t_{n+1}:
///   1. the grains are frozen at (q_n, v_n); F is then a function of the piston's own (Y, Ẏ)
///      only (TopRowForce), with analytic ∂F/∂Y and ∂F/∂Ẏ;
///   2. CvodePiston::advance(t_{n+1}, force) integrates the piston ODE over [t_n, t_{n+1}] with
///      a stop time, as many internal BDF steps as its tolerances need;
///   3. the grain stepper then advances the grains with the piston as a prescribed wall that
///      moves from Y_n to Y_{n+1}.
/// The grains are not frozen over the advance: they move on the straight line the grain step
/// will take them along, r_i(t) = r_i(t_n) + (t − t_n) v_i,half with the half-step velocity
/// v_half = v_n + ½ a_n Δt (its end point is exactly the step's r_i(t_n+1)). With frozen grains
/// the piston and the grains exchanged impulses evaluated at different grain positions, a
/// first-order mismatch that showed as an energy residual of 4% of the dissipation at M = 100
/// (docs/numerics.md); on the shared path both sides are second order. The piston's own
/// stiffness (its contacts' springs) is handled implicitly, so ω_p Δt no longer limits Δt.
///
/// Restart policy (default RestartPolicy::every_advance): every advance re-initialises CVODE
/// (CVodeReInit: no allocation) from (t_n, Y_n, Ẏ_n). Each sub-integration is then a clean IVP
/// of an autonomous ODE (BDF's history never spans the jump of the force field between grain
/// steps), and the result of an advance is a function of (t_n, Y_n, Ẏ_n, the frozen grains)
/// alone: a checkpoint that stores t, Y, Ẏ resumes bit for bit. The solver itself (context,
/// vectors, matrix, linear solver, CVODE memory) is created once, in the constructor.
/// RestartPolicy::keep_history keeps CVODE's Nordsieck history across advances (fewer steps,
/// measured in docs/numerics.md) but then a resumed run is bitwise identical only if both runs
/// call restart() at the checkpoint step.
///
/// CVODE integrates u = Y − Y_ref (Y_ref = Y at the last re-initialisation) and Ẏ, not Y
/// itself: its error weights 1/(rtol |y| + atol) would otherwise see Y ≈ 94 σ1 (SPEC §1) and
/// allow errors of rtol·94 ≈ 1e-6 σ1 at rtol = 1e-8, 1% of a typical piston overlap
/// (P Lx + M g)/(n k) ≈ 1e-4 σ1.
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <string>

#include "dilatancy/contact/contact.hpp"
#include "dilatancy/contact/hertz.hpp"
#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/contact/no_tension.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/neighbor/pairs.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/scene/box.hpp"
#include "dilatancy/scene/walls.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::piston {

// ---------------------------------------------------------------------------------------------
// The force on the piston as a function of its own (Y, Ẏ).

/// The contact force on the piston along +y and its partial derivatives at one (Y, Ẏ).
struct ForceSample {
  double force = 0.0;        // F = Σ F_wi·ŷ [m g]
  double d_force_d_y = 0.0;  // ∂F/∂Y [m g / σ1]
  double d_force_d_y_dot = 0.0;  // ∂F/∂Ẏ [m g τ / σ1]
};

/// What the engine gives the piston for one advance: F(t, Y, Ẏ) with the grains on a given
/// path. An
/// interface (not a template parameter) so CvodePiston is one compiled type; one virtual call
/// per right-hand side is nothing beside CVODE's own per-step work. evaluate may throw: the
/// exception is carried across CVODE and rethrown by advance.
class PistonForce {
 public:
  virtual ~PistonForce() = default;
  [[nodiscard]] virtual ForceSample evaluate(double t, double y, double y_dot) const = 0;

 protected:
  PistonForce() = default;
  PistonForce(const PistonForce&) = default;
  PistonForce& operator=(const PistonForce&) = default;
};

/// The partial derivatives of a law's net force F = elastic + damping (contact.hpp) with
/// respect to the overlap ξ and the normal velocity v_n, at one contact (ξ > 0).
struct ForceDerivatives {
  double d_xi = 0.0;   // ∂F/∂ξ [m g / σ1]
  double d_v_n = 0.0;  // ∂F/∂v_n [m g τ / σ1]
};

/// Hooke, F = k ξ − (γ/2) v_n:  ∂F/∂ξ = k,  ∂F/∂v_n = −γ/2.
[[nodiscard]] inline ForceDerivatives force_derivatives(const contact::Hooke& law,
                                                        const contact::Contact& /*c*/) noexcept {
  return {law.k, -0.5 * law.gamma};
}

/// Hertz, F = s (k ξ − (γ/2) v_n) with s = sqrt(ξ R_ij), ∂s/∂ξ = ½ sqrt(R_ij/ξ):
///   ∂F/∂ξ = (3/2) k s − (γ/4) sqrt(R_ij/ξ) v_n,   ∂F/∂v_n = −(γ/2) s.
/// The damping part's ∂/∂ξ grows like ξ^(−1/2) as a contact opens: exact, and finite for the
/// ξ > 0 the caller tests (written with sqrt(R_ij/ξ), not s/ξ, so it cannot form 0/0).
[[nodiscard]] inline ForceDerivatives force_derivatives(const contact::Hertz& law,
                                                        const contact::Contact& c) noexcept {
  const double s = std::sqrt(c.xi * c.r_ij);
  const double ds_dxi = 0.5 * std::sqrt(c.r_ij / c.xi);
  return {1.5 * law.k * s - 0.5 * law.gamma * ds_dxi * c.v_n, -0.5 * law.gamma * s};
}

/// NoTension<L>, F = max(F_L, 0): L's derivatives where the net force is positive, zero where
/// it is clipped (the kink at F_L = 0 takes the clipped side, as force() does at a tie).
template <class L>
[[nodiscard]] ForceDerivatives force_derivatives(const contact::NoTension<L>& law,
                                                 const contact::Contact& c) noexcept {
  const contact::NormalForce f = law.law.force(c);
  if (f.damping > -f.elastic) return force_derivatives(law.law, c);
  return {0.0, 0.0};
}

/// A normal law whose net force has analytic ∂F/∂ξ and ∂F/∂v_n (the overloads above).
template <class L>
concept DifferentiableLaw = contact::NormalLaw<L> && requires(const L& l, const contact::Contact& c) {
  { force_derivatives(l, c) } -> std::same_as<ForceDerivatives>;
};

/// The engine's piston force: Σ over the top pairs of a VerletList of the y force of the grains
/// on the piston row, with the grains frozen (positions q, velocities v, grain blocks of the
/// engine's vectors) and the row at x offset X moving with Ẋ = U (taken from q, v's piston
/// entries, SceneGeometry::piston_x_index); Y and Ẏ are the arguments. Holds references only:
/// build it on the stack each grain step (no allocation), keep q, v, the lists alive meanwhile.
///
/// The force is the one GranularSystem puts on the piston, term for term (same d, n, v_n, same
/// law call), so the split and the monolithic engine agree where they should. For one contact,
/// with d = r_i − r_w, r = |d|, n = d/r, w = v_i − (U, Ẏ), v_n = w·n and F = law(ξ, v_n):
///   f = −F n_y                              (force on the piston along y)
///   ∂ξ/∂Y = n_y,  ∂n_y/∂Y = −n_x²/r,  ∂v_n/∂Y = n_x (w_x n_y − w_y n_x)/r,  ∂v_n/∂Ẏ = −n_y
///   ∂f/∂Y = −n_y (F_ξ n_y + F_v ∂v_n/∂Y) + F n_x²/r,    ∂f/∂Ẏ = F_v n_y²
/// Contacts open and close as Y moves: pairs with r ≥ R_i + R_w contribute nothing, as in the
/// engine. The pairs must cover every contact for the Y an advance visits (the engine's
/// is_stale_for_next_step test with the predicted Y_{n+1} does that).
template <DifferentiableLaw Law>
class TopRowForce final : public PistonForce {
 public:
  /// Grains at q + (t − t0) v at time t (v constant: the path of one grain step; t = t0 gives
  /// the frozen grains at q), the row at X + (t − t0) U.
  TopRowForce(const dynamics::SceneGeometry& geometry, Law law,
              const neighbor::PairIndices& top_pairs, const state::Coords& q,
              const state::Coords& v, double t0 = 0.0)
      : geometry_(geometry), law_(law), pairs_(top_pairs), q_(q), v_(v), t0_(t0) {}
  /// The usual case: the top pairs of the engine's Verlet list.
  TopRowForce(const dynamics::SceneGeometry& geometry, Law law,
              const neighbor::VerletList& neighbors, const state::Coords& q,
              const state::Coords& v, double t0 = 0.0)
      : TopRowForce(geometry, law, neighbors.top_pairs(), q, v, t0) {}

  [[nodiscard]] ForceSample evaluate(double t, double Y, double Y_dot) const override {
    const dynamics::SceneGeometry& s = geometry_;
    const std::size_t n = s.grain_count();
    const auto p = state::components(q_, n);
    const auto w = state::components(v_, n);
    const double* radius = s.grains.radius.data();
    const double tau = t - t0_;
    const double U = v_[s.piston_x_index()], X = q_[s.piston_x_index()] + tau * U;
    ForceSample out;
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      const std::uint32_t i = pairs_.first[k], d = pairs_.second[k];
      const double dx = s.box.dx(p.x[i] + tau * w.x[i], s.top.x[d] + X), dy = p.y[i] + tau * w.y[i] - Y;
      const double R_w = s.top.radius[d];
      const double reach = radius[i] + R_w;
      const double r2 = dx * dx + dy * dy;
      if (r2 >= reach * reach) continue;
      const double r = std::sqrt(r2);
      const double nx = dx / r, ny = dy / r;
      const double wx = w.x[i] - U, wy = w.y[i] - Y_dot;
      const double v_n = wx * nx + wy * ny;
      const contact::Contact c{reach - r, v_n, radius[i] * R_w / reach};
      const double F = contact::net(law_.force(c));
      const ForceDerivatives D = force_derivatives(law_, c);
      const double dv_n_dY = nx * (wx * ny - wy * nx) / r;
      const double dF_dY = D.d_xi * ny + D.d_v_n * dv_n_dY;
      out.force -= F * ny;
      out.d_force_d_y += -dF_dY * ny + F * nx * nx / r;
      out.d_force_d_y_dot += D.d_v_n * ny * ny;
    }
    return out;
  }

 private:
  const dynamics::SceneGeometry& geometry_;
  Law law_;
  const neighbor::PairIndices& pairs_;
  const state::Coords& q_;
  const state::Coords& v_;
  double t0_;
};

// ---------------------------------------------------------------------------------------------
// The solver.

/// The constants of the piston's equation (SPEC §1; the same numbers as SceneGeometry).
struct PistonParameters {
  double mass = 100.0;  // M [m]
  double load = 0.0;    // P Lx, downward [m g]
  double g = 1.0;       // gravity, along −y [g]
  double drag = 0.0;    // η, global drag during preparation (SPEC §2) [1/τ]
};

/// The piston's integrated state at time t.
struct PistonState {
  double t = 0.0;      // [τ]
  double y = 0.0;      // Y [σ1]
  double y_dot = 0.0;  // Ẏ [σ1/τ]
};

/// See the header comment. every_advance: CVodeReInit at each advance (the default; bitwise
/// resume from (t, Y, Ẏ) alone). keep_history: CVODE's history is kept until restart(),
/// set_state() or set_parameters().
enum class RestartPolicy { every_advance, keep_history };

/// CVODE settings. Each advance's local error is held to ~rtol |y| + atol, so over N advances
/// the error relative to the piston's oscillation grows to at most ~1.5 N rtol (measured 3e-6
/// after 500 and 2000 advances of the closed-form oscillator at the defaults). Defaults:
/// rtol = 1e-8; atol_y = 1e-12 σ1, 1e-8 of a typical overlap (1e-4 σ1) — CVODE's first
/// component is the displacement since Y_ref, so atol, in absolute units, dominates it;
/// atol_y_dot = 1e-10 σ1/τ against the piston's speeds of 1e-3…1 σ1/τ. Tighter atol costs
/// up to 2× more steps for little gain; the sweep is in docs/numerics.md.
struct CvodeOptions {
  double rtol = 1e-8;
  double atol_y = 1e-12;      // [σ1]
  double atol_y_dot = 1e-10;  // [σ1/τ]
  int max_order = 5;          // BDF order limit, 1…5
  long max_steps_per_advance = 10000;
  RestartPolicy restart = RestartPolicy::every_advance;
};

/// Counters summed over every advance since construction (CVODE resets its own at each
/// re-initialisation; these do not).
struct CvodeStatistics {
  long advances = 0;
  long restarts = 0;              // CVodeReInit calls
  long steps = 0;                 // internal BDF steps
  long rhs_evaluations = 0;
  long jacobian_evaluations = 0;
  long linear_setups = 0;
  long nonlinear_iterations = 0;
  long error_test_failures = 0;
  long last_advance_steps = 0;    // steps of the most recent advance
};

/// The piston ODE of the header comment behind an RAII type (STYLE P7): the SUNDIALS objects
/// are created once here and freed once in the destructor; nothing is allocated per advance
/// (CVodeReInit, CVodeSetStopTime and CVode on a 2-vector with a preallocated dense 2×2 matrix
/// and solver allocate nothing; the force functor is the caller's stack object; docs and the
/// test note how that was checked). Not copyable or movable: CVODE's user data points at *this.
/// Never throws across the C boundary: the callbacks catch, return −1, and advance rethrows.
class CvodePiston {
 public:
  /// Throws core::ConfigError naming the field if a parameter or option is out of range
  /// (mass > 0, load, g finite, drag >= 0, rtol > 0, atol_* > 0, max_order 1…5,
  /// max_steps_per_advance > 0), core::NumericalError if the state is not finite or SUNDIALS
  /// cannot be set up.
  CvodePiston(const PistonParameters& parameters, const PistonState& initial,
              const CvodeOptions& options = {});
  ~CvodePiston();
  CvodePiston(const CvodePiston&) = delete;
  CvodePiston& operator=(const CvodePiston&) = delete;
  CvodePiston(CvodePiston&&) = delete;
  CvodePiston& operator=(CvodePiston&&) = delete;

  /// Integrates from state().t to t_stop (CVodeSetStopTime + CVode(CV_NORMAL): CVODE lands on
  /// t_stop exactly) under `force`, which is used during this call only. Returns the new state,
  /// whose t is t_stop bit for bit. t_stop == state().t is a no-op.
  /// Throws core::ConfigError if t_stop < state().t or is not finite; core::NumericalError if
  /// CVODE fails (the message has its flag and text, t and the state) or the result is not
  /// finite; whatever force.evaluate threw. After a throw the state is the one before the call.
  PistonState advance(double t_stop, const PistonForce& force);

  /// Replaces the state (a resume, or the engine changing Y or Ẏ outside the piston); the
  /// next advance re-initialises CVODE.
  void set_state(const PistonState& state);
  /// Replaces M, P Lx, g, η (a new phase, SPEC §2); the next advance re-initialises CVODE.
  void set_parameters(const PistonParameters& parameters);
  /// keep_history: the next advance re-initialises CVODE (call at checkpoint steps in both the
  /// writing and the resumed run). every_advance: no effect (it always does).
  void restart() noexcept { restart_pending_ = true; }

  [[nodiscard]] const PistonState& state() const noexcept { return state_; }
  /// What a checkpoint must store: (t, Y, Ẏ). CVODE's history is not part of it (see
  /// RestartPolicy); rebuild with CvodePiston(parameters, saved, options).
  [[nodiscard]] PistonState checkpoint() const noexcept { return state_; }
  [[nodiscard]] const PistonParameters& parameters() const noexcept { return parameters_; }
  [[nodiscard]] const CvodeOptions& options() const noexcept { return options_; }
  [[nodiscard]] const CvodeStatistics& statistics() const noexcept { return statistics_; }

 private:
  struct Solver;     // the SUNDIALS handles (cvode_piston.cpp): no SUNDIALS header leaks here
  struct Callbacks;  // the static C callbacks, friends by nesting

  void reinitialise();

  PistonParameters parameters_;
  CvodeOptions options_;
  PistonState state_;
  double y_ref_ = 0.0;               // Y_ref [σ1]: CVODE's first component is Y − Y_ref
  bool restart_pending_ = false;
  const PistonForce* force_ = nullptr;  // during advance only
  std::exception_ptr callback_error_;   // thrown inside a callback, rethrown by advance
  std::string cvode_message_;           // CVODE's last error text (its error handler)
  CvodeStatistics statistics_;
  std::unique_ptr<Solver> solver_;   // last: built after the members the callbacks read
};

}  // namespace dilatancy::piston
