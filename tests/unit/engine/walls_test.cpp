// Rough walls of glued disks (SPEC §1): the row tiles Lx exactly over the periodic boundary,
// diameters stay in [d_min, d_max], a seed fixes the row.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/scene/box.hpp"
#include "dilatancy/scene/walls.hpp"

namespace {

using dilatancy::core::ConfigError;
using dilatancy::scene::Box;
using dilatancy::scene::make_wall_row;
using dilatancy::scene::WallRow;
using dilatancy::scene::WallRowConfig;

// Sums of ~40 numbers of size ~1.5 carry rounding of ~1e-14; 1e-12 leaves a wide margin and
// is still far below anything a contact could notice (overlaps are ~1e-4 and up).
constexpr double kTol = 1e-12;

void expect_tiles(const WallRow& row, double Lx, const WallRowConfig& c) {
  ASSERT_FALSE(row.x.empty());
  ASSERT_EQ(row.x.size(), row.radius.size());
  double sum = 0.0;
  for (std::size_t k = 0; k < row.size(); ++k) {
    const double d = 2.0 * row.radius[k];
    EXPECT_GE(d, c.d_min) << "disk " << k;
    EXPECT_LE(d, c.d_max) << "disk " << k;
    EXPECT_GE(row.x[k], 0.0);
    EXPECT_LT(row.x[k], Lx);
    sum += d;
    if (k + 1 < row.size()) {
      // neighbours touch: centre distance = R_k + R_{k+1}
      EXPECT_NEAR(row.x[k + 1] - row.x[k], row.radius[k] + row.radius[k + 1], kTol) << "disk " << k;
    }
  }
  EXPECT_NEAR(sum, Lx, kTol);
  // The last disk touches the first through the periodic boundary. With 2 disks both images
  // are at Lx/2, so the minimum image is a tie; the direct seam distance is checked always.
  const double touch = row.radius.front() + row.radius.back();
  EXPECT_NEAR(row.x.front() + Lx - row.x.back(), touch, kTol);
  if (row.size() >= 3) {
    EXPECT_NEAR(Box{Lx}.dx(row.x.front(), row.x.back()), touch, kTol);
  }
}

TEST(WallRow, TilesThePeriodExactlyForManySeedsAndWidths) {
  const WallRowConfig paper{};  // [σ1, 2σ1], SPEC §1
  for (const double Lx : {60.0, 2.5, 3.0, 7.3, 123.456, 1000.0 / 3.0}) {
    for (std::uint64_t seed = 0; seed < 40; ++seed) {
      std::mt19937_64 rng(seed);
      SCOPED_TRACE("Lx = " + std::to_string(Lx) + ", seed = " + std::to_string(seed));
      expect_tiles(make_wall_row(Lx, rng, paper), Lx, paper);
    }
  }
}

TEST(WallRow, NarrowDiameterRangesStillTile) {
  // d_max < 2 d_min leaves gaps of lengths no count can tile; these widths are feasible.
  const WallRowConfig narrow{1.0, 1.1};
  for (const double Lx : {60.0, 5.3, 10.5}) {
    for (std::uint64_t seed = 0; seed < 40; ++seed) {
      std::mt19937_64 rng(seed);
      SCOPED_TRACE("Lx = " + std::to_string(Lx) + ", seed = " + std::to_string(seed));
      expect_tiles(make_wall_row(Lx, rng, narrow), Lx, narrow);
    }
  }
}

TEST(WallRow, EqualDiametersGiveTheRegularRow) {
  std::mt19937_64 rng(7);
  const WallRow row = make_wall_row(60.0, rng, {1.5, 1.5});
  ASSERT_EQ(row.size(), 40u);
  for (std::size_t k = 0; k < row.size(); ++k) {
    EXPECT_DOUBLE_EQ(row.radius[k], 0.75);
    EXPECT_NEAR(row.x[k], 0.75 + 1.5 * static_cast<double>(k), kTol);
  }
}

TEST(WallRow, SameSeedSameRowOtherSeedOtherRow) {
  std::mt19937_64 a(42), b(42), c(43);
  const WallRow ra = make_wall_row(60.0, a), rb = make_wall_row(60.0, b), rc = make_wall_row(60.0, c);
  EXPECT_EQ(ra.x, rb.x);  // bit for bit: the draw does not depend on the standard library
  EXPECT_EQ(ra.radius, rb.radius);
  EXPECT_NE(ra.radius, rc.radius);
  // the next row from the same stream (the piston after the bottom wall) is another row
  const WallRow ra2 = make_wall_row(60.0, a);
  EXPECT_NE(ra.radius, ra2.radius);
}

TEST(WallRow, DiametersAreSpreadOverTheRange) {
  // 400 rows of Lx = 60 hold ~16000 disks. Uniform on [1, 2]: mean 1.5, sd 0.289, so the
  // sampling error of the mean is ~0.002; the closure moves each disk by at most ~1% and
  // averages out over rows to well below 0.01. 0.01 therefore flags a biased closure, and the
  // extremes must come within 1% of both ends.
  std::mt19937_64 rng(2024);
  double sum = 0.0, lo = 3.0, hi = 0.0;
  std::size_t count = 0;
  for (int r = 0; r < 400; ++r) {
    const WallRow row = make_wall_row(60.0, rng);
    for (const double R : row.radius) {
      sum += 2.0 * R;
      lo = std::min(lo, 2.0 * R);
      hi = std::max(hi, 2.0 * R);
      ++count;
    }
  }
  EXPECT_NEAR(sum / static_cast<double>(count), 1.5, 0.01);
  EXPECT_LT(lo, 1.01);
  EXPECT_GT(hi, 1.99);
}

void expect_rejected(double Lx, const WallRowConfig& c, const std::string& key) {
  std::mt19937_64 rng(1);
  try {
    (void)make_wall_row(Lx, rng, c);
    ADD_FAILURE() << "accepted Lx = " << Lx << ", d = [" << c.d_min << ", " << c.d_max << "]";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
  }
}

TEST(WallRow, BadInputNamesTheParameter) {
  expect_rejected(2.0, {}, "box.Lx");                  // Lx must exceed d_max
  expect_rejected(1.5, {}, "box.Lx");
  expect_rejected(std::nan(""), {}, "box.Lx");
  expect_rejected(60.0, {0.0, 2.0}, "walls.d_min");
  expect_rejected(60.0, {-1.0, 2.0}, "walls.d_min");
  expect_rejected(60.0, {1.0, 0.5}, "walls.d_max");
  expect_rejected(60.0, {1.0, INFINITY}, "walls.d_max");
  expect_rejected(2.3, {1.0, 1.1}, "box.Lx");          // 2 disks: ≤ 2.2, 3 disks: ≥ 3
  expect_rejected(60.1, {1.5, 1.5}, "box.Lx");         // not a multiple of 1.5
}

TEST(WallRow, MaxRadius) {
  std::mt19937_64 rng(3);
  const WallRow row = make_wall_row(60.0, rng);
  EXPECT_EQ(dilatancy::scene::max_radius(row), *std::max_element(row.radius.begin(), row.radius.end()));
  EXPECT_EQ(dilatancy::scene::max_radius(WallRow{}), 0.0);
}

}  // namespace
