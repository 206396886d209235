#include "dilatancy/fit/uc_estimate.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>

#include "dilatancy/core/error.hpp"

namespace dilatancy::fit {
namespace {

TEST(UcEstimate, InterpolatesABracketedCrossingExactlyOnALine) {
  // <delta> = 0.5 U - 0.5 crosses 1 at U = 3, between the points at 2 and 4.
  std::vector<DeltaAtU> points;
  for (const double u : {8.0, 1.0, 4.0, 2.0}) points.push_back({u, 0.5 * u - 0.5, 0.05});
  const UcEstimate e = estimate_uc(points, 1.0, "U");
  ASSERT_TRUE(e.estimated) << e.warning;
  EXPECT_TRUE(e.bracketed);
  EXPECT_NEAR(e.U_c, 3.0, 1e-14);
  EXPECT_EQ(e.U_below, 2.0);
  EXPECT_EQ(e.U_above, 4.0);
  EXPECT_EQ(e.points, 4);
  EXPECT_TRUE(e.warning.empty()) << e.warning;
  // t = 1/2: error = (ΔU/Δδ) sqrt(ε²/4 + ε²/4) = 2 * 0.05 / sqrt(2).
  EXPECT_NEAR(e.U_c_error, 2.0 * 0.05 / std::sqrt(2.0), 1e-14);
}

TEST(UcEstimate, TheLogAxisIsExactForALogarithm) {
  // <delta> = ln U crosses 1 at U = e; linear in ln U it is a straight line.
  std::vector<DeltaAtU> points;
  for (const double u : {1.0, 2.0, 4.0, 8.0}) points.push_back({u, std::log(u), 0.01});
  const UcEstimate e = estimate_uc(points, 1.0, "logU");
  ASSERT_TRUE(e.estimated);
  EXPECT_NEAR(e.U_c, std::exp(1.0), 1e-12);
  const UcEstimate linear = estimate_uc(points, 1.0, "U");
  EXPECT_GT(std::fabs(linear.U_c - std::exp(1.0)), 0.05);  // the axis matters
  EXPECT_THROW((void)estimate_uc(points, 1.0, "lnU"), core::ConfigError);
}

TEST(UcEstimate, ExtrapolatesFromTheTwoNearestPointsAndFlagsIt) {
  // Every <delta> below 1: the two highest U, 0.4 at U = 2 and 0.6 at U = 3 -> U_c = 5.
  std::vector<DeltaAtU> below{{1.0, 0.1, 0.01}, {2.0, 0.4, 0.01}, {3.0, 0.6, 0.01}};
  UcEstimate e = estimate_uc(below, 1.0, "U");
  ASSERT_TRUE(e.estimated) << e.warning;
  EXPECT_FALSE(e.bracketed);
  EXPECT_NEAR(e.U_c, 5.0, 1e-12);
  EXPECT_EQ(e.U_below, 2.0);
  EXPECT_NE(e.warning.find("extrapolated by 2"), std::string::npos) << e.warning;
  EXPECT_NE(e.method.find("extrapolation"), std::string::npos);
  // Every <delta> above 1: the two lowest U, 1.5 at 4 and 2.5 at 8 -> U_c = 2.
  std::vector<DeltaAtU> above{{4.0, 1.5, 0.01}, {8.0, 2.5, 0.01}, {16.0, 9.0, 0.01}};
  e = estimate_uc(above, 1.0, "U");
  ASSERT_TRUE(e.estimated);
  EXPECT_FALSE(e.bracketed);
  EXPECT_NEAR(e.U_c, 2.0, 1e-12);
  // A line that reaches the threshold only at U <= 0 gives no estimate.
  std::vector<DeltaAtU> steep{{4.0, 2.0, 0.01}, {8.0, 3.0, 0.01}};
  e = estimate_uc(steep, 1.0, "U");
  EXPECT_FALSE(e.estimated);
  EXPECT_TRUE(std::isnan(e.U_c));
  EXPECT_NE(e.warning.find("<= 0"), std::string::npos) << e.warning;
  // <delta> falling with U cannot be extrapolated up to the threshold.
  std::vector<DeltaAtU> falling{{1.0, 0.5, 0.01}, {2.0, 0.3, 0.01}};
  e = estimate_uc(falling, 1.0, "U");
  EXPECT_FALSE(e.estimated);
  EXPECT_NE(e.warning.find("does not rise"), std::string::npos) << e.warning;
}

TEST(UcEstimate, NoEstimateFromFewerThanTwoPoints) {
  for (const auto& points : {std::vector<DeltaAtU>{}, std::vector<DeltaAtU>{{5.0, 2.0, 0.1}}}) {
    const UcEstimate e = estimate_uc(points, 1.0, "U");
    EXPECT_FALSE(e.estimated);
    EXPECT_TRUE(std::isnan(e.U_c) && std::isnan(e.U_c_error));
    EXPECT_NE(e.warning.find("at least 2 are needed"), std::string::npos) << e.warning;
  }
}

TEST(UcEstimate, SeveralCrossingsUseTheLastUpwardOneAndWarn) {
  // Noise near the threshold: up at 1-2, down at 2-3, up again at 3-4.
  const std::vector<DeltaAtU> points{
      {1.0, 0.8, 0.05}, {2.0, 1.1, 0.05}, {3.0, 0.9, 0.05}, {4.0, 1.9, 0.05}};
  const UcEstimate e = estimate_uc(points, 1.0, "U");
  ASSERT_TRUE(e.estimated);
  EXPECT_EQ(e.U_below, 3.0);
  EXPECT_NEAR(e.U_c, 3.1, 1e-12);
  EXPECT_NE(e.warning.find("crosses the threshold 3 times"), std::string::npos) << e.warning;
}

/// Monte Carlo of U_c with the two points redrawn from their Gaussian error bars: half the
/// central 68% interval (what a 1-sigma error bar claims), and the standard deviation.
struct MonteCarlo {
  double half_width = 0.0, deviation = 0.0;
};
MonteCarlo monte_carlo_error(const std::vector<DeltaAtU>& points, const char* axis, int draws) {
  std::mt19937_64 rng(20240611);
  std::normal_distribution<double> normal;
  std::vector<double> uc;
  double sum = 0.0, sum2 = 0.0;
  for (int k = 0; k < draws; ++k) {
    std::vector<DeltaAtU> drawn = points;
    for (auto& p : drawn) p.delta += p.error * normal(rng);
    const UcEstimate e = estimate_uc(drawn, 1.0, axis);
    if (!e.estimated) continue;
    uc.push_back(e.U_c);
    sum += e.U_c;
    sum2 += e.U_c * e.U_c;
  }
  std::sort(uc.begin(), uc.end());
  const double n = static_cast<double>(uc.size());
  const double mean = sum / n;
  const auto at = [&](double q) { return uc[static_cast<std::size_t>(q * (n - 1.0))]; };
  return {0.5 * (at(0.8413) - at(0.1587)), std::sqrt((sum2 / n - mean * mean) * n / (n - 1.0))};
}

TEST(UcEstimate, PropagatedErrorMatchesMonteCarlo) {
  // Errors about a tenth of the rise between the points. U_c is a ratio of Gaussians, skewed
  // with a heavy tail toward large U, so its standard deviation exceeds what the error bar
  // means (the 68% interval): the first-order error is compared with half the Monte Carlo 68%
  // interval. 20000 draws fix that to ~1%. Tolerance 10% (the brief's). Measured: 0.975-1.004
  // in all four cases; against the standard deviation 0.81 for the ln U extrapolation by a
  // factor 3 (the tail of exp), 0.95-0.98 otherwise.
  const std::vector<DeltaAtU> bracketed{{2.0, 0.4, 0.05}, {6.0, 2.0, 0.15}};
  const std::vector<DeltaAtU> extrapolated{{1.0, 0.2, 0.02}, {2.0, 0.5, 0.03}};
  for (const char* axis : {"U", "logU"})
    for (const auto* points : {&bracketed, &extrapolated}) {
      const UcEstimate e = estimate_uc(*points, 1.0, axis);
      ASSERT_TRUE(e.estimated);
      const MonteCarlo mc = monte_carlo_error(*points, axis, 20000);
      EXPECT_NEAR(e.U_c_error / mc.half_width, 1.0, 0.10)
          << axis << (e.bracketed ? " bracketed" : " extrapolated") << ": propagated "
          << e.U_c_error << ", Monte Carlo 68% half-width " << mc.half_width;
      std::cout << "[ measured ] U_c error, " << axis
                << (e.bracketed ? " bracketed" : " extrapolated") << ": propagated "
                << e.U_c_error << ", Monte Carlo 68% half-width " << mc.half_width << " (ratio "
                << e.U_c_error / mc.half_width << "), standard deviation " << mc.deviation
                << " (ratio " << e.U_c_error / mc.deviation << ")\n";
    }
}

TEST(UcEstimate, WarnsWhenThePointsAreWithinTheirErrorBars) {
  const std::vector<DeltaAtU> close{{2.0, 0.95, 0.1}, {3.0, 1.05, 0.1}};
  const UcEstimate e = estimate_uc(close, 1.0, "U");
  ASSERT_TRUE(e.estimated);
  EXPECT_NE(e.warning.find("less than 2 error bars"), std::string::npos) << e.warning;
}

TEST(UcEstimate, SeedsAtOneUAreAveragedAndTheirScatterCounts) {
  CollectedPoint a, b, c;
  a.U = b.U = 2.0;
  a.mean_delta = 1.0;
  b.mean_delta = 3.0;  // far apart against their error bars: the scatter decides the error
  a.mean_delta_error = b.mean_delta_error = 0.1;
  c.U = 1.0;
  c.mean_delta = 0.5;
  c.mean_delta_error = 0.2;
  const auto averaged = average_over_seeds({a, b, c});
  ASSERT_EQ(averaged.size(), 2u);
  EXPECT_EQ(averaged[0].U, 1.0);
  EXPECT_EQ(averaged[0].error, 0.2);
  EXPECT_EQ(averaged[1].delta, 2.0);
  EXPECT_NEAR(averaged[1].error, 1.0, 1e-14);  // s/sqrt(n) = sqrt(2)/sqrt(2)
  b.mean_delta = 1.01;  // now the error bars dominate: sqrt(0.1² + 0.1²)/2
  EXPECT_NEAR(average_over_seeds({a, b})[0].error, std::sqrt(0.02) / 2.0, 1e-14);
}

TEST(UcEstimate, GroupsByLawAndGamma) {
  std::vector<CollectedPoint> points;
  auto add = [&](const char* law, double gamma, double u, double delta) {
    CollectedPoint p;
    p.law = law;
    p.gamma = gamma;
    p.U = u;
    p.mean_delta = delta;
    p.mean_delta_error = 0.01;
    points.push_back(p);
  };
  add("hooke", 10, 1, 0.0);
  add("hooke", 10, 3, 2.0);   // U_c = 2
  add("hooke", 30, 2, 0.5);
  add("hooke", 30, 6, 1.5);   // U_c = 4
  add("hertz", 10, 5, 3.0);   // one point: no estimate
  const auto uc = estimate_uc(points, UcOptions{});
  ASSERT_EQ(uc.size(), 3u);
  EXPECT_EQ(uc[0].law, "hertz");
  EXPECT_FALSE(uc[0].estimated);
  EXPECT_EQ(uc[1].gamma, 10.0);
  EXPECT_NEAR(uc[1].U_c, 2.0, 1e-12);
  EXPECT_EQ(uc[2].gamma, 30.0);
  EXPECT_NEAR(uc[2].U_c, 4.0, 1e-12);
  UcOptions half;
  half.uc_threshold = 0.5;
  EXPECT_NEAR(estimate_uc(points, half)[1].U_c, 1.5, 1e-12);
}

TEST(UcEstimate, RefinementHalvesTheBracket) {
  const UcEstimate e = estimate_uc({{2.0, 0.5, 0.05}, {6.0, 2.5, 0.05}}, 1.0, "U");  // U_c = 3
  EXPECT_EQ(suggest_refinement(e), (std::vector<double>{2.5, 3.0, 4.5}));
  const UcEstimate far = estimate_uc({{1.0, 0.1, 0.01}, {2.0, 0.2, 0.01}}, 1.0, "U");  // U_c = 10
  const auto u = suggest_refinement(far);
  ASSERT_EQ(u.size(), 3u);
  EXPECT_EQ(u[1], 10.0);
  EXPECT_LT(u[0], 10.0);
  EXPECT_GT(u[2], 10.0);
  EXPECT_TRUE(suggest_refinement(estimate_uc({}, 1.0, "U")).empty());
}

}  // namespace
}  // namespace dilatancy::fit
