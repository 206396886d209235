#pragma once
/// Energies of a snapshot (SPEC §3). Observers read and never write (STYLE P8); the elastic
/// energy recomputes the contacts with the same law object the forces use, so energy and force
/// cannot disagree.
#include <algorithm>
#include <cmath>
#include <cstddef>

#include "dilatancy/contact/contact.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"

namespace dilatancy::observe {

struct Energies {
  double kinetic = 0.0;        // ½ m Σ v² + ½ M Ẏ² (the prescribed ½ M U² is left out)
  double elastic = 0.0;        // Σ law.energy over contacts (grain–grain and grain–wall)
  double gravitational = 0.0;  // m g Σ y_i + M g Y
  std::size_t contacts = 0;    // contacts with ξ > 0
  /// The deepest contact: ξ over the smaller diameter of the pair, and its grain (SPEC §6 guard).
  double max_overlap = 0.0;
  std::size_t max_overlap_grain = 0;
  [[nodiscard]] double total() const noexcept { return kinetic + elastic + gravitational; }
};

template <contact::NormalLaw Law>
[[nodiscard]] Energies energies(const state::Coords& q, const state::Coords& v,
                                const dynamics::SceneGeometry& s, const Law& law,
                                const neighbor::VerletList& neighbors) {
  Energies e;
  const std::size_t n = s.grain_count();
  const auto p = state::components(q, n);
  const auto w = state::components(v, n);
  const double* radius = s.grains.radius.data();
  double v2 = 0.0, y_sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    v2 += w.x[i] * w.x[i] + w.y[i] * w.y[i];
    y_sum += p.y[i];
  }
  e.kinetic = 0.5 * s.grains.mass * v2;
  e.gravitational = s.grains.mass * s.g * y_sum;

  auto add = [&](std::size_t i, double dx, double dy, double R_i, double R_j) {
    const double reach = R_i + R_j;
    const double r2 = dx * dx + dy * dy;
    if (r2 >= reach * reach) return;
    const double xi = reach - std::sqrt(r2);
    // The elastic energy does not depend on v_n.
    e.elastic += law.energy({xi, 0.0, R_i * R_j / reach});
    ++e.contacts;
    const double fraction = xi / (2.0 * std::min(R_i, R_j));
    if (fraction > e.max_overlap) {
      e.max_overlap = fraction;
      e.max_overlap_grain = i;
    }
  };
  const auto& gg = neighbors.grain_pairs();
  for (std::size_t k = 0; k < gg.size(); ++k) {
    const auto i = gg.first[k], j = gg.second[k];
    add(i, s.box.dx(p.x[i], p.x[j]), p.y[i] - p.y[j], radius[i], radius[j]);
  }
  const auto& bottom = neighbors.bottom_pairs();
  for (std::size_t k = 0; k < bottom.size(); ++k) {
    const auto i = bottom.first[k], d = bottom.second[k];
    add(i, s.box.dx(p.x[i], s.bottom.x[d]), p.y[i], radius[i], s.bottom.radius[d]);
  }
  if (s.has_piston()) {
    const double X = q[s.piston_x_index()], Y = q[s.piston_y_index()];
    const double Y_dot = v[s.piston_y_index()];
    const auto& top = neighbors.top_pairs();
    for (std::size_t k = 0; k < top.size(); ++k) {
      const auto i = top.first[k], d = top.second[k];
      add(i, s.box.dx(p.x[i], s.top.x[d] + X), p.y[i] - Y, radius[i], s.top.radius[d]);
    }
    e.kinetic += 0.5 * s.piston_mass * Y_dot * Y_dot;
    e.gravitational += s.piston_mass * s.g * Y;
  }
  return e;
}

}  // namespace dilatancy::observe
