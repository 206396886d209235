#include "dilatancy/neighbor/verlet_list.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::neighbor {

namespace {

// Same margin as the cell list: a disk binned one ulp across a column border must not hide it.
constexpr double kColumnMargin = 1e-9;

std::string num(double v) { return core::format_double(v); }

double max_grain_radius(const state::Grains& grains) {
  double r_max = 0.0;
  for (std::size_t i = 0; i < grains.size(); ++i) {
    const double r = grains.radius[i];
    if (!(std::isfinite(r) && r > 0.0))
      throw core::ConfigError("radius of grain " + std::to_string(i) + " = " + num(r) +
                              ": expected a finite number > 0");
    r_max = std::max(r_max, r);
  }
  return r_max;
}

void check_row(const scene::WallRow& row, const char* name) {
  if (row.x.size() != row.radius.size())
    throw core::ConfigError(std::string(name) + " wall row: " + std::to_string(row.x.size()) +
                            " centres but " + std::to_string(row.radius.size()) + " radii");
}

}  // namespace

VerletList::VerletList(double skin) : skin_(skin) {
  if (!(std::isfinite(skin) && skin >= 0.0))
    throw core::ConfigError("integrator.skin = " + num(skin) + ": expected a finite number >= 0");
}

void VerletList::rebuild(const state::Coords& q, const state::Grains& grains, const scene::Box& box,
                         const scene::WallRow& bottom, const scene::WallRow& top, double piston_x_offset,
                         double piston_y) {
  const std::size_t n = grains.size();
  if (q.size() < 2 * n)
    throw core::ConfigError("positions hold " + std::to_string(q.size()) + " numbers: expected at "
                            "least 2 × " + std::to_string(n) + " grains");
  check_row(bottom, "bottom");
  check_row(top, "top");
  if (!(std::isfinite(piston_x_offset) && std::isfinite(piston_y)))
    throw core::NumericalError("piston position (" + num(piston_x_offset) + ", " + num(piston_y) +
                               ") is not finite at a neighbour-list rebuild");

  const double r_max = max_grain_radius(grains);
  const double r_wall = std::max(scene::max_radius(bottom), scene::max_radius(top));
  const double contact_max = n == 0 ? 0.0 : std::max(2.0 * r_max, r_max + r_wall);  // [σ1]
  if (!(box.Lx >= 2.0 * contact_max))
    throw core::ConfigError("box.Lx = " + num(box.Lx) + ": expected >= " + num(2.0 * contact_max) +
                            " (twice the largest contact distance, so no disk can touch two "
                            "periodic images of another)");

  box_ = box;
  complete_ = false;  // until the end: a build that throws leaves lists that is_stale refuses
  // n == 0 still gets a valid (empty) grid; the range only has to be positive.
  cells_.rebuild(q, n, box, n == 0 ? 1.0 : 2.0 * r_max + skin_);

  const std::size_t chunks = team_ == nullptr ? 1 : team_->size();
  chunk_runs_.resize(chunks);
  bucket_row(bottom, 0.0, r_max, bottom_buckets_);
  bucket_row(top, piston_x_offset, r_max, top_buckets_);
  pairs_.bottom.clear();
  pairs_.top.clear();
  if (chunks == 1) {
    collect_grain_pairs(q, grains, 0, cells_.cell_count(), chunk_runs_[0], pairs_.grains);
    collect_wall_pairs(q, grains, bottom, bottom_buckets_, 0.0, 0, n, pairs_.bottom);
    collect_wall_pairs(q, grains, top, top_buckets_, piston_y, 0, n, pairs_.top);
    q_built_.assign(q.begin(), q.end());
  } else {
    // Chunk c collects the pairs met from its run of cells (about n/chunks grains each) into
    // its own list; joined in chunk order they are the one-thread list, pair for pair.
    std::vector<std::size_t>& cut = cell_cuts_;
    cut.assign(chunks + 1, cells_.cell_count());
    cut[0] = 0;
    std::size_t grains_before = 0, m = 1;
    for (std::size_t c = 0; c < cells_.cell_count() && m < chunks; ++c) {
      while (m < chunks && grains_before >= n * m / chunks) cut[m++] = c;
      grains_before += cells_.grains_in(c).size();
    }
    chunk_pairs_.resize(chunks);
    if (search_marks_count_ < chunks) {
      search_marks_ = std::make_unique<parallel::ChunkMark[]>(chunks);
      search_marks_count_ = chunks;
    }
    const std::uint64_t run = ++search_runs_;
    q_built_.resize(q.size());
    // Each chunk ≥ 1 appends its part itself, once the chunk before it has appended its own:
    // so the list's lines of each part are in the cache of the core that searched it, where
    // the members' lists are then sorted from it (GranularSystem). Appended by the caller
    // after the run, they were all the caller's: at N = 64,000 on two threads the join took
    // 250-300 us and the worker read its half back at 2.6 GB/s (docs/performance.md,
    // "Session 18"). A chunk waits only for an earlier one, as the team requires, and sets its
    // mark even when it throws (the run then rethrows), so that no later chunk waits forever.
    team_->run(chunks, [&](std::size_t chunk) {
      struct MarkOnExit {
        parallel::ChunkMark& mark;
        std::uint64_t run;
        ~MarkOnExit() { mark.set(run); }
      } const appended{search_marks_[chunk], run};
      // Chunk 0 writes the lists themselves, the others their own parts.
      NeighborPairs& part = chunk == 0 ? pairs_ : chunk_pairs_[chunk];
      if (chunk > 0) {
        part.bottom.clear();
        part.top.clear();
      }
      collect_grain_pairs(q, grains, cut[chunk], cut[chunk + 1], chunk_runs_[chunk], part.grains);
      // Its grains' wall pairs (grouped by grain, so the chunks' parts joined in order are the
      // one-thread lists) and their q⁰, where the check's first pass will read them
      // (grains_of). On the caller after the run they took 160 and 130 us at N = 64,000.
      const auto [first_grain, end_grain] = parallel::grains_of(grain_cut_, n, chunks, chunk);
      collect_wall_pairs(q, grains, bottom, bottom_buckets_, 0.0, first_grain, end_grain, part.bottom);
      collect_wall_pairs(q, grains, top, top_buckets_, piston_y, first_grain, end_grain, part.top);
      std::copy(q.begin() + first_grain, q.begin() + end_grain, q_built_.begin() + first_grain);
      std::copy(q.begin() + n + first_grain, q.begin() + n + end_grain, q_built_.begin() + n + first_grain);
      if (chunk > 0) {
        search_marks_[chunk - 1].wait(run);
        pairs_.grains.append(part.grains);
        pairs_.bottom.append(part.bottom);
        pairs_.top.append(part.top);
      }
    });
    std::copy(q.begin() + 2 * n, q.end(), q_built_.begin() + 2 * n);  // the entries after the grains'
  }

  grain_count_built_ = n;
  piston_x_built_ = piston_x_offset;
  piston_y_built_ = piston_y;
  ++rebuilds_;
  complete_ = true;
}

void VerletList::collect_grain_pairs(const state::Coords& q, const state::Grains& grains, std::size_t cell_begin,
                                     std::size_t cell_end, CandidateRun& run, PairIndices& out) const {
  // CellList::for_each_candidate_pair's pairs from these cells, in its order: for grain a of a cell, the
  // later grains of the cell, then the forward cells' grains, which is the tail of the cell's
  // run after a. One loop over a copied run instead of five short ones over scattered grains
  // (about two grains a cell), and the pair stored before its test, the count advanced by it:
  // a third of the candidates pass, at random, which a branch predictor cannot learn.
  const std::size_t n = grains.size();
  const auto p = state::components(q, n);
  const double* R = grains.radius.data();
  const scene::Box box = box_;
  const double skin = skin_;
  std::size_t count = 0;
  std::array<std::size_t, 8> ahead{};
  for (std::size_t c = cell_begin; c < cell_end; ++c) {
    const auto here = cells_.grains_in(c);
    if (here.empty()) continue;
    const std::size_t n_ahead = cells_.forward_cells(c, ahead);
    std::size_t length = here.size();
    for (std::size_t k = 0; k < n_ahead; ++k) length += cells_.grains_in(ahead[k]).size();
    if (run.id.size() < length) {
      run.id.resize(length);
      run.x.resize(length);
      run.y.resize(length);
      run.radius.resize(length);
    }
    std::size_t filled = 0;
    const auto take = [&](std::span<const std::uint32_t> cell) {
      for (const std::uint32_t j : cell) {
        run.id[filled] = j;
        run.x[filled] = p.x[j];
        run.y[filled] = p.y[j];
        run.radius[filled] = R[j];
        ++filled;
      }
    };
    take(here);
    for (std::size_t k = 0; k < n_ahead; ++k) take(cells_.grains_in(ahead[k]));
    // Room for every candidate of the cell, so the stores need no test. Grown by small steps
    // within the capacity (a resize writes what it adds: the pages become resident), beyond it
    // by the vector's own growth: a rebuild like the last one allocates nothing.
    const std::size_t most = count + here.size() * length;
    if (out.first.size() < most) {
      const std::size_t step = std::min(out.first.capacity(), out.first.size() + 4096);
      const std::size_t size = std::max(most, step);
      out.first.resize(size);
      out.second.resize(size);
    }
    std::uint32_t* first = out.first.data();
    std::uint32_t* second = out.second.data();
    const std::uint32_t* id = run.id.data();
    const double* x = run.x.data();
    const double* y = run.y.data();
    const double* radius = run.radius.data();
    for (std::size_t a = 0; a < here.size(); ++a) {
      const std::uint32_t i = id[a];
      const double x_i = x[a], y_i = y[a], R_i = radius[a];
      for (std::size_t b = a + 1; b < length; ++b) {
        first[count] = i;
        second[count] = id[b];
        count += within(box.dx(x_i, x[b]), y_i - y[b], R_i + radius[b] + skin) ? 1 : 0;
      }
    }
  }
  out.first.resize(count);
  out.second.resize(count);
}

void VerletList::bucket_row(const scene::WallRow& row, double x_offset, double max_grain_radius,
                            RowBuckets& b) const {
  b.x_offset = x_offset;
  if (row.size() == 0) return;
  const double reach_max = (max_grain_radius + scene::max_radius(row) + skin_) * (1.0 + kColumnMargin);  // [σ1]
  const double fit = std::floor(box_.Lx / reach_max);
  b.columns = std::clamp<std::size_t>(fit >= 1.0 ? static_cast<std::size_t>(std::min(fit, 1e9)) : 1, 1,
                                      row.size());
  while (b.columns > 1 && box_.Lx / static_cast<double>(b.columns) < reach_max) --b.columns;
  b.width = box_.Lx / static_cast<double>(b.columns);
  // Counting sort of the disks by column, as in the cell list.
  b.start.assign(b.columns + 1, 0);
  b.disks.resize(row.size());
  b.column_of_disk.resize(row.size());
  for (std::size_t w = 0; w < row.size(); ++w) {
    b.column_of_disk[w] = static_cast<std::uint32_t>(b.column_of(box_, row.x[w] + x_offset));
    ++b.start[b.column_of_disk[w]];
  }
  for (std::size_t c = 1; c < b.columns; ++c) b.start[c] += b.start[c - 1];
  for (std::size_t w = row.size(); w-- > 0;) b.disks[--b.start[b.column_of_disk[w]]] = static_cast<std::uint32_t>(w);
  b.start[b.columns] = static_cast<std::uint32_t>(row.size());
}

void VerletList::collect_wall_pairs(const state::Coords& q, const state::Grains& grains, const scene::WallRow& row,
                                    const RowBuckets& b, double y_row, std::size_t begin, std::size_t end,
                                    PairIndices& out) const {
  if (row.size() == 0) return;
  const double r_wall = scene::max_radius(row);
  const double x_offset = b.x_offset;
  const std::size_t n = grains.size();
  const auto p = state::components(q, n);
  const auto& R = grains.radius;
  for (std::size_t i = begin; i < end; ++i) {
    const double dy = p.y[i] - y_row;  // [σ1]
    if (!(std::abs(dy) < R[i] + r_wall + skin_)) continue;  // most grains: far from this wall
    const std::size_t c = b.column_of(box_, p.x[i]);
    std::size_t cols[3] = {c, 0, 0};
    std::size_t n_cols = 1;
    if (b.columns >= 2) cols[n_cols++] = (c + 1) % b.columns;
    if (b.columns >= 3) cols[n_cols++] = (c + b.columns - 1) % b.columns;
    for (std::size_t k = 0; k < n_cols; ++k) {
      for (std::uint32_t s = b.start[cols[k]]; s < b.start[cols[k] + 1]; ++s) {
        const std::uint32_t w = b.disks[s];
        if (within(box_.dx(p.x[i], row.x[w] + x_offset), dy, R[i] + row.radius[w] + skin_))
          out.push_back(static_cast<std::uint32_t>(i), w);
      }
    }
  }
}

bool VerletList::is_stale(const state::Coords& q, double piston_x_offset, double piston_y) const noexcept {
  return stale_at(q, nullptr, 0.0, piston_x_offset, piston_y, 0.0);
}

bool VerletList::is_stale_for_next_step(const state::Coords& q, const state::Coords& v, double dt,
                                        double piston_x_next, double piston_y_next,
                                        const PlainLookahead* ahead) const noexcept {
  return stale_at(q, &v, dt, piston_x_next, piston_y_next, kLookaheadMargin * skin_, ahead);
}

namespace {

/// The staleness check's first pass (see stale_at) over grains [0, n): the largest plain
/// displacement² since the build, (x + v_x·dt − x0, y + v_y·dt − y0), or without the v terms
/// when vx is null, and whether any is NaN. Some grain reads as far for a limit exactly when
/// nan || max_d2 > limit² (PlainLookahead::reaches): a max and an OR, so any cut of the grains,
/// merged, gives the answer of one pass. Two grains at a time with SSE2 (baseline x86-64): the
/// same IEEE operations in the same order as the scalar loop (no FMA), so the same d².
VerletList::PlainLookahead lookahead_plain(const double* x, const double* y, const double* x0, const double* y0,
                                           const double* vx, const double* vy, double dt, std::size_t n) noexcept {
  VerletList::PlainLookahead out;
  std::size_t i = 0;
#if defined(__SSE2__)
  const __m128d step = _mm_set1_pd(dt);
  __m128d largest = _mm_setzero_pd(), unordered = _mm_setzero_pd();
  // maxpd returns its second operand when either is NaN: a NaN may drop the largest so far,
  // but then the NaN flag answers for it.
  const auto take = [&](__m128d d_x, __m128d d_y) {
    const __m128d d2 = _mm_add_pd(_mm_mul_pd(d_x, d_x), _mm_mul_pd(d_y, d_y));
    unordered = _mm_or_pd(unordered, _mm_cmpunord_pd(d2, d2));
    largest = _mm_max_pd(largest, d2);
  };
  if (vx == nullptr) {
    for (; i + 2 <= n; i += 2)
      take(_mm_sub_pd(_mm_loadu_pd(x + i), _mm_loadu_pd(x0 + i)), _mm_sub_pd(_mm_loadu_pd(y + i), _mm_loadu_pd(y0 + i)));
  } else {
    for (; i + 2 <= n; i += 2) {
      const __m128d px = _mm_add_pd(_mm_loadu_pd(x + i), _mm_mul_pd(_mm_loadu_pd(vx + i), step));
      const __m128d py = _mm_add_pd(_mm_loadu_pd(y + i), _mm_mul_pd(_mm_loadu_pd(vy + i), step));
      take(_mm_sub_pd(px, _mm_loadu_pd(x0 + i)), _mm_sub_pd(py, _mm_loadu_pd(y0 + i)));
    }
  }
  double lanes[2];
  _mm_storeu_pd(lanes, largest);
  out.max_d2 = lanes[1] > lanes[0] ? lanes[1] : lanes[0];
  out.nan = _mm_movemask_pd(unordered) != 0;
#endif
  for (; i < n; ++i) {
    const double d_x = vx == nullptr ? x[i] - x0[i] : x[i] + vx[i] * dt - x0[i];
    const double d_y = vy == nullptr ? y[i] - y0[i] : y[i] + vy[i] * dt - y0[i];
    const double d2 = d_x * d_x + d_y * d_y;
    if (d2 != d2) out.nan = true;
    else if (d2 > out.max_d2) out.max_d2 = d2;
  }
  return out;
}

}  // namespace

VerletList::PlainLookahead VerletList::plain_lookahead(const state::Coords& q, const state::Coords& v, double dt,
                                                       std::size_t begin, std::size_t end) const noexcept {
  const std::size_t n = grain_count_built_;
  if (q.size() != q_built_.size() || v.size() < 2 * n) return {0.0, true};  // stale_at answers first
  end = std::min(end, n);
  if (begin >= end) return {};
  return lookahead_plain(q.data() + begin, q.data() + n + begin, q_built_.data() + begin,
                         q_built_.data() + n + begin, v.data() + begin, v.data() + n + begin, dt, end - begin);
}

bool VerletList::stale_at(const state::Coords& q, const state::Coords* v, double dt,
                          double piston_x_offset, double piston_y, double margin,
                          const PlainLookahead* ahead) const noexcept {
  if (!complete_ || rebuilds_ == 0 || q.size() != q_built_.size()) return true;
  const double piston_moved =
      std::hypot(box_.dx(piston_x_offset, piston_x_built_), piston_y - piston_y_built_);  // [σ1]
  const double limit = std::min(0.5 * skin_, skin_ - piston_moved) - margin;               // [σ1]
  if (!(limit >= 0.0)) return true;
  const double limit2 = limit * limit;
  const std::size_t n = grain_count_built_;
  const auto now = state::components(q, n);
  const auto then = state::components(q_built_, n);
  // Two passes at most. The first takes the plain difference for the x displacement, with no
  // minimum image: while a grain has moved less than the limit (< Lx/2) that difference is
  // what Box::dx returns, bit for bit, so when no grain reads as far the answer is exact; it
  // is one pass over 2N doubles, two grains at a time, no branch (lookahead_plain). If some
  // grain reads as far (about once per list life, or a grain whose x was wrapped or shifted since the
  // build: never in a run, where q is wrapped only at a rebuild, when q_built_ is taken) the
  // check is made again with Box::dx. No early exit; !(d² <= limit²) also catches NaN. On a
  // team the first pass is cut into the stepper's blocks (parallel::grains_of: each thread reads
  // the lines it has just written) and the answers OR-ed, which does not depend on the cut;
  // the rare second pass stays on the calling thread.
  const double Lx = box_.Lx;
  const double *x = now.x.data(), *y = now.y.data(), *x0 = then.x.data(), *y0 = then.y.data();
  const double* vx = v != nullptr ? v->data() : nullptr;
  const double* vy = v != nullptr ? v->data() + n : nullptr;
  // The exact pass, with the minimum image.
  const auto moved_far_exact = [&]() {
    std::uint64_t moved_far = 0;
    if (v == nullptr) {
      for (std::size_t i = 0; i < n; ++i) {
        const double d_x = box_.dx(x[i], x0[i]);
        const double d_y = y[i] - y0[i];
        moved_far |= static_cast<std::uint64_t>(!(d_x * d_x + d_y * d_y <= limit2));
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        const double d_x = box_.dx(x[i] + vx[i] * dt, x0[i]);
        const double d_y = y[i] + vy[i] * dt - y0[i];
        moved_far |= static_cast<std::uint64_t>(!(d_x * d_x + d_y * d_y <= limit2));
      }
    }
    return moved_far != 0;
  };
  const auto first_pass = [&]() {
    const std::size_t chunks = team_ == nullptr ? 1 : team_->size();
    if (chunks == 1) return lookahead_plain(x, y, x0, y0, vx, vy, dt, n);
    PlainLookahead part[parallel::ThreadTeam::kMaxSize];
    team_->run(chunks, [&](std::size_t c) noexcept {
      const auto [b, e] = parallel::grains_of(grain_cut_, n, chunks, c);
      part[c] = lookahead_plain(x + b, y + b, x0 + b, y0 + b, vx == nullptr ? nullptr : vx + b,
                                vy == nullptr ? nullptr : vy + b, dt, e - b);
    });
    PlainLookahead merged;
    for (std::size_t c = 0; c < chunks; ++c) merged.merge(part[c]);
    return merged;
  };
  // Made ahead (Simulation on a team, in the closing kick of the step before): the same pass.
  const auto far_plain = [&]() { return (ahead != nullptr ? *ahead : first_pass()).reaches(limit2); };
  if (limit < 0.5 * Lx && !far_plain()) return false;
  return moved_far_exact();
}

}  // namespace dilatancy::neighbor
