#pragma once
/// Adapters that let odeint's general-purpose steppers drive the engine's forces
/// (dynamics::GranularSystem, SPEC §1) for the work-precision study of SPEC §6
/// (`dilatancy-sim precision`, docs/numerics.md "Error against run time").
///
/// The engine's own steppers (HalfStepVerlet, odeint's velocity_verlet) take the second-order
/// system sys(q, v, a, t) directly, inside dynamics::Simulation. The others need another form:
///   - runge_kutta4 and the controlled runge_kutta_dopri5 integrate a first-order system
///     ẋ = f(x, t) with x = [q | v] (FirstOrderSystem below): f = [v | a(q, v)];
///   - symplectic_rkn_sb3a_mclachlan integrates q̇ = p, ṗ = a(q) with a position-only force
///     (PositionOnlyForce): it cannot carry the velocity-dependent dashpot, so it is for γ' = 0
///     only, and the constructor refuses a damped law.
/// The piston stays inside the vectors as in the engine (q = [x… | y… | X, Y], a_X = 0, Ẋ = U):
/// the explicit piston of SPEC §1, integrated by the same stepper as the grains.
///
/// StandaloneForces owns what GranularSystem refers to (geometry, Verlet list) so a driver
/// outside Simulation can keep the lists valid: before each step it calls ensure_neighbors with
/// the step's look-ahead, which rebuilds (after wrapping the grains into [0, Lx), harmless
/// under the minimum image) when a contact could be missed during that step.
/// Multi-stage steppers evaluate forces at positions between q and q + v Δt (RK4, dopri5:
/// stage times c ∈ [0, 1]; McLachlan sb3a: partial sums of its a-coefficients, all in [0, 1]),
/// plus O(a Δt²); a look-ahead of 2Δt covers them with room to spare.
///
/// Every adapter counts its force evaluations, the cost unit of the study beside wall time.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <utility>

#include "dilatancy/contact/contact.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/dynamics/granular_system.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::dynamics {

/// GranularSystem with the geometry and Verlet list it refers to, owned together (neither
/// copyable nor movable: the system holds references to the members).
template <contact::NormalLaw Law>
class StandaloneForces {
 public:
  StandaloneForces(SceneGeometry geometry, Law law, double skin)
      : geometry_(std::move(geometry)), neighbors_(skin), system_(geometry_, law, neighbors_, 0.0) {}
  StandaloneForces(const StandaloneForces&) = delete;
  StandaloneForces& operator=(const StandaloneForces&) = delete;

  /// Rebuilds the lists at q (grains wrapped into [0, Lx) first) when a step of length
  /// `lookahead` from (q, v) could bring a pair into contact that the lists do not hold.
  /// q and v are the engine's layout (state_size() entries). Returns true when it rebuilt.
  bool ensure_neighbors(state::Coords& q, const state::Coords& v, double lookahead) {
    const bool piston = geometry_.has_piston();
    const double X_next = piston ? q[geometry_.piston_x_index()] + v[geometry_.piston_x_index()] * lookahead : 0.0;
    const double Y_next = piston ? q[geometry_.piston_y_index()] + v[geometry_.piston_y_index()] * lookahead : 0.0;
    if (!neighbors_.is_stale_for_next_step(q, v, lookahead, X_next, Y_next)) return false;
    rebuild(q);
    if (neighbors_.is_stale_for_next_step(q, v, lookahead, X_next, Y_next))
      throw core::NumericalError("precision: one step of " + std::to_string(lookahead) +
                                 " moves a grain farther than half the Verlet skin (" +
                                 std::to_string(neighbors_.skin()) +
                                 "): the step is too long for integrator.skin");
    return true;
  }

  /// Wraps the grains of q into [0, Lx) and rebuilds the lists there.
  void rebuild(state::Coords& q) {
    const std::size_t n = geometry_.grain_count();
    for (std::size_t i = 0; i < n; ++i) q[i] = geometry_.box.wrap(q[i]);
    const bool piston = geometry_.has_piston();
    neighbors_.rebuild(q, geometry_.grains, geometry_.box, geometry_.bottom, geometry_.top,
                       piston ? q[geometry_.piston_x_index()] : 0.0,
                       piston ? q[geometry_.piston_y_index()] : 0.0);
  }

  [[nodiscard]] const SceneGeometry& geometry() const noexcept { return geometry_; }
  [[nodiscard]] const GranularSystem<Law>& system() const noexcept { return system_; }
  [[nodiscard]] const neighbor::VerletList& neighbors() const noexcept { return neighbors_; }
  [[nodiscard]] std::uint64_t rebuilds() const noexcept { return neighbors_.rebuild_count(); }

 private:
  SceneGeometry geometry_;
  neighbor::VerletList neighbors_;
  GranularSystem<Law> system_;
};

/// The engine's second-order system in first-order form for odeint's Runge–Kutta steppers:
///   x = [q | v],  ẋ = [v | a(q, v)],  a from GranularSystem (SPEC §1).
/// Each evaluation copies q and v out of x (GranularSystem takes the engine's vectors); that
/// copy is part of the adapter's measured cost (≈ 4N doubles, a few % of a force evaluation).
/// Const and pure as odeint requires (STYLE P4): the scratch vectors and the counter are the
/// only mutable members and hold nothing between calls.
template <contact::NormalLaw Law>
class FirstOrderSystem {
 public:
  explicit FirstOrderSystem(const GranularSystem<Law>& system, std::size_t state_size)
      : system_(&system), size_(state_size), q_(state_size), v_(state_size), a_(state_size) {}

  void operator()(const state::Coords& x, state::Coords& dxdt, double t) const {
    std::copy(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(size_), q_.begin());
    std::copy(x.begin() + static_cast<std::ptrdiff_t>(size_), x.end(), v_.begin());
    (*system_)(q_, v_, a_, t);
    std::copy(v_.begin(), v_.end(), dxdt.begin());
    std::copy(a_.begin(), a_.end(), dxdt.begin() + static_cast<std::ptrdiff_t>(size_));
    ++evaluations_;
  }

  /// x = [q | v] from the engine's two vectors, and back.
  [[nodiscard]] static state::Coords join(const state::Coords& q, const state::Coords& v) {
    state::Coords x(q);
    x.insert(x.end(), v.begin(), v.end());
    return x;
  }
  void split(const state::Coords& x, state::Coords& q, state::Coords& v) const {
    q.assign(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(size_));
    v.assign(x.begin() + static_cast<std::ptrdiff_t>(size_), x.end());
  }

  [[nodiscard]] std::int64_t evaluations() const noexcept { return evaluations_; }

 private:
  const GranularSystem<Law>* system_;
  std::size_t size_;
  mutable state::Coords q_, v_, a_;
  mutable std::int64_t evaluations_ = 0;
};

/// ṗ = a(q) for odeint's symplectic Runge–Kutta–Nyström steppers (q̇ = p, p the velocity:
/// every grain has the same mass and the piston's a_Y is already divided by M). The force is
/// evaluated with a fixed velocity vector (zeros, Ẋ = U for the piston row): with γ' = 0 and no
/// drag, GranularSystem's accelerations do not depend on v, so this is exact. A damped law is
/// refused: that is the limitation of symplectic RKN steppers (separable Hamiltonian systems).
template <contact::NormalLaw Law>
class PositionOnlyForce {
 public:
  /// `velocity`: the engine's velocity vector of the initial state (only its piston Ẋ = U is
  /// kept). Throws core::ConfigError when the law damps (any γ' > 0) or the system drags.
  PositionOnlyForce(const GranularSystem<Law>& system, const SceneGeometry& geometry,
                    const state::Coords& velocity, double law_gamma)
      : system_(&system), v_(velocity.size(), 0.0) {
    if (law_gamma != 0.0 || system.drag() != 0.0)
      throw core::ConfigError(
          "precision: symplectic_rkn_sb3a_mclachlan needs a force that depends on positions "
          "only (contact.gamma = 0, no drag); it cannot carry velocity-dependent damping");
    if (geometry.has_piston()) v_[geometry.piston_x_index()] = velocity[geometry.piston_x_index()];
  }

  void operator()(const state::Coords& q, state::Coords& dpdt) const {
    (*system_)(q, v_, dpdt, 0.0);
    ++evaluations_;
  }

  [[nodiscard]] std::int64_t evaluations() const noexcept { return evaluations_; }

 private:
  const GranularSystem<Law>* system_;
  state::Coords v_;
  mutable std::int64_t evaluations_ = 0;
};

/// A second-order system that counts its evaluations (for the two Verlet steppers outside
/// Simulation, e.g. the two-disk collisions of tier 1).
template <class System>
class CountingSystem {
 public:
  explicit CountingSystem(const System& system) : system_(&system) {}
  template <class Q, class V, class A>
  void operator()(const Q& q, const V& v, A& a, double t) const {
    (*system_)(q, v, a, t);
    ++evaluations_;
  }
  [[nodiscard]] std::int64_t evaluations() const noexcept { return evaluations_; }

 private:
  const System* system_;
  mutable std::int64_t evaluations_ = 0;
};

}  // namespace dilatancy::dynamics
