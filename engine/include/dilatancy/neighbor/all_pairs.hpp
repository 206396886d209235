#pragma once
/// The O(N²) oracle (STYLE P9; jax-md's test_nve_neighbor_list): every pair whose
/// minimum-image distance is below R_i + R_j + skin, found by checking all of them. Slow on
/// purpose and obviously right; the cell and Verlet lists are tested against it.
#include <cstddef>
#include <cstdint>

#include "dilatancy/neighbor/pairs.hpp"
#include "dilatancy/scene/box.hpp"
#include "dilatancy/scene/walls.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::neighbor {

/// All pairs of the scene within reach (SPEC §1 geometry):
///   grain–grain (i < j):    r = |(box.dx(x_i, x_j), y_i − y_j)|      < R_i + R_j + skin
///   grain–bottom disk w:    r = |(box.dx(x_i, x_w), y_i − 0)|         < R_i + R_w + skin
///   grain–top disk w:       r = |(box.dx(x_i, x_w + X), y_i − Y)|     < R_i + R_w + skin
/// with X = top_x_offset (the piston's x displacement; any real, unwrapped is fine) and
/// Y = top_y (the piston height). skin = 0 gives the actual contacts (overlap ξ > 0).
/// Each list is sorted by (first, second). q holds grains.size() grains.
[[nodiscard]] inline NeighborPairs all_pairs(const state::Coords& q, const state::Grains& grains,
                                             const scene::Box& box, const scene::WallRow& bottom,
                                             const scene::WallRow& top, double top_x_offset,
                                             double top_y, double skin) {
  const std::size_t n = grains.size();
  const auto p = state::components(q, n);
  const auto& R = grains.radius;
  NeighborPairs out;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (within(box.dx(p.x[i], p.x[j]), p.y[i] - p.y[j], R[i] + R[j] + skin))
        out.grains.push_back(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j));
    }
    for (std::size_t w = 0; w < bottom.size(); ++w) {
      if (within(box.dx(p.x[i], bottom.x[w]), p.y[i], R[i] + bottom.radius[w] + skin))
        out.bottom.push_back(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(w));
    }
    for (std::size_t w = 0; w < top.size(); ++w) {
      if (within(box.dx(p.x[i], top.x[w] + top_x_offset), p.y[i] - top_y, R[i] + top.radius[w] + skin))
        out.top.push_back(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(w));
    }
  }
  return out;
}

}  // namespace dilatancy::neighbor
