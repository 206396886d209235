#include "dilatancy/neighbor/cell_list.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::neighbor {

namespace {

// Cells are made this much (relatively) larger than `range`, so that a grain binned one ulp
// across a cell border can never separate two grains closer than `range` by a whole cell.
constexpr double kCellMargin = 1e-9;

// The y extent follows the grains, so one escaped grain far above the piston could ask for
// millions of empty rows (and a huge Lx for millions of columns); beyond this many cells per
// grain the cells are made larger instead (still correct: they only need to be ≥ `range`).
constexpr std::size_t kMaxCellsPerGrain = 4;

// Largest count of cells of size ≥ cell along `length` (at least 1).
std::size_t cells_along(double length, double cell) noexcept {
  const double fit = std::floor(length / cell);
  std::size_t count = fit >= 1.0 ? static_cast<std::size_t>(std::min(fit, 1e9)) : 1;
  while (count > 1 && length / static_cast<double>(count) < cell) --count;
  return count;
}

}  // namespace

void CellList::rebuild(const state::Coords& q, std::size_t n, const scene::Box& box, double range) {
  if (!(std::isfinite(box.Lx) && box.Lx > 0.0))
    throw core::ConfigError("box.Lx = " + core::format_double(box.Lx) + ": expected a finite number > 0");
  if (!(std::isfinite(range) && range > 0.0))
    throw core::ConfigError("cell list range = " + core::format_double(range) +
                            ": expected a finite number > 0 (2 R_max + skin)");
  if (q.size() < 2 * n)
    throw core::ConfigError("positions hold " + std::to_string(q.size()) + " numbers: expected at "
                            "least 2 × " + std::to_string(n) + " grains");
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw core::ConfigError("grain count " + std::to_string(n) + ": expected fewer than 2^32 - 1");
  const auto p = state::components(q, n);

  double y_lo = 0.0, y_hi = 0.0;  // [σ1]
  for (std::size_t i = 0; i < n; ++i) {
    if (!(std::isfinite(p.x[i]) && std::isfinite(p.y[i])))
      throw core::NumericalError("grain " + std::to_string(i) + " has a non-finite position (" +
                                 core::format_double(p.x[i]) + ", " + core::format_double(p.y[i]) +
                                 ") at a neighbour-list rebuild");
    y_lo = i == 0 ? p.y[i] : std::min(y_lo, p.y[i]);
    y_hi = i == 0 ? p.y[i] : std::max(y_hi, p.y[i]);
  }

  const double cell = range * (1.0 + kCellMargin);
  const std::size_t max_cells = std::max<std::size_t>(1, kMaxCellsPerGrain * n);
  columns_ = std::min(cells_along(box.Lx, cell), max_cells);
  width_ = box.Lx / static_cast<double>(columns_);
  const std::size_t max_rows = std::max<std::size_t>(1, max_cells / columns_);
  rows_ = std::min(cells_along(y_hi - y_lo, cell), max_rows);
  height_ = std::max(cell, (y_hi - y_lo) / static_cast<double>(rows_));
  column_major_ = columns_ > rows_;

  const std::size_t n_cells = cell_count();
  cell_.resize(n);
  order_.resize(n);
  start_.assign(n_cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto column = std::min(columns_ - 1, static_cast<std::size_t>(box.wrap(p.x[i]) / width_));
    const auto row = std::min(rows_ - 1, static_cast<std::size_t>((p.y[i] - y_lo) / height_));
    cell_[i] = static_cast<std::uint32_t>(index_of(column, row));
    ++start_[cell_[i]];
  }
  // Counting sort: start_[c] first becomes the end of cell c, then walks back to its begin
  // while the grains are placed from the last, which leaves each cell in ascending order.
  for (std::size_t c = 1; c < n_cells; ++c) start_[c] += start_[c - 1];
  for (std::size_t i = n; i-- > 0;) order_[--start_[cell_[i]]] = static_cast<std::uint32_t>(i);
  start_[n_cells] = static_cast<std::uint32_t>(n);
}

std::size_t CellList::forward_cells(std::size_t cell, std::array<std::size_t, 8>& out) const noexcept {
  const std::size_t column = column_major_ ? cell / rows_ : cell % columns_;
  const std::size_t row = column_major_ ? cell % rows_ : cell / columns_;
  std::array<std::size_t, 3> cols{column, 0, 0};
  std::size_t n_cols = 1;
  if (columns_ >= 2) cols[n_cols++] = (column + 1) % columns_;
  if (columns_ >= 3) cols[n_cols++] = (column + columns_ - 1) % columns_;

  std::size_t count = 0;
  const std::size_t row_first = row == 0 ? 0 : row - 1, row_last = std::min(rows_ - 1, row + 1);
  for (std::size_t r = row_first; r <= row_last; ++r) {
    for (std::size_t k = 0; k < n_cols; ++k) {
      const std::size_t other = index_of(cols[k], r);
      if (other > cell) out[count++] = other;
    }
  }
  return count;
}

}  // namespace dilatancy::neighbor
