#pragma once
/// The equations of motion of SPEC §1 as an odeint second-order system sys(q, v, a, t):
///   m r̈_i = Σ_j F_ij + Σ_w F_iw − m g ŷ − η m v_i        (η: global drag, preparation only)
///   M Ÿ   = Σ_(i, w∈top) F_wi·ŷ − P Lx − M g − η M Ẏ,     Ẋ = U (prescribed)
/// with the contact law as a template parameter (STYLE P2: a Hooke run has no Hertz code).
///
/// The system is const for the stepper (STYLE P4). Beside the accelerations it records, for
/// the evaluation just made, the totals the energy balance integrates (contact force on the
/// piston, dissipated power): the velocity-Verlet steppers evaluate it exactly once per step,
/// so these are per-step numbers. It can also copy its output acceleration (the stepper's
/// stored state) for a checkpoint.
#include <cmath>
#include <cstddef>
#include <vector>

#include "dilatancy/contact/contact.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::dynamics {

/// What one force evaluation adds up besides the accelerations.
struct ForceTotals {
  double piston_force_x = 0.0;           // Σ contact forces of the grains on the piston, x [m g]
  double piston_force_y = 0.0;           // … y
  double dissipation_grain_grain = 0.0;  // Σ −damping·v_n over grain pairs [m g σ1/τ]
  double dissipation_grain_wall = 0.0;   // … over grain–wall-disk pairs (bottom and piston)
  double drag_power = 0.0;               // Σ η m v² (preparation drag), dissipated
  double power_drive = 0.0;              // −U·piston_force_x: what keeps Ẋ = U [m g σ1/τ]
  double power_load = 0.0;               // −P Lx Ẏ: the load's work on the piston
};

template <contact::NormalLaw Law>
class GranularSystem {
 public:
  GranularSystem(const SceneGeometry& geometry, Law law, const neighbor::VerletList& neighbors,
                 double drag = 0.0)
      : geometry_(geometry), law_(law), neighbors_(neighbors), drag_(drag) {}

  void operator()(const state::Coords& q, const state::Coords& v, state::Coords& a,
                  double /*t*/) const {
    const SceneGeometry& s = geometry_;
    const std::size_t n = s.grain_count();
    const auto p = state::components(q, n);
    const auto w = state::components(v, n);
    auto acc = state::components(a, n);
    const double* radius = s.grains.radius.data();
    ForceTotals totals;
    for (std::size_t i = 0; i < n; ++i) acc.x[i] = acc.y[i] = 0.0;

    const auto& gg = neighbors_.grain_pairs();
    for (std::size_t k = 0; k < gg.size(); ++k) {
      const std::uint32_t i = gg.first[k], j = gg.second[k];
      const double dx = s.box.dx(p.x[i], p.x[j]), dy = p.y[i] - p.y[j];
      const double reach = radius[i] + radius[j];
      const double r2 = dx * dx + dy * dy;
      if (r2 >= reach * reach) continue;
      const double r = std::sqrt(r2);
      const double nx = dx / r, ny = dy / r;
      const double v_n = (w.x[i] - w.x[j]) * nx + (w.y[i] - w.y[j]) * ny;
      const contact::NormalForce f = law_.force({reach - r, v_n, radius[i] * radius[j] / reach});
      const double F = f.elastic + f.damping;
      acc.x[i] += F * nx;
      acc.y[i] += F * ny;
      acc.x[j] -= F * nx;
      acc.y[j] -= F * ny;
      totals.dissipation_grain_grain -= f.damping * v_n;
    }

    // Bottom row: disks at (x_w, 0), at rest.
    const auto& bottom = neighbors_.bottom_pairs();
    for (std::size_t k = 0; k < bottom.size(); ++k) {
      const std::uint32_t i = bottom.first[k], d = bottom.second[k];
      const double dx = s.box.dx(p.x[i], s.bottom.x[d]), dy = p.y[i];
      const double R_w = s.bottom.radius[d];
      const double reach = radius[i] + R_w;
      const double r2 = dx * dx + dy * dy;
      if (r2 >= reach * reach) continue;
      const double r = std::sqrt(r2);
      const double nx = dx / r, ny = dy / r;
      const double v_n = w.x[i] * nx + w.y[i] * ny;
      const contact::NormalForce f = law_.force({reach - r, v_n, radius[i] * R_w / reach});
      const double F = f.elastic + f.damping;
      acc.x[i] += F * nx;
      acc.y[i] += F * ny;
      totals.dissipation_grain_wall -= f.damping * v_n;
    }

    // Piston row: disks at (x_w + X, Y), moving with (U, Ẏ); the reaction acts on the piston.
    if (s.has_piston()) {
      const double X = q[s.piston_x_index()], Y = q[s.piston_y_index()];
      const double U = v[s.piston_x_index()], Y_dot = v[s.piston_y_index()];
      const auto& top = neighbors_.top_pairs();
      for (std::size_t k = 0; k < top.size(); ++k) {
        const std::uint32_t i = top.first[k], d = top.second[k];
        const double dx = s.box.dx(p.x[i], s.top.x[d] + X), dy = p.y[i] - Y;
        const double R_w = s.top.radius[d];
        const double reach = radius[i] + R_w;
        const double r2 = dx * dx + dy * dy;
        if (r2 >= reach * reach) continue;
        const double r = std::sqrt(r2);
        const double nx = dx / r, ny = dy / r;
        const double v_n = (w.x[i] - U) * nx + (w.y[i] - Y_dot) * ny;
        const contact::NormalForce f = law_.force({reach - r, v_n, radius[i] * R_w / reach});
        const double F = f.elastic + f.damping;
        acc.x[i] += F * nx;
        acc.y[i] += F * ny;
        totals.piston_force_x -= F * nx;
        totals.piston_force_y -= F * ny;
        totals.dissipation_grain_wall -= f.damping * v_n;
      }
      totals.power_drive = -U * totals.piston_force_x;
      totals.power_load = -s.piston_load * Y_dot;
      a[s.piston_x_index()] = 0.0;  // Ẋ = U is prescribed
      const bool integrated_here = s.piston_free && !s.piston_external;
      a[s.piston_y_index()] =
          integrated_here ? (totals.piston_force_y - s.piston_load) / s.piston_mass - s.g -
                                drag_ * Y_dot
                          : 0.0;
      if (integrated_here) totals.drag_power += drag_ * s.piston_mass * Y_dot * Y_dot;
    }

    const double inverse_mass = 1.0 / s.grains.mass;
    for (std::size_t i = 0; i < n; ++i) {
      acc.x[i] = acc.x[i] * inverse_mass - drag_ * w.x[i];
      acc.y[i] = acc.y[i] * inverse_mass - s.g - drag_ * w.y[i];
    }
    if (drag_ != 0.0) {
      double v2 = 0.0;
      for (std::size_t i = 0; i < n; ++i) v2 += w.x[i] * w.x[i] + w.y[i] * w.y[i];
      totals.drag_power += drag_ * s.grains.mass * v2;
    }
    last_ = totals;
    if (capture_acceleration_) captured_ = a;
  }

  /// Totals of the last evaluation.
  [[nodiscard]] const ForceTotals& last_totals() const noexcept { return last_; }
  /// When on, each evaluation copies its output (for the checkpoint after the next step).
  void capture_acceleration(bool on) const noexcept { capture_acceleration_ = on; }
  [[nodiscard]] const state::Coords& captured_acceleration() const noexcept { return captured_; }
  [[nodiscard]] const Law& law() const noexcept { return law_; }
  [[nodiscard]] double drag() const noexcept { return drag_; }
  void set_drag(double drag) noexcept { drag_ = drag; }

 private:
  const SceneGeometry& geometry_;
  Law law_;
  const neighbor::VerletList& neighbors_;
  double drag_;                               // η [1/τ]
  mutable ForceTotals last_;
  mutable bool capture_acceleration_ = false;
  mutable state::Coords captured_;
};

}  // namespace dilatancy::dynamics
