#pragma once
/// A cell list over the grains: periodic in x (the box), open in y (bounded by the walls).
///
/// The cells tile [0, Lx) × [y_lo, y_hi], the grains' own y range at the last rebuild, in
/// columns × rows cells each at least `range` wide and tall; so two grains closer than `range`
/// (minimum image) are in the same or in adjacent cells. Narrow boxes (fewer than 3 columns)
/// work: the stencil's columns c−1, c, c+1 (mod columns) are deduplicated, so with 1 or 2
/// columns no cell is visited twice. Storage is CSR: grains sorted by cell, one start offset per
/// cell, all buffers reused across rebuilds.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "dilatancy/scene/box.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::neighbor {

class CellList {
 public:
  /// Bins the first n grains of q (x block q[0, n), y block q[n, 2n)) by cell. `range` [σ1] is the largest
  /// interaction distance to be found (2 R_max + skin for the Verlet list). Positions need not
  /// be wrapped in x. Throws core::ConfigError for a bad box or range, core::NumericalError
  /// naming the first grain with a non-finite position.
  void rebuild(const state::Coords& q, std::size_t n, const scene::Box& box, double range);

  [[nodiscard]] std::size_t columns() const noexcept { return columns_; }
  [[nodiscard]] std::size_t rows() const noexcept { return rows_; }
  [[nodiscard]] std::size_t cell_count() const noexcept { return columns_ * rows_; }
  [[nodiscard]] double cell_width() const noexcept { return width_; }    // [σ1]
  [[nodiscard]] double cell_height() const noexcept { return height_; }  // [σ1]
  /// Cell index: along the shorter side first. row·columns() + column when columns() ≤ rows()
  /// (the paper's box, 35 × 55 cells), column·rows() + row in a wider box. The cells are walked
  /// in index order, and so are the pairs of the Verlet list and of the force loop: a sweep
  /// along the shorter side keeps the grains of about three short lines of cells in cache. In
  /// the tiled 10⁶-grain bench box (8800 × 55 cells, grain indices following x tile by tile)
  /// row order cost about twice as much per grain-step (docs/performance.md, "Scaling").
  [[nodiscard]] std::size_t cell_of(std::size_t grain) const noexcept { return cell_[grain]; }
  [[nodiscard]] bool column_major() const noexcept { return column_major_; }

  /// The grains of one cell, in ascending index order.
  [[nodiscard]] std::span<const std::uint32_t> grains_in(std::size_t cell) const noexcept {
    return {order_.data() + start_[cell], order_.data() + start_[cell + 1]};
  }

  /// The stencil cells of `cell` with a larger index (at most 8), deduplicated; writes them
  /// to `out` and returns their count. Half of the symmetric stencil, so each pair of distinct
  /// neighbouring cells is met once, from its lower-indexed cell.
  std::size_t forward_cells(std::size_t cell, std::array<std::size_t, 8>& out) const noexcept;

  /// Calls f(i, j) once for every unordered pair of distinct grains in the same or in
  /// neighbouring cells: a superset of the pairs closer than `range`. Calls for one i come in
  /// a single run (i is grains_in(c)[a]; j is a later grain of c or any grain of a forward
  /// cell), so i's data stay in registers in the caller's loop.
  /// This walk's order is the Verlet list's (VerletList::collect_grain_pairs follows it).
  template <class F>
  void for_each_candidate_pair(F&& f) const {
    std::array<std::size_t, 8> ahead{};
    for (std::size_t c = 0; c < cell_count(); ++c) {
      const auto here = grains_in(c);
      if (here.empty()) continue;
      const std::size_t n_ahead = forward_cells(c, ahead);
      for (std::size_t a = 0; a < here.size(); ++a) {
        const std::uint32_t i = here[a];
        for (std::size_t b = a + 1; b < here.size(); ++b) f(i, here[b]);
        for (std::size_t k = 0; k < n_ahead; ++k)
          for (const std::uint32_t j : grains_in(ahead[k])) f(i, j);
      }
    }
  }

 private:
  [[nodiscard]] std::size_t index_of(std::size_t column, std::size_t row) const noexcept {
    return column_major_ ? column * rows_ + row : row * columns_ + column;
  }

  std::size_t columns_ = 0, rows_ = 0;
  bool column_major_ = false;  // see cell_of
  double width_ = 0.0, height_ = 0.0;  // [σ1]
  std::vector<std::uint32_t> start_;   // cell c holds order_[start_[c] .. start_[c+1])
  std::vector<std::uint32_t> order_;   // grain indices sorted by cell
  std::vector<std::uint32_t> cell_;    // cell of each grain
};

}  // namespace dilatancy::neighbor
