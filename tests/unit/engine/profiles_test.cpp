// The area-fraction profile splits each disk exactly between the bins it crosses (SPEC §3,
// profiles.hpp): checked against the circle-segment area in closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <vector>

#include "dilatancy/observe/profiles.hpp"

namespace dilatancy::observe {
namespace {

constexpr std::size_t kFields = 5;  // per bin: count, Σvx, Σvy, Σv², Σ area (ProfileAccumulator)

// The area of a disk of radius R below a line at distance d above its centre (d in [−R, R]),
// written independently of the accumulator's form: the segment above the line is
// R² acos(d/R) − d sqrt(R² − d²).
double segment_below(double d, double R) {
  if (d <= -R) return 0.0;
  if (d >= R) return std::numbers::pi * R * R;
  return std::numbers::pi * R * R - (R * R * std::acos(d / R) - d * std::sqrt(R * R - d * d));
}

std::vector<double> areas_of_one_disk(double y, double R, std::int64_t bins, double y_top) {
  dynamics::SceneGeometry geometry;
  geometry.grains.radius = {R};
  geometry.grains.species = {0};
  ProfileAccumulator profiles(bins, y_top, 60.0);
  const state::Coords q{1.0, y}, v{0.0, 0.0};
  profiles.add(q, v, geometry);
  const std::vector<double> sums = profiles.state();
  std::vector<double> area(static_cast<std::size_t>(bins));
  for (std::size_t b = 0; b < area.size(); ++b) area[b] = sums[kFields * b + 4];
  return area;
}

TEST(Profiles, EachBinHoldsTheDiskAreaBetweenItsLines) {
  // Bins 0.3 wide over [0, 3]: a disk of radius 0.7 at y = 1.234 crosses the lines 0.6 … 1.8.
  const double R = 0.7, y = 1.234, width = 0.3;
  const std::vector<double> area = areas_of_one_disk(y, R, 10, 3.0);
  double total = 0.0;
  for (std::size_t b = 0; b < area.size(); ++b) {
    const double bottom = static_cast<double>(b) * width, top = bottom + width;
    const double expected = segment_below(top - y, R) - segment_below(bottom - y, R);
    // Both are differences of acos/sqrt expressions of order R² ≈ 0.5: a few ulps of that.
    EXPECT_NEAR(area[b], expected, 1e-14) << "bin " << b;
    total += area[b];
  }
  EXPECT_NEAR(total, std::numbers::pi * R * R, 1e-14);
  EXPECT_EQ(area[0], 0.0);  // bins the disk does not reach get exactly nothing
  EXPECT_EQ(area[9], 0.0);
}

TEST(Profiles, TheEdgeBinsTakeWhatIsBeyondThem) {
  // Below 0 and above y_top there are no bins: the first and the last take those parts.
  const double R = 0.5, width = 0.25;
  const std::vector<double> low = areas_of_one_disk(0.1, R, 8, 2.0);
  EXPECT_NEAR(low[0], segment_below(width - 0.1, R), 1e-14);
  const std::vector<double> high = areas_of_one_disk(1.95, R, 8, 2.0);
  EXPECT_NEAR(high[7], std::numbers::pi * R * R - segment_below(1.75 - 1.95, R), 1e-14);
  const std::vector<double> above = areas_of_one_disk(5.0, R, 8, 2.0);  // wholly above y_top
  EXPECT_EQ(above[7], R * R * std::numbers::pi);
}

TEST(Profiles, EveryDiskAddsItsWholeAreaOnce) {
  // Many disks of the two species' radii at random heights: the bins' areas sum to Σ πR².
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> height(-1.0, 31.0);
  dynamics::SceneGeometry geometry;
  const std::size_t n = 2000;
  state::Coords q(2 * n), v(2 * n, 0.0);
  double expected = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double R = i % 2 == 0 ? 0.5 : 0.7;
    geometry.grains.radius.push_back(R);
    geometry.grains.species.push_back(static_cast<std::uint8_t>(i % 2));
    q[i] = 1.0;
    q[n + i] = height(random);
    expected += std::numbers::pi * R * R;
  }
  ProfileAccumulator profiles(97, 30.0, 60.0);
  profiles.add(q, v, geometry);
  const std::vector<double> sums = profiles.state();
  double total = 0.0, count = 0.0;
  for (std::size_t b = 0; b < 97; ++b) {
    total += sums[kFields * b + 4];
    count += sums[kFields * b];
  }
  EXPECT_EQ(count, static_cast<double>(n));
  // Per disk the bins telescope to πR² within a few ulps of 1. The two totals add 2000 terms
  // in different orders into sums up to 2325, each addition rounded by at most half an ulp
  // (2.3e-13): at most 4.6e-10 apart each, so 1e-9; a disk counted twice or lost is ≥ 0.78.
  EXPECT_NEAR(total, expected, 1e-9);
}

// A sample in parts (begin_sample, areas over any cut, end_sample), as two threads make it, is
// add() bit for bit: the same pieces added in the same order. Disks at random heights, some
// below 0, above y_top and NaN; fine bins (a disk over up to 15 of them) and coarse; two
// samples on top of each other, so the running sums are not zero.
TEST(Profiles, ASampleInPartsIsAddBitForBit) {
  std::mt19937_64 random(11);
  std::uniform_real_distribution<double> height(-2.0, 32.0), speed(-3.0, 3.0);
  dynamics::SceneGeometry geometry;
  const std::size_t n = 1500;
  state::Coords q(2 * n), v(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    geometry.grains.radius.push_back(i % 2 == 0 ? 0.5 : 0.7);
    geometry.grains.species.push_back(static_cast<std::uint8_t>(i % 2));
    q[i] = 1.0;
    q[n + i] = i % 500 == 7 ? std::nan("") : height(random);
    v[i] = speed(random);
    v[n + i] = speed(random);
  }
  for (const std::int64_t bins : {7, 100, 320}) {
    ProfileAccumulator whole(bins, 30.0, 60.0);
    for (const std::size_t cut : {std::size_t{0}, std::size_t{1}, n / 3, n - 1, n}) {
      ProfileAccumulator parts(bins, 30.0, 60.0);
      for (int sample = 0; sample < 2; ++sample) {
        if (cut == 0) whole.add(q, v, geometry);
        parts.begin_sample(geometry);
        parts.areas(q, geometry, cut, n);
        parts.areas(q, geometry, 0, cut);
        parts.end_sample(q, v, geometry);
      }
      const std::vector<double> a = whole.state(), b = parts.state();
      ASSERT_EQ(a.size(), b.size());
      for (std::size_t k = 0; k < a.size(); ++k)
        ASSERT_EQ(std::memcmp(&a[k], &b[k], sizeof(double)), 0) << bins << " bins, cut " << cut << ", entry " << k;
    }
  }
}

}  // namespace
}  // namespace dilatancy::observe
