#pragma once
/// Energies of a snapshot (SPEC §3). Observers read and never write (STYLE P8); the elastic
/// energy recomputes the contacts with the same law object the forces use, so energy and force
/// cannot disagree.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "dilatancy/contact/contact.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/neighbor/touch_flags.hpp"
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

  // A touching pair (r² below the reach², or NaN) of grain i.
  const auto add_touching = [&](std::size_t i, double r2, double R_i, double R_j) {
    const double reach = R_i + R_j;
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
  auto add = [&](std::size_t i, double dx, double dy, double R_i, double R_j) {
    const double reach = R_i + R_j;
    const double r2 = dx * dx + dy * dy;
    if (r2 >= reach * reach) return;
    add_touching(i, r2, R_i, R_j);
  };
  // The grain pairs in blocks, as the force loop takes them: r² and a touching flag for every
  // listed pair, then the touching ones in list order (touch_flags.hpp), the same sums as
  // `add` pair by pair without its unpredictable branch.
  const auto& gg = neighbors.grain_pairs();
  constexpr std::size_t kBlock = 256;
  static_assert(kBlock % neighbor::kFlagWord == 0, "for_each_flagged zeroes up to a whole word");
  double r2s[kBlock];
  std::uint8_t touches[kBlock];
  for (std::size_t block = 0; block < gg.size(); block += kBlock) {
    const std::size_t listed = std::min(gg.size(), block + kBlock) - block;
    for (std::size_t c = 0; c < listed; ++c) {
      const auto i = gg.first[block + c], j = gg.second[block + c];
      const double dx = s.box.dx(p.x[i], p.x[j]), dy = p.y[i] - p.y[j];
      const double reach = radius[i] + radius[j];
      r2s[c] = dx * dx + dy * dy;
      touches[c] = !(r2s[c] >= reach * reach);
    }
    neighbor::for_each_flagged(touches, listed, [&](std::size_t c) {
      const auto i = gg.first[block + c], j = gg.second[block + c];
      add_touching(i, r2s[c], radius[i], radius[j]);
    });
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
