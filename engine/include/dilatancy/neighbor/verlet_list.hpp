#pragma once
/// A half Verlet list with a skin (each pair once), built from the cell list, plus the
/// grain–wall-disk candidates of the bottom row and of the piston row.
///
/// Built at positions q⁰ (piston at X⁰, Y⁰) it holds every pair with r⁰ < R_i + R_j + skin.
/// Valid while every contact (r < R_i + R_j) is among those pairs, which holds as long as
///   grain pairs:  |Δr_i| + |Δr_j| ≤ skin      ⇐  max_i |Δr_i| ≤ skin/2
///   bottom pairs: |Δr_i| ≤ skin               ⇐  the same
///   top pairs:    |Δr_i| + |Δr_piston| ≤ skin ⇐  max_i |Δr_i| + |(ΔX, ΔY)| ≤ skin
/// (Δ: motion since the build; Δx by minimum image, so wrapping q between builds is harmless).
/// is_stale tests exactly these two bounds. The force loop recomputes r from current positions
/// and keeps the pairs with ξ > 0; listed pairs that are apart simply give no force.
///
/// Storage is flat (NeighborPairs: two uint32 arrays per class) and every buffer is reused, so
/// after the first builds a rebuild allocates only if the number of pairs grows past its
/// largest so far.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "dilatancy/neighbor/cell_list.hpp"
#include "dilatancy/neighbor/pairs.hpp"
#include "dilatancy/parallel/thread_team.hpp"
#include "dilatancy/scene/box.hpp"
#include "dilatancy/scene/walls.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::neighbor {

/// q may hold more than the grains (the engine keeps the piston's X, Y after the two grain
/// blocks): only the first grains.size() entries of each block are grains.
class VerletList {
 public:
  /// skin [σ1]: the extra reach beyond contact; finite, ≥ 0 (ConfigError "neighbor.skin").
  explicit VerletList(double skin);

  /// Rebuilds all three lists at q, with the piston row at x offset X = piston_x_offset
  /// (its disk w at (top.x[w] + X, Y), any real X) and height Y = piston_y.
  /// Throws core::ConfigError when sizes disagree, a radius is not > 0, the skin is bad, or
  /// box.Lx < 2 × the largest contact distance (then a pair could touch through two images,
  /// and a minimum-image list cannot hold both); core::NumericalError for a non-finite
  /// position or piston coordinate.
  void rebuild(const state::Coords& q, const state::Grains& grains, const scene::Box& box,
               const scene::WallRow& bottom, const scene::WallRow& top, double piston_x_offset,
               double piston_y);

  /// True when the lists may miss a contact: max_i |Δr_i| > skin/2, or max_i |Δr_i| plus the
  /// piston's displacement > skin (see the header comment); also before the first build, when
  /// the grain count changed, or when any displacement is NaN.
  [[nodiscard]] bool is_stale(const state::Coords& q, double piston_x_offset, double piston_y) const noexcept;

  /// grains: each unordered pair once, in cell order (first repeats in runs; either index may
  /// be the larger); bottom, top: (grain, wall disk), grouped by grain.
  /// The test a time stepper needs: a velocity-Verlet step moves the grains before it
  /// evaluates the forces, so the lists must hold at the next positions, q + v dt to first
  /// order (the piston's next X, Y given by the caller). The second-order part ½ a dt² is
  /// covered by shrinking the bounds by kLookaheadMargin·skin (1% of a 0.3 skin is 3e-3 σ1,
  /// against ½ a dt² ≈ 1e-5 σ1 for a = 2e3 at dt = 1e-4).
  /// The check's first pass over some grains, made ahead of it (plain_lookahead).
  struct PlainLookahead {
    double max_d2 = 0.0;  // the largest |q + v dt − q_built|², x without the minimum image [σ1²]
    bool nan = false;     // some grain's was NaN
    void merge(const PlainLookahead& o) noexcept {
      max_d2 = o.max_d2 > max_d2 ? o.max_d2 : max_d2;
      nan = nan || o.nan;
    }
    /// Some grain reads as far for this limit²: !(d² <= limit²) for one of them.
    [[nodiscard]] bool reaches(double limit2) const noexcept { return nan || max_d2 > limit2; }
  };
  /// `ahead`, when given, is the merge of plain_lookahead over every grain at this q and v:
  /// then the check does not pass over the grains again unless some grain reads as far.
  [[nodiscard]] bool is_stale_for_next_step(const state::Coords& q, const state::Coords& v,
                                            double dt, double piston_x_next,
                                            double piston_y_next,
                                            const PlainLookahead* ahead = nullptr) const noexcept;
  static constexpr double kLookaheadMargin = 0.01;
  /// is_stale_for_next_step's first pass for grains [begin, end) (clamped to the grains of the
  /// build), as a largest displacement² and a NaN flag: so a thread can make it for its own
  /// grains where it has just written their q and v, and the merge of any cut of the grains
  /// gives the answer of one pass over all (a max and an OR do not depend on the order).
  [[nodiscard]] PlainLookahead plain_lookahead(const state::Coords& q, const state::Coords& v, double dt,
                                               std::size_t begin, std::size_t end) const noexcept;

  [[nodiscard]] const NeighborPairs& pairs() const noexcept { return pairs_; }
  [[nodiscard]] const PairIndices& grain_pairs() const noexcept { return pairs_.grains; }
  [[nodiscard]] const PairIndices& bottom_pairs() const noexcept { return pairs_.bottom; }
  [[nodiscard]] const PairIndices& top_pairs() const noexcept { return pairs_.top; }

  [[nodiscard]] double skin() const noexcept { return skin_; }  // [σ1]
  [[nodiscard]] std::uint64_t rebuild_count() const noexcept { return rebuilds_; }
  /// Where the lists were last built: rebuilding from these gives the same lists, pair order
  /// included, which a resumed run needs to stay bitwise identical.
  [[nodiscard]] const state::Coords& built_positions() const noexcept { return q_built_; }
  [[nodiscard]] double built_piston_x() const noexcept { return piston_x_built_; }
  [[nodiscard]] double built_piston_y() const noexcept { return piston_y_built_; }
  [[nodiscard]] const CellList& cells() const noexcept { return cells_; }

  /// Search the grain pairs on this team at every rebuild, and make the staleness check's
  /// first pass on it, from now on (nullptr or a team of 1: on the calling thread); the team
  /// must outlive the calls. The lists are the same, pair for pair: the search is cut by cells
  /// and the pieces joined in cell order; the check ORs per-block answers, over the blocks of
  /// `grain_cut` when it fits (parallel::grains_of; it must outlive the calls).
  void set_team(parallel::ThreadTeam* team, const std::vector<std::uint32_t>* grain_cut = nullptr) noexcept {
    team_ = team;
    grain_cut_ = grain_cut;
  }

 private:
  /// A wall row's disks bucketed by x column (CSR), columns ≥ R_max + R_w,max + skin wide.
  struct RowBuckets {
    std::size_t columns = 1;
    double width = 0.0;               // [σ1]
    double x_offset = 0.0;            // the row's disks at x_w + x_offset [σ1]
    std::vector<std::uint32_t> start;  // column c holds disks[start[c] .. start[c+1])
    std::vector<std::uint32_t> disks;
    std::vector<std::uint32_t> column_of_disk;
    [[nodiscard]] std::size_t column_of(const scene::Box& box, double x) const noexcept {
      return std::min(columns - 1, static_cast<std::size_t>(box.wrap(x) / width));
    }
  };

  /// One cell's candidates in the order the search meets them: the cell's own grains, then
  /// those of its forward cells, with their x, y and radius side by side.
  struct CandidateRun {
    std::vector<std::uint32_t> id;
    std::vector<double> x, y, radius;
  };

  /// The grain pairs met from cells [cell_begin, cell_end), into `out` (resized to them).
  void collect_grain_pairs(const state::Coords& q, const state::Grains& grains, std::size_t cell_begin,
                           std::size_t cell_end, CandidateRun& run, PairIndices& out) const;

  /// Buckets the row's disks (at x_w + x_offset) by column.
  void bucket_row(const scene::WallRow& row, double x_offset, double max_grain_radius, RowBuckets& b) const;
  /// Appends to `out` the pairs of grains [begin, end) with the row's disks (bucketed in b, the
  /// row at height y_row), grouped by grain in ascending order.
  void collect_wall_pairs(const state::Coords& q, const state::Grains& grains, const scene::WallRow& row,
                          const RowBuckets& b, double y_row, std::size_t begin, std::size_t end,
                          PairIndices& out) const;

  [[nodiscard]] bool stale_at(const state::Coords& q, const state::Coords* v, double dt,
                              double piston_x_offset, double piston_y, double margin,
                              const PlainLookahead* ahead = nullptr) const noexcept;
  double skin_;  // [σ1]
  parallel::ThreadTeam* team_ = nullptr;  // not owned
  const std::vector<std::uint32_t>* grain_cut_ = nullptr;  // not owned: the check's blocks
  std::vector<std::size_t> cell_cuts_;       // chunk c searches cells [cut c, cut c+1)
  std::vector<NeighborPairs> chunk_pairs_;   // chunks ≥ 1: their part of the three lists
  std::vector<CandidateRun> chunk_runs_;     // per chunk: its search's buffer
  std::unique_ptr<parallel::ChunkMark[]> search_marks_;  // per chunk: its part is in pairs_.grains
  std::size_t search_marks_count_ = 0;
  std::uint64_t search_runs_ = 0;            // team searches so far: the marks' run number
  scene::Box box_{1.0};
  CellList cells_;
  RowBuckets bottom_buckets_, top_buckets_;
  NeighborPairs pairs_;
  state::Coords q_built_;           // q⁰
  std::size_t grain_count_built_ = 0;
  double piston_x_built_ = 0.0;     // [σ1] X⁰
  double piston_y_built_ = 0.0;     // [σ1] Y⁰
  std::uint64_t rebuilds_ = 0;
  bool complete_ = false;           // the last build ran to its end
};

}  // namespace dilatancy::neighbor
