// Local exponents of the reduced model (SPEC §4): exact limits for pure-power F, the paper's
// F's numbers, and the analytic derivatives against finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dilatancy/core/error.hpp"
#include "dilatancy/reduced/balance_model.hpp"
#include "random_model.hpp"

namespace dilatancy::reduced {
namespace {

ModelParameters pure_power(double c, double exponent) {
  ModelParameters p;
  p.F = {0.0, c, exponent, 0.0, 0.5};
  return p;
}

TEST(Exponents, PurePowerFGivesTheTheorysLargeULimits) {
  // F = c x^{2/3} → δ ~ U^{3/2} γ^{−1/2};  F = c x^{5/9} → δ ~ U^{3/2} γ^{−2/3}  (SPEC §4).
  // The correction to the limit is O(u^{−5/2}); at u = 1e4 it is ~1e-10, far below 1e-6.
  for (const auto& [exponent, gamma_slope] : {std::pair{2.0 / 3.0, -0.5}, {5.0 / 9.0, -2.0 / 3.0}}) {
    for (const double gamma : {0.01, 1.0, 100.0, 1e4}) {
      const GammaState g = evaluate_gamma(pure_power(2.0, exponent), gamma);
      const PointState p = evaluate_point(g, 1e4 * g.U_c);
      EXPECT_NEAR(*p.dlndelta_dlngamma, gamma_slope, 1e-6) << "gamma=" << gamma;
      EXPECT_NEAR(*p.dlndelta_dlnU, 1.5, 1e-6);
      EXPECT_NEAR(p.delta_plus / p.asymptote, 1.0, 1e-6);
      EXPECT_NEAR(g.dlnF_dlnx, exponent, 1e-14);
    }
  }
}

TEST(Exponents, PaperScalingFunctionReproducesSpecNumbers) {
  // SPEC §4: d ln F/d ln x = 0.89, 1.06, 0.18 at γ = 1, 10, 100, and the large-U γ-exponent
  // −3/2 + (3/2) d ln F/d ln x = −0.17, +0.09, −1.22 — not −1/2 or −2/3. The SPEC quotes two
  // decimals, hence 0.01 (plus rounding of its last digit).
  const ModelParameters paper;
  const double gammas[] = {1.0, 10.0, 100.0};
  const double slopes[] = {0.89, 1.06, 0.18};
  const double delta_slopes[] = {-0.17, 0.09, -1.22};
  for (int i = 0; i < 3; ++i) {
    const GammaState g = evaluate_gamma(paper, gammas[i]);
    EXPECT_NEAR(g.dlnF_dlnx, slopes[i], 0.01) << "gamma=" << gammas[i];
    const PointState p = evaluate_point(g, 1e6 * g.U_c);
    EXPECT_NEAR(*p.dlndelta_dlngamma, delta_slopes[i], 0.01) << "gamma=" << gammas[i];
  }
  // The fitted F has a minimum near x ≈ 0.0077 (γ ≈ 130): d ln F/d ln x changes sign there.
  EXPECT_LT(paper.F.log_slope(0.0070), 0.0);
  EXPECT_GT(paper.F.log_slope(0.0085), 0.0);
}

TEST(Exponents, FlippedSignOfC2GivesThePapersClaimedRange) {
  // SPEC §4: with +1.942 x^{5/9} the large-U γ-exponent lies between −0.54 and −0.69 as the
  // paper claims (over γ = 1 … 100), which suggests the printed sign is a typo.
  ModelParameters flipped;
  flipped.F.c2 = -1.942;
  for (const double gamma : {1.0, 3.0, 10.0, 30.0, 100.0}) {
    const GammaState g = evaluate_gamma(flipped, gamma);
    const PointState p = evaluate_point(g, 1e6 * g.U_c);
    EXPECT_LE(*p.dlndelta_dlngamma, -0.54 + 0.005) << "gamma=" << gamma;
    EXPECT_GE(*p.dlndelta_dlngamma, -0.69 - 0.005) << "gamma=" << gamma;
  }
}

TEST(Exponents, AnalyticDerivativesMatchFiniteDifferences) {
  std::mt19937_64 rng(11);
  int checked = 0;
  while (checked < 300) {
    const auto pt = testing::draw_point(rng);
    const GammaState g = evaluate_gamma(pt.params, pt.gamma);
    const double U = g.U_c * (1.05 + 20.0 * std::uniform_real_distribution<double>(0, 1)(rng));
    const PointState p = evaluate_point(g, U);
    const double h = 1e-5;  // central differences in log: error O(h²) ~ 1e-10, rounding ~1e-11
    const double dU = (std::log(evaluate_point(g, U * std::exp(h)).delta_plus) -
                       std::log(evaluate_point(g, U * std::exp(-h)).delta_plus)) / (2 * h);
    EXPECT_NEAR(*p.dlndelta_dlnU, dU, 1e-6 * std::max(1.0, std::abs(dU)));
    try {
      const GammaState gp = evaluate_gamma(pt.params, pt.gamma * std::exp(h));
      const GammaState gm = evaluate_gamma(pt.params, pt.gamma * std::exp(-h));
      const double dg = (std::log(evaluate_point(gp, U).delta_plus) -
                         std::log(evaluate_point(gm, U).delta_plus)) / (2 * h);
      EXPECT_NEAR(*p.dlndelta_dlngamma, dg, 1e-6 * std::max(1.0, std::abs(dg)));
      const double dUc = (std::log(gp.U_c) - std::log(gm.U_c)) / (2 * h);
      EXPECT_NEAR(g.dlnUc_dlngamma, dUc, 1e-6);
    } catch (const core::NumericalError&) {
      continue;  // F crossed zero within ±h: not a point to difference across
    }
    ++checked;
  }
}

TEST(Exponents, UndefinedAtAndBelowTheFold) {
  const GammaState g = evaluate_gamma(ModelParameters{}, 10.0);
  EXPECT_FALSE(evaluate_point(g, 0.5 * g.U_c).dlndelta_dlnU.has_value());
  EXPECT_FALSE(evaluate_point(g, g.U_c).dlndelta_dlnU.has_value());  // infinite at the fold
  EXPECT_TRUE(evaluate_point(g, g.U_c).delta_minus.has_value());    // double root δ_c
}

TEST(Exponents, NonPositiveScalingFunctionIsRefusedWithItsValueNamed) {
  ModelParameters p;
  p.F = {-1.0, 0.0, 0.5, 0.0, 0.5};
  try {
    (void)evaluate_gamma(p, 1.0);
    FAIL() << "F = -1 accepted";
  } catch (const core::NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("F(x) = -1"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)evaluate_gamma(ModelParameters{}, -1.0), core::ConfigError);
  EXPECT_THROW((void)evaluate_gamma(ModelParameters{}, std::nan("")), core::ConfigError);
}

}  // namespace
}  // namespace dilatancy::reduced
