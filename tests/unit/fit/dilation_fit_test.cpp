// The C1, C2 fit against ⟨δ⟩(U, γ) made by the reduced model itself: the algebraic start is
// exact on exact data, NLopt recovers C1, C2 from noisy data, an optimum outside the bounds
// is reported on the bound, and the bootstrap's tools (indices, percentiles, correlations).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/fit/bootstrap.hpp"
#include "dilatancy/fit/dilation_fit.hpp"
#include "dilatancy/reduced/balance_model.hpp"
#include "dilatancy/reduced/grid.hpp"

namespace dilatancy::fit {
namespace {

reduced::ModelParameters truth() {
  reduced::ModelParameters m;  // the paper's F(x); δ ≈ 3–60 σ1 and U_c in the data (3 to 26)
  m.C1 = 5e-3;
  m.C2 = 6e-3;
  return m;
}

/// Points of the model above `threshold`, with relative error `noise` (and that much noise).
std::vector<DilationPoint> model_points(const reduced::ModelParameters& m, double noise,
                                        std::mt19937_64* rng, double threshold = 3.0) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<DilationPoint> out;
  for (const double gamma : reduced::log_spaced(1.0, 100.0, 6))
    for (const double U : {5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 80.0}) {
      const double d = model_delta_plus(m, U, gamma);
      if (d < threshold) continue;
      const double error = noise * d;
      out.push_back({U, gamma, rng ? d + error * normal(*rng) : d, error});
    }
  return out;
}

TEST(DilationFit, AlgebraicStartIsExactOnExactData) {
  // On exact δ+ the balance δ² = C2 B U³ − C1 A U²/δ holds at every point: the linear least
  // squares returns C1, C2 to round-off (the 3-row system is well conditioned here).
  const auto points = model_points(truth(), 0.05, nullptr);
  ASSERT_GE(points.size(), 10u);
  const AlgebraicStart s = algebraic_start(points, truth(), {});
  EXPECT_NEAR(s.C1 / 5e-3, 1.0, 1e-9);
  EXPECT_NEAR(s.C2 / 6e-3, 1.0, 1e-9);
  EXPECT_FALSE(s.clamped);
}

TEST(DilationFit, RecoversC1AndC2FromNoisyData) {
  // 5% noise: C2 is set by the large-U slope to a few %, C1 (through U_c) to ~10–20%.
  // Allow 4 standard errors of the mean over 10 seeds, estimated from their spread.
  std::vector<double> c1, c2;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    std::mt19937_64 rng(seed);
    const auto points = model_points(truth(), 0.05, &rng);
    DilationFitOptions o;
    o.minimizer.global_evaluations = 600;
    const DilationFit fit = fit_dilation(points, truth(), o);
    c1.push_back(fit.C1);
    c2.push_back(fit.C2);
    EXPECT_LE(fit.chi2, fit.start_chi2 + 1e-9) << "NLopt must not end worse than its start";
    // The fit evaluates δ+ by scaling the universal curve; the reduced model's own
    // evaluate_point must give the same χ² (up to rounding in the roots: 1e-9 relative).
    reduced::ModelParameters fitted = truth();
    fitted.C1 = fit.C1;
    fitted.C2 = fit.C2;
    EXPECT_NEAR(fit.chi2, dilation_chi2(points, fitted), 1e-9 * fit.chi2);
    EXPECT_EQ(fit.on_bound, (std::vector<int>{0, 0}));
    EXPECT_TRUE(points_at_jump(points, fitted).empty()) << "a true minimum has no run at its U_c";
    ASSERT_EQ(fit.stages.size(), 2u);
    EXPECT_TRUE(fit.stages[1].succeeded()) << fit.stages[1].result_text;
    // χ² of an honest fit to n points with 2 parameters: n − 2 ± sqrt(2(n − 2)); 5σ.
    const double dof = static_cast<double>(points.size()) - 2.0;
    EXPECT_LT(fit.chi2, dof + 5.0 * std::sqrt(2.0 * dof));
  }
  const ParameterSpread s1 = spread(c1), s2 = spread(c2);
  double m1 = 0, m2 = 0;
  for (std::size_t i = 0; i < c1.size(); ++i) m1 += c1[i] / 10.0, m2 += c2[i] / 10.0;
  EXPECT_NEAR(m1, 5e-3, 4.0 * s1.sd / std::sqrt(10.0) + 1e-6);
  EXPECT_NEAR(m2, 6e-3, 4.0 * s2.sd / std::sqrt(10.0) + 1e-6);
  EXPECT_LT(s2.sd / 6e-3, 0.05);
  std::printf("[ measured ] C1 = %.4g +- %.2g, C2 = %.4g +- %.2g over 10 noisy sweeps (truth 5e-3, 6e-3)\n",
              m1, s1.sd, m2, s2.sd);
}

TEST(DilationFit, FindsTheRunsAtTheModelsJump) {
  // χ² steps where a run's U crosses U_c(γ): a run within 1e-4 of it is reported, with the
  // model's U_c and δ_c there; one 1 % away, or at another γ, is not.
  const reduced::ModelParameters m = truth();
  const reduced::GammaState g10 = reduced::evaluate_gamma(m, 10.0);
  const std::vector<DilationPoint> points{{g10.U_c * 1.01, 10.0, 5.0, 0.1},
                                          {g10.U_c * (1.0 + 5e-5), 10.0, 5.0, 0.1},
                                          {g10.U_c, 30.0, 5.0, 0.1}};
  const std::vector<PointAtJump> at = points_at_jump(points, m);
  ASSERT_EQ(at.size(), 1u);
  EXPECT_EQ(at[0].index, 1u);
  EXPECT_EQ(at[0].U_c, g10.U_c);
  EXPECT_EQ(at[0].delta_c, g10.delta_c);
  EXPECT_GT(model_delta_plus(m, points[1].U, 10.0), 0.99 * g10.delta_c) << "above U_c: δ+ ≈ δ_c";
  EXPECT_EQ(model_delta_plus(m, g10.U_c * (1.0 - 5e-5), 10.0), 0.0) << "just below: no dilation";
}

TEST(DilationFit, AnOptimumOutsideTheBoundsIsReportedOnTheBound) {
  const auto points = model_points(truth(), 0.05, nullptr);
  DilationFitOptions o;
  o.C_max = 3e-3;  // C2 = 6e-3 lies above it
  const DilationFit fit = fit_dilation(points, truth(), o);
  EXPECT_EQ(fit.on_bound[1], +1);
  EXPECT_NEAR(fit.C2, 3e-3, 1e-12);
  EXPECT_TRUE(fit.start.clamped);
}

TEST(DilationFit, RefusesAnFThatIsNotPositiveAtTheData) {
  reduced::ModelParameters m = truth();
  const auto points = model_points(m, 0.05, nullptr);
  m.F = {-1.0, 0.0, 2.0 / 3.0, 0.0, 0.5};  // F = −1 everywhere
  EXPECT_THROW((void)fit_dilation(points, m, {}), core::NumericalError);
}

TEST(Bootstrap, IndicesAreUniformAndReproducible) {
  std::mt19937_64 a(7), b(7);
  std::vector<int> counts(5, 0);
  for (int i = 0; i < 50000; ++i) {
    const std::size_t k = uniform_index(a, 5);
    ASSERT_EQ(k, uniform_index(b, 5));
    ++counts[k];
  }
  // 10000 expected per bin, binomial sd ≈ 89: 5 sd.
  for (const int c : counts) EXPECT_NEAR(c, 10000, 450);
}

TEST(Bootstrap, ResamplesRunsConditionsOrBoth) {
  // Three conditions with 1, 2 and 3 seeds (runs 0 | 1 2 | 3 4 5).
  const std::vector<std::vector<std::size_t>> groups{{0}, {1, 2}, {3, 4, 5}};
  std::mt19937_64 rng(3);
  bool split_condition = false, mixed_within = false;
  for (int d = 0; d < 200; ++d) {
    // runs: six runs, any of them.
    const std::vector<std::size_t> runs = resample(groups, BootstrapMode::runs, rng);
    EXPECT_EQ(runs.size(), 6u);
    // conditions: three conditions, each whole (a condition's runs appear equally often).
    const std::vector<std::size_t> whole = resample(groups, BootstrapMode::conditions, rng);
    std::vector<int> count(6, 0);
    for (const std::size_t i : whole) ++count[i];
    EXPECT_EQ(count[1], count[2]);
    EXPECT_TRUE(count[3] == count[4] && count[4] == count[5]);
    // two_stage: three conditions, then seeds within them.
    const std::vector<std::size_t> both = resample(groups, BootstrapMode::two_stage, rng);
    std::vector<int> c2(6, 0);
    for (const std::size_t i : both) ++c2[i];
    split_condition = split_condition || c2[3] != c2[4] || c2[4] != c2[5];
    std::set<std::size_t> in_third;
    for (const std::size_t i : both)
      if (i >= 3) in_third.insert(i);
    mixed_within = mixed_within || in_third.size() >= 2;
  }
  EXPECT_TRUE(split_condition && mixed_within) << "two_stage must resample seeds within a condition";
  EXPECT_THROW((void)parse_bootstrap_mode("cases", "--bootstrap-mode"), core::ConfigError);
}

TEST(Bootstrap, PercentilesAndCorrelations) {
  // numpy.percentile([1, 2, 3, 4], [16, 84]) = [1.48, 3.52] (type 7).
  EXPECT_NEAR(percentile({4.0, 1.0, 3.0, 2.0}, 0.16), 1.48, 1e-12);
  EXPECT_NEAR(percentile({4.0, 1.0, 3.0, 2.0}, 0.84), 3.52, 1e-12);
  const std::vector<double> draws{1, 2, 5, 2, 4, 5, 3, 6, 5};  // columns: x, 2x, constant
  const std::vector<double> c = correlation_matrix(draws, 3);
  EXPECT_NEAR(c[1], 1.0, 1e-12);
  EXPECT_EQ(c[2], 0.0);
  EXPECT_EQ(c[8], 1.0);
}

}  // namespace
}  // namespace dilatancy::fit
