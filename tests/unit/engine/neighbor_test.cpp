// Neighbour search against the O(N²) oracle (STYLE P9, jax-md's test_nve_neighbor_list), plus
// the box's minimum image and the state views it relies on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/neighbor/all_pairs.hpp"
#include "dilatancy/neighbor/cell_list.hpp"
#include "dilatancy/neighbor/touch_flags.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/parallel/thread_team.hpp"
#include "dilatancy/scene/box.hpp"
#include "dilatancy/scene/walls.hpp"
#include "dilatancy/state/state.hpp"

namespace {

namespace nb = dilatancy::neighbor;
namespace sc = dilatancy::scene;
namespace st = dilatancy::state;
using PairSet = std::set<std::pair<std::uint32_t, std::uint32_t>>;

// ---------------------------------------------------------------------------------------------
// state views

TEST(State, ComponentsAreConstCorrectViewsOfTheTwoBlocks) {
  st::Coords q{0.0, 1.0, 2.0, 10.0, 11.0, 12.0};
  auto v = st::components(q, 3);
  static_assert(std::is_same_v<decltype(v.x)::element_type, double>);
  v.y[1] = -11.0;
  EXPECT_EQ(q[4], -11.0);
  const st::Coords& cq = q;
  const auto cv = st::components(cq, 3);
  static_assert(std::is_same_v<decltype(cv.x)::element_type, const double>);
  EXPECT_EQ(cv.x[2], 2.0);
  EXPECT_EQ(cv.y[0], 10.0);
  EXPECT_EQ(st::grain_count(q), 3u);
}

// ---------------------------------------------------------------------------------------------
// box

TEST(Box, MinimumImageIsTheNearestImage) {
  const sc::Box box{60.0};
  EXPECT_EQ(box.dx(5.0, 2.0), 3.0);          // plain difference, bit for bit
  EXPECT_NEAR(box.dx(0.1, 59.9), 0.2, 1e-12);
  EXPECT_NEAR(box.dx(59.9, 0.1), -0.2, 1e-12);
  EXPECT_EQ(box.dx(30.0, 0.0), 30.0);        // a tie stays as given
  EXPECT_EQ(box.dx(0.0, 30.0), -30.0);
  // unwrapped positions: differences of several periods
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-200.0, 200.0);
  for (int t = 0; t < 2000; ++t) {
    const double a = u(rng), b = u(rng);
    const double d = box.dx(a, b);
    ASSERT_LE(std::abs(d), 30.0);
    const double k = (a - b - d) / 60.0;  // a − b − d must be a multiple of Lx
    ASSERT_NEAR(k, std::round(k), 1e-12) << a << " " << b;
  }
  // a difference of exactly k periods plus a little keeps the little to round-off
  EXPECT_NEAR(box.dx(0.3 + 3 * 60.0, 0.1), 0.2, 1e-12);
  EXPECT_NEAR(box.dx(0.1, 0.3 - 5 * 60.0), -0.2, 1e-12);
  EXPECT_NEAR(box.dx(1e6 + 0.25, 0.0), 0.25 + 1e6 - 60.0 * std::round(1e6 / 60.0), 1e-9);
}

TEST(Box, DisplacementIsBitwiseTheIeeeRemainderWithoutCallingIt) {
  // dx replaces remainder(d, Lx) by sign(d)·(|d| − Lx) for Lx/2 < |d| < 3Lx/2 (exact by
  // Sterbenz): the results of every run depend on these bits, so they are compared as bits,
  // across the edges of that range (±Lx/2, ±3Lx/2, their neighbours) and at random, for the
  // paper's Lx and the widest tiled bench box.
  for (const double Lx : {60.0, 15.0, 15000.0}) {
    const sc::Box box{Lx};
    const auto reference = [Lx](double d) { return std::abs(d) > 0.5 * Lx ? std::remainder(d, Lx) : d; };
    std::vector<double> d = {0.0, -0.0, 0.5 * Lx, -0.5 * Lx, 1.5 * Lx, -1.5 * Lx, Lx, -Lx, 2.0 * Lx, 1e6, -1e6};
    for (const double edge : {0.5 * Lx, 1.5 * Lx, Lx})
      for (const double sign : {1.0, -1.0}) {
        d.push_back(std::nextafter(sign * edge, 0.0));
        d.push_back(std::nextafter(sign * edge, sign * 1e300));
      }
    std::mt19937_64 rng(17);
    std::uniform_real_distribution<double> u(-3.0 * Lx, 3.0 * Lx);
    for (int t = 0; t < 20000; ++t) d.push_back(u(rng));
    for (const double x : d) {
      const double want = reference(x), got = box.dx(x, 0.0), image = box.image(x);
      ASSERT_EQ(std::memcmp(&want, &got, sizeof want), 0) << "Lx " << Lx << ", d " << x << ": " << got << " vs " << want;
      // The force loop subtracts first and takes image() of the x lane only when
      // is_own_image() says the difference is not already its own minimum image.
      ASSERT_EQ(std::memcmp(&want, &image, sizeof want), 0) << "Lx " << Lx << ", image of " << x;
      ASSERT_EQ(box.is_own_image(x), std::abs(x) <= 0.5 * Lx) << "Lx " << Lx << ", d " << x;
      if (box.is_own_image(x)) {
        ASSERT_EQ(std::memcmp(&x, &image, sizeof x), 0) << "Lx " << Lx << ", d " << x;
      }
    }
    EXPECT_FALSE(box.is_own_image(std::nan("")));  // so NaN takes image(), which keeps it NaN
    EXPECT_TRUE(std::isnan(box.image(std::nan(""))));
  }
}

TEST(TouchFlags, SetFlagsAreVisitedInOrderAndNothingPastTheCount) {
  // Random 0/1 flags, for counts that end inside a word, on a word's edge and in a later word;
  // the bytes past the count are set to 1 first, so a walk that read them would visit them.
  std::mt19937_64 rng(5);
  for (const std::size_t count : {std::size_t{0}, std::size_t{1}, std::size_t{63}, std::size_t{64},
                                  std::size_t{65}, std::size_t{200}, std::size_t{256}}) {
    std::vector<std::uint8_t> flags(256, 1);
    std::vector<std::size_t> want;
    for (std::size_t c = 0; c < count; ++c) {
      flags[c] = static_cast<std::uint8_t>(rng() & 1u);
      if (flags[c] != 0) want.push_back(c);
    }
    std::vector<std::size_t> got;
    dilatancy::neighbor::for_each_flagged(flags.data(), count, [&](std::size_t c) { got.push_back(c); });
    EXPECT_EQ(got, want) << "count " << count;
  }
  std::vector<std::uint8_t> word(64, 0);
  word[0] = word[17] = word[63] = 1;
  EXPECT_EQ(dilatancy::neighbor::flag_bits(word.data()), (1ull << 0) | (1ull << 17) | (1ull << 63));
}

TEST(Box, WrapLandsInTheHalfOpenPeriod) {
  const sc::Box box{60.0};
  EXPECT_EQ(box.wrap(12.5), 12.5);
  EXPECT_EQ(box.wrap(60.0), 0.0);
  EXPECT_EQ(box.wrap(0.0), 0.0);
  EXPECT_NEAR(box.wrap(-0.5), 59.5, 1e-12);
  EXPECT_NEAR(box.wrap(185.0), 5.0, 1e-12);
  EXPECT_NEAR(box.wrap(-185.0), 55.0, 1e-12);
  for (const double x : {-1e-17, -1e-300, -60.0, -120.0, 1e20, -1e20, 60.0 - 1e-15, 3 * 60.0 - 1e-14}) {
    const double w = box.wrap(x);
    EXPECT_GE(w, 0.0) << x;
    EXPECT_LT(w, 60.0) << x;
  }
  EXPECT_TRUE(std::isnan(box.wrap(std::nan(""))));
  EXPECT_NEAR(box.shift(59.0, 2.5), 1.5, 1e-12);
  EXPECT_NEAR(box.shift(1.0, -2.5), 58.5, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// random dense binary scenes

struct Scene {
  st::Coords q;
  st::Grains grains;
  sc::Box box{60.0};
  sc::WallRow bottom, top;
  double X = 0.0;  // [σ1] piston x offset
  double Y = 0.0;  // [σ1] piston height
};

/// N disks, σ1 = 1 and σ2 = 1.4 50/50, at area fraction φ between the walls y ∈ [0, Y], at
/// uniformly random places (overlaps are many, which is what a neighbour test wants: dense
/// contacts of both species and with both walls). Some x are unwrapped by a few periods and
/// a few grains poke into the walls, since the lists must not assume tidy positions.
Scene random_scene(std::uint64_t seed, std::size_t n, double Lx, double phi = 0.8) {
  std::mt19937_64 rng(seed);
  Scene s;
  s.box = sc::Box{Lx};
  s.grains.radius.resize(n);
  s.grains.species.resize(n);
  double area = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    s.grains.species[i] = static_cast<std::uint8_t>(i % 2);
    s.grains.radius[i] = s.grains.species[i] == 0 ? 0.5 : 0.7;
    area += std::numbers::pi * s.grains.radius[i] * s.grains.radius[i];
  }
  s.Y = area / (phi * Lx);
  s.bottom = sc::make_wall_row(Lx, rng);
  s.top = sc::make_wall_row(Lx, rng);
  std::uniform_real_distribution<double> ux(0.0, Lx), uy(-0.3, s.Y + 0.3), unit(0.0, 1.0);
  s.X = -3.7 * Lx + Lx * unit(rng);  // unwrapped, like U·t
  s.q.resize(2 * n);
  auto p = st::components(s.q, n);
  for (std::size_t i = 0; i < n; ++i) {
    p.x[i] = ux(rng);
    if (unit(rng) < 0.2) p.x[i] += Lx * std::floor(5.0 * unit(rng) - 2.0);
    p.y[i] = uy(rng);
  }
  return s;
}

PairSet grain_set(const nb::PairIndices& pairs) {
  PairSet out;
  for (std::size_t k = 0; k < pairs.size(); ++k)
    out.emplace(std::min(pairs.first[k], pairs.second[k]), std::max(pairs.first[k], pairs.second[k]));
  return out;
}

PairSet wall_set(const nb::PairIndices& pairs) {
  PairSet out;
  for (std::size_t k = 0; k < pairs.size(); ++k) out.emplace(pairs.first[k], pairs.second[k]);
  return out;
}

/// The listed pairs still in contact (r < R_i + R_j) at q, piston at (X, Y).
nb::NeighborPairs contacts_in_list(const nb::NeighborPairs& list, const Scene& s) {
  const std::size_t n = s.grains.size();
  const auto p = st::components(s.q, n);
  const auto& R = s.grains.radius;
  nb::NeighborPairs out;
  for (std::size_t k = 0; k < list.grains.size(); ++k) {
    const auto i = list.grains.first[k], j = list.grains.second[k];
    if (nb::within(s.box.dx(p.x[i], p.x[j]), p.y[i] - p.y[j], R[i] + R[j])) out.grains.push_back(i, j);
  }
  for (std::size_t k = 0; k < list.bottom.size(); ++k) {
    const auto i = list.bottom.first[k], w = list.bottom.second[k];
    if (nb::within(s.box.dx(p.x[i], s.bottom.x[w]), p.y[i], R[i] + s.bottom.radius[w])) out.bottom.push_back(i, w);
  }
  for (std::size_t k = 0; k < list.top.size(); ++k) {
    const auto i = list.top.first[k], w = list.top.second[k];
    if (nb::within(s.box.dx(p.x[i], s.top.x[w] + s.X), p.y[i] - s.Y, R[i] + s.top.radius[w]))
      out.top.push_back(i, w);
  }
  return out;
}

void expect_same(const nb::NeighborPairs& got, const nb::NeighborPairs& oracle) {
  const PairSet g = grain_set(got.grains);
  EXPECT_EQ(g.size(), got.grains.size()) << "a grain pair is listed twice";
  EXPECT_TRUE(g == grain_set(oracle.grains)) << "grain pairs: " << g.size() << " vs " << oracle.grains.size();
  const PairSet b = wall_set(got.bottom), t = wall_set(got.top);
  EXPECT_EQ(b.size(), got.bottom.size());
  EXPECT_EQ(t.size(), got.top.size());
  EXPECT_TRUE(b == wall_set(oracle.bottom)) << "bottom pairs: " << b.size() << " vs " << oracle.bottom.size();
  EXPECT_TRUE(t == wall_set(oracle.top)) << "top pairs: " << t.size() << " vs " << oracle.top.size();
}

nb::NeighborPairs oracle(const Scene& s, double skin) {
  return nb::all_pairs(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y, skin);
}

struct Case {
  std::size_t n;
  double Lx;
  double skin;
  std::size_t columns;  // expected cell-list columns: ≤ 2 exercises the narrow-box stencil
};

// cell = 2 R_max + skin = 1.4 + skin. Lx ≥ 3.4 is required (twice the largest contact distance,
// grain 0.7 + wall disk 1.0), so one column needs a big skin.
const Case kCases[] = {
    {2000, 60.0, 0.3, 35}, {1000, 17.0, 0.4, 9}, {500, 5.0, 0.3, 2},
    {500, 3.5, 0.3, 2},    {400, 4.0, 2.0, 1},   {600, 9.0, 0.0, 6},
    {1500, 200.0, 0.3, 117},  // wider than tall: cells numbered column by column (cell_of)
};

TEST(VerletList, MatchesAllPairsOnDenseBinaryPackings) {
  for (const Case& c : kCases) {
    for (const std::uint64_t seed : {1u, 2u, 3u}) {
      SCOPED_TRACE("N = " + std::to_string(c.n) + ", Lx = " + std::to_string(c.Lx) +
                   ", skin = " + std::to_string(c.skin) + ", seed = " + std::to_string(seed));
      const Scene s = random_scene(seed, c.n, c.Lx);
      nb::VerletList list(c.skin);
      list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
      EXPECT_EQ(list.cells().columns(), c.columns);
      const nb::NeighborPairs expected = oracle(s, c.skin);
      // the scenes really are dense (≥ 1 contact a grain even at skin 0) and touch both walls
      EXPECT_GT(expected.grains.size(), c.n);
      EXPECT_GT(expected.bottom.size(), 0u);
      EXPECT_GT(expected.top.size(), 0u);
      expect_same(list.pairs(), expected);
    }
  }
}

TEST(CellList, CandidatesCoverEveryPairOnceAndNoGrainWithItself) {
  std::size_t column_major = 0;
  for (const Case& c : kCases) {
    const Scene s = random_scene(11, c.n, c.Lx);
    const double range = 1.4 + c.skin;
    nb::CellList cells;
    cells.rebuild(s.q, s.grains.size(), s.box, range);
    ASSERT_EQ(cells.columns(), c.columns);
    EXPECT_EQ(cells.column_major(), cells.columns() > cells.rows()) << "Lx = " << c.Lx;
    column_major += cells.column_major() ? 1 : 0;
    EXPECT_GE(cells.cell_width(), range);
    EXPECT_GE(cells.cell_height(), range);
    std::vector<std::uint32_t> seen_in_cells;
    for (std::size_t k = 0; k < cells.cell_count(); ++k)
      for (const auto i : cells.grains_in(k)) seen_in_cells.push_back(i);
    std::sort(seen_in_cells.begin(), seen_in_cells.end());
    ASSERT_EQ(seen_in_cells.size(), c.n);
    for (std::size_t i = 0; i < c.n; ++i) ASSERT_EQ(seen_in_cells[i], i);

    PairSet candidates;
    std::size_t calls = 0, self = 0;
    cells.for_each_candidate_pair([&](std::uint32_t i, std::uint32_t j) {
      ++calls;
      if (i == j) ++self;
      candidates.emplace(std::min(i, j), std::max(i, j));
    });
    EXPECT_EQ(self, 0u);
    EXPECT_EQ(calls, candidates.size()) << "Lx = " << c.Lx << ": a pair was offered twice";
    const PairSet within = grain_set(oracle(s, c.skin).grains);
    EXPECT_TRUE(std::includes(candidates.begin(), candidates.end(), within.begin(), within.end()))
        << "Lx = " << c.Lx;
  }
  EXPECT_GT(column_major, 0u) << "no case exercised the column-by-column numbering";
}

TEST(VerletList, FindsHandPlacedPairsAcrossThePeriodicBoundary) {
  // Lx = 20, both species, straddling x = 0 ≡ Lx, in raw and in wrapped coordinates.
  Scene s;
  s.box = sc::Box{20.0};
  std::mt19937_64 rng(9);
  s.bottom = sc::make_wall_row(20.0, rng);
  s.top = sc::make_wall_row(20.0, rng);
  s.Y = 30.0;
  s.X = -s.top.x[0] - 40.0;  // top disk 0 centred on x = 0 (two periods back)
  //                       x                y       R
  const double g[][3] = {{0.2, 10.0, 0.5},     // 0 ─┐ touch across x = 0: r = 0.5 < 1.0
                         {19.7, 10.0, 0.5},    // 1 ─┘
                         {-0.4, 15.0, 0.7},    // 2 ─┐ raw x < 0 and raw x > Lx: r = 1.3 < 1.4
                         {20.9, 15.0, 0.7},    // 3 ─┘
                         {19.95, 0.9, 0.5},    // 4: on the bottom wall's seam (disks 0 and last)
                         {40.05, 29.2, 0.7},   // 5: under top disk 0, which straddles x = 0
                         {10.0, 20.0, 0.5}};   // 6: alone
  const std::size_t n = std::size(g);
  s.q.resize(2 * n);
  s.grains.radius.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.q[i] = g[i][0];
    s.q[n + i] = g[i][1];
    s.grains.radius[i] = g[i][2];
  }
  nb::VerletList list(0.0);  // skin 0: the list is the contact set
  list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
  expect_same(list.pairs(), oracle(s, 0.0));
  const PairSet grains = grain_set(list.grain_pairs());
  EXPECT_EQ(grains, (PairSet{{0, 1}, {2, 3}}));
  const PairSet bottom = wall_set(list.bottom_pairs());
  const auto last = static_cast<std::uint32_t>(s.bottom.size() - 1);
  EXPECT_TRUE(bottom.contains({4, 0}));
  EXPECT_TRUE(bottom.contains({4, last}));
  EXPECT_TRUE(wall_set(list.top_pairs()).contains({5, 0}));
}

/// Moves every grain by a random vector shorter than max_step [σ1].
void jiggle(Scene& s, std::mt19937_64& rng, double max_step) {
  std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi), unit(0.0, 1.0);
  const std::size_t n = s.grains.size();
  auto p = st::components(s.q, n);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = angle(rng), r = max_step * unit(rng);
    p.x[i] += r * std::cos(a);
    p.y[i] += r * std::sin(a);
  }
}

TEST(VerletList, ContactsSurviveMotionBelowHalfTheSkinWithoutRebuild) {
  for (const Case& c : kCases) {
    if (c.skin == 0.0) continue;
    for (const std::uint64_t seed : {4u, 5u}) {
      SCOPED_TRACE("N = " + std::to_string(c.n) + ", Lx = " + std::to_string(c.Lx) + ", seed = " + std::to_string(seed));
      Scene s = random_scene(seed, c.n, c.Lx);
      nb::VerletList list(c.skin);
      list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
      EXPECT_FALSE(list.is_stale(s.q, s.X, s.Y));
      const st::Coords built = s.q;
      std::mt19937_64 rng(seed + 100);
      // grains up to 0.499 skin; the piston 0.45 skin (down and sheared), 0.499 + 0.45 < 1
      jiggle(s, rng, 0.499 * c.skin);
      s.X += 0.4 * c.skin;
      s.Y -= std::sqrt(0.45 * 0.45 - 0.4 * 0.4) * c.skin;
      ASSERT_FALSE(list.is_stale(s.q, s.X, s.Y));
      const nb::NeighborPairs now = oracle(s, 0.0);
      EXPECT_GT(now.grains.size(), c.n);  // plenty of contacts to lose
      expect_same(contacts_in_list(list.pairs(), s), now);

      // One grain beyond skin/2 makes the list stale; so does the piston beyond skin − max|Δr|.
      st::Coords far = built;
      far[c.n / 2] += 0.51 * c.skin;
      EXPECT_TRUE(list.is_stale(far, s.X, s.Y));
      EXPECT_TRUE(list.is_stale(s.q, s.X + 0.6 * c.skin, s.Y));
      far = s.q;
      far[c.n + 3] = std::nan("");
      EXPECT_TRUE(list.is_stale(far, s.X, s.Y));
    }
  }
}

TEST(VerletList, WithoutRebuildContactsAreLostBeyondTheSkin) {
  // The previous test has teeth: move grains up to 2 skins and the old list misses contacts.
  Scene s = random_scene(8, 1500, 30.0);
  nb::VerletList list(0.2);
  list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
  std::mt19937_64 rng(8);
  jiggle(s, rng, 0.4);
  EXPECT_TRUE(list.is_stale(s.q, s.X, s.Y));
  EXPECT_LT(contacts_in_list(list.pairs(), s).grains.size(), oracle(s, 0.0).grains.size());
}

TEST(VerletList, StaleBeforeTheFirstBuildAndWhenTheGrainCountChanges) {
  Scene s = random_scene(6, 200, 12.0);
  nb::VerletList list(0.3);
  EXPECT_TRUE(list.is_stale(s.q, s.X, s.Y));
  list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
  EXPECT_EQ(list.rebuild_count(), 1u);
  EXPECT_FALSE(list.is_stale(s.q, s.X, s.Y));
  // a wrapped copy of q is the same configuration: minimum image, not a jump of Lx
  st::Coords wrapped = s.q;
  for (std::size_t i = 0; i < 200; ++i) wrapped[i] = s.box.wrap(wrapped[i]);
  EXPECT_FALSE(list.is_stale(wrapped, s.X + 5 * s.box.Lx, s.Y));
  st::Coords fewer(s.q.begin(), s.q.end() - 2);
  EXPECT_TRUE(list.is_stale(fewer, s.X, s.Y));
}

// The force loop sums each grain's forces in list order, so the search must give the pairs of
// the cell list's walk, in its order, kept by within(): bit-for-bit results rest on it. Scenes
// with empty cells, with many grains a cell (phi = 6: heaps of overlapping disks, longer runs
// than the buffers held before), unwrapped positions, one to three columns, and on teams that
// cut the cells: there also the wall pairs and the build's positions, as on one thread.
TEST(VerletList, GrainPairsAreTheCellWalksInItsOrder) {
  struct Case {
    std::uint64_t seed;
    std::size_t n;
    double Lx, phi;
  };
  const double skin = 0.3;
  std::size_t wall_pairs = 0;
  for (const Case c : {Case{21, 400, 20.0, 0.8}, Case{22, 300, 10.0, 6.0}, Case{23, 50, 30.0, 0.05},
                       Case{24, 40, 3.5, 0.8}, Case{25, 120, 5.5, 2.0}, Case{26, 1, 10.0, 0.8}}) {
    Scene s = random_scene(c.seed, c.n, c.Lx, c.phi);
    nb::CellList cells;
    double r_max = 0.0;
    for (const double r : s.grains.radius) r_max = std::max(r_max, r);
    cells.rebuild(s.q, c.n, s.box, 2.0 * r_max + skin);
    const auto p = st::components(s.q, c.n);
    nb::PairIndices expected;
    cells.for_each_candidate_pair([&](std::uint32_t i, std::uint32_t j) {
      const double reach = s.grains.radius[i] + s.grains.radius[j] + skin;
      if (nb::within(s.box.dx(p.x[i], p.x[j]), p.y[i] - p.y[j], reach)) expected.push_back(i, j);
    });
    nb::VerletList alone(skin);  // the wall pairs and the build's positions on one thread
    alone.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
    wall_pairs += alone.bottom_pairs().size() + alone.top_pairs().size();
    for (const std::size_t threads : {1, 2, 3}) {
      dilatancy::parallel::ThreadTeam team(threads);
      nb::VerletList list(skin);
      list.set_team(&team);
      for (int build = 0; build < 2; ++build) {  // the second reuses the buffers of the first
        list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
        ASSERT_EQ(list.grain_pairs().first, expected.first) << "seed " << c.seed << ", " << threads << " threads";
        ASSERT_EQ(list.grain_pairs().second, expected.second) << "seed " << c.seed << ", " << threads << " threads";
        // The chunks collect their grains' wall pairs and copy their positions themselves.
        for (const auto& [on_team, one] : {std::pair{&list.bottom_pairs(), &alone.bottom_pairs()},
                                           std::pair{&list.top_pairs(), &alone.top_pairs()}}) {
          ASSERT_EQ(on_team->first, one->first) << "seed " << c.seed << ", " << threads << " threads";
          ASSERT_EQ(on_team->second, one->second) << "seed " << c.seed << ", " << threads << " threads";
        }
        ASSERT_EQ(list.built_positions(), s.q) << "seed " << c.seed << ", " << threads << " threads";
        ASSERT_FALSE(list.is_stale(s.q, s.X, s.Y));
      }
    }
  }
  EXPECT_GT(wall_pairs, 0u);  // the cases do reach the walls
}

TEST(VerletList, RebuildReusesItsBuffers) {
  Scene s = random_scene(10, 1000, 20.0);
  nb::VerletList list(0.3);
  list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
  const auto* grains = list.grain_pairs().first.data();
  const auto* bottom = list.bottom_pairs().first.data();
  list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
  EXPECT_EQ(list.grain_pairs().first.data(), grains);
  EXPECT_EQ(list.bottom_pairs().first.data(), bottom);
  EXPECT_EQ(list.rebuild_count(), 2u);
}

TEST(VerletList, EmptyAndSingleGrainScenes) {
  Scene s = random_scene(12, 0, 10.0);
  s.Y = 5.0;
  nb::VerletList list(0.3);
  list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
  EXPECT_EQ(list.grain_pairs().size() + list.bottom_pairs().size() + list.top_pairs().size(), 0u);
  EXPECT_FALSE(list.is_stale(s.q, s.X, s.Y));
  s.grains.radius = {0.5};
  s.q = {3.0, 0.6};
  list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
  EXPECT_EQ(list.grain_pairs().size(), 0u);
  expect_same(list.pairs(), oracle(s, 0.3));
  EXPECT_GT(list.bottom_pairs().size(), 0u);
}

template <class Error, class F>
void expect_error(F&& f, const std::string& key) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one naming " << key;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
  }
}

// A build that throws part way (a grain's position is not finite: the cell list refuses it,
// after the box was taken) leaves lists that the check calls stale, even where the last good
// build's positions would pass.
TEST(VerletList, ABuildThatThrowsLeavesListsTheCheckRefuses) {
  Scene s = random_scene(14, 100, 10.0);
  for (const std::size_t threads : {1, 2}) {
    dilatancy::parallel::ThreadTeam team(threads);
    nb::VerletList list(0.3);
    list.set_team(&team);
    list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
    ASSERT_FALSE(list.is_stale(s.q, s.X, s.Y));
    st::Coords q = s.q;
    q[5] = std::nan("");
    EXPECT_THROW(list.rebuild(q, s.grains, s.box, s.bottom, s.top, s.X, s.Y), dilatancy::core::NumericalError);
    EXPECT_TRUE(list.is_stale(s.q, s.X, s.Y)) << threads << " threads";
    list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
    EXPECT_FALSE(list.is_stale(s.q, s.X, s.Y)) << threads << " threads";
  }
}

TEST(VerletList, BadInputIsRejectedWithTheParameterNamed) {
  using dilatancy::core::ConfigError;
  using dilatancy::core::NumericalError;
  expect_error<ConfigError>([] { nb::VerletList bad(-0.1); }, "integrator.skin");
  expect_error<ConfigError>([] { nb::VerletList bad(std::nan("")); }, "integrator.skin");
  Scene s = random_scene(13, 100, 10.0);
  nb::VerletList list(0.3);
  expect_error<NumericalError>([&] {
    st::Coords q = s.q;
    q[7] = INFINITY;
    list.rebuild(q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
  }, "grain 7");
  expect_error<NumericalError>([&] { list.rebuild(s.q, s.grains, s.box, s.bottom, s.top, s.X, std::nan("")); },
                               "piston");
  expect_error<ConfigError>([&] {
    st::Coords q(s.q.begin(), s.q.end() - 1);
    list.rebuild(q, s.grains, s.box, s.bottom, s.top, s.X, s.Y);
  }, "positions");
  expect_error<ConfigError>([&] {
    st::Grains g = s.grains;
    g.radius[3] = 0.0;
    list.rebuild(s.q, g, s.box, s.bottom, s.top, s.X, s.Y);
  }, "grain 3");
  // grain 0.7 + wall disk ≤ 1.0: Lx must be ≥ 3.4 (the walls themselves only need Lx > 2)
  expect_error<ConfigError>([&] {
    const sc::WallRow row{{1.0}, {1.0}};
    list.rebuild(s.q, s.grains, sc::Box{3.3}, row, row, 0.0, s.Y);
  }, "box.Lx");
  expect_error<ConfigError>([&] {
    const sc::WallRow row{{1.0, 2.0}, {1.0}};
    list.rebuild(s.q, s.grains, s.box, row, s.top, s.X, s.Y);
  }, "bottom");
  EXPECT_EQ(list.rebuild_count(), 0u);
}

}  // namespace
