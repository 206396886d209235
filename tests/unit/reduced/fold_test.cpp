// The fold at U_c (SPEC §4): U_c and δ_c in closed form, the branch structure just below and
// just above, the near-fold expansion to its next order, stability, and the universal curve.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "dilatancy/reduced/balance_model.hpp"
#include "random_model.hpp"

namespace dilatancy::reduced {
namespace {

std::vector<testing::RandomPoint> some_points(int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::vector<testing::RandomPoint> v;
  for (int i = 0; i < n; ++i) v.push_back(testing::draw_point(rng));
  return v;
}

TEST(Fold, CriticalVelocityAndDilationMatchTheirClosedForms) {
  for (const auto& pt : some_points(500, 1)) {
    const auto& m = pt.params;
    const GammaState g = evaluate_gamma(m, pt.gamma);
    // SPEC §4: U_c = (27 C1² φ² / (4 C2³))^{1/5} σ γ F^{3/5} (the paper's b² is a typo for b³).
    const double closed = std::pow(27 * m.C1 * m.C1 * m.phi * m.phi / (4 * std::pow(m.C2, 3)), 0.2) *
                          m.sigma * pt.gamma * std::pow(g.F, 0.6);
    // Both sides are a handful of pow/exp/log of the same inputs: agreement to ~1e-15 is
    // expected, 1e-12 allows for the different order of operations.
    EXPECT_NEAR(g.U_c, closed, 1e-12 * closed);
    EXPECT_NEAR(g.delta_c, 3 * g.a / (2 * g.b * g.U_c), 1e-12 * g.delta_c);
    // The discriminant 4b³U⁹ − 27a²U⁴ changes sign at U_c.
    auto discriminant = [&](double U) {
      return 4 * std::pow(g.b, 3) * std::pow(U, 9) - 27 * g.a * g.a * std::pow(U, 4);
    };
    EXPECT_LT(discriminant(0.99 * g.U_c), 0.0);
    EXPECT_GT(discriminant(1.01 * g.U_c), 0.0);
  }
}

TEST(Fold, NoPositiveRootJustBelowAndTwoNearDeltaCJustAbove) {
  for (const auto& pt : some_points(500, 2)) {
    const GammaState g = evaluate_gamma(pt.params, pt.gamma);
    const PointState below = evaluate_point(g, g.U_c * (1 - 1e-9));
    ASSERT_EQ(below.roots.count, 1);
    EXPECT_LT(below.roots.values[0], 0.0);
    EXPECT_EQ(below.delta_plus, 0.0);
    EXPECT_FALSE(below.delta_minus.has_value());

    const PointState above = evaluate_point(g, g.U_c * (1 + 1e-9));
    ASSERT_EQ(above.roots.count, 3);
    // δ± − δ_c ≈ ±δ_c √(5·1e-9/3) ≈ 4.1e-5 δ_c: within 1e-4 (relative to δ_c, since δ_c
    // ranges over many decades here), and genuinely two distinct roots.
    EXPECT_NEAR(above.delta_plus, g.delta_c, 1e-4 * g.delta_c);
    EXPECT_NEAR(*above.delta_minus, g.delta_c, 1e-4 * g.delta_c);
    EXPECT_GT(above.delta_plus, g.delta_c);
    EXPECT_LT(*above.delta_minus, g.delta_c);
    EXPECT_TRUE(above.dlndelta_dlnU.has_value());
    EXPECT_TRUE(std::isfinite(*above.dlndelta_dlnU));
  }
}

TEST(Fold, NearFoldExpansionHoldsToItsNextOrder) {
  const ModelParameters params;
  const GammaState g = evaluate_gamma(params, 10.0);
  for (const double eps : {1e-2, 1e-3, 1e-4, 1e-5, 1e-6}) {
    const double u = 1 + eps;
    const PointState p = evaluate_point(g, g.U_c * u);
    const double plus = p.delta_plus / g.delta_c, minus = *p.delta_minus / g.delta_c;
    // SPEC §4's first order, δ± ≈ δ_c ± (U_c/3)√(5b(U − U_c)), in units of δ_c:
    const double spec_plus = (g.delta_c + g.U_c / 3 * std::sqrt(5 * g.b * (p.U - g.U_c))) / g.delta_c;
    EXPECT_NEAR(spec_plus, near_fold_expansion(u, false).plus, 1e-9);
    // Its error is of the next order, (11/9)ε (derived in docs/reduced-model.md) …
    EXPECT_NEAR((plus - near_fold_expansion(u, false).plus) / eps, 11.0 / 9.0, 0.11 + 2 * std::sqrt(eps));
    EXPECT_NEAR((minus - near_fold_expansion(u, false).minus) / eps, 11.0 / 9.0, 0.11 + 2 * std::sqrt(eps));
    // … and with that term the remainder is O(ε^{3/2}), coefficient → ±0.956 (measured);
    // 1.1 bounds it over this whole range. Below ε ~ 1e-6 rounding in u (1e-16/ε^{3/2})
    // would dominate, so the range stops there.
    EXPECT_LT(std::abs(plus - near_fold_expansion(u, true).plus), 1.1 * std::pow(eps, 1.5));
    EXPECT_LT(std::abs(minus - near_fold_expansion(u, true).minus), 1.1 * std::pow(eps, 1.5));
  }
}

TEST(Fold, DeltaPlusIsStableDeltaMinusUnstable) {
  // Net power h(δ) = bU³ − aU²/δ − δ²: a root is stable where h falls through zero (h' < 0).
  for (const auto& pt : some_points(300, 3)) {
    const GammaState g = evaluate_gamma(pt.params, pt.gamma);
    const PointState p = evaluate_point(g, g.U_c * 1.5);
    auto h_slope = [&](double d) { return g.a * p.U * p.U / (d * d) - 2 * d; };
    EXPECT_LT(h_slope(p.delta_plus), 0.0);
    EXPECT_GT(h_slope(*p.delta_minus), 0.0);
  }
}

TEST(Fold, DilationOverDeltaCIsAUniversalFunctionOfUOverUc) {
  // The data-collapse of SPEC §4: δ±/δ_c depends on u = U/U_c alone.
  const auto points = some_points(200, 4);
  for (const double u : {1.0, 1.0 + 1e-7, 1.001, 1.3, 2.0, 10.0, 1e3, 1e5}) {
    const CubicRoots ref = universal_roots(u);
    ASSERT_EQ(ref.count, 3);
    for (const auto& pt : points) {
      const GammaState g = evaluate_gamma(pt.params, pt.gamma);
      const PointState p = evaluate_point(g, u * g.U_c);
      // Same angles, different scaling order (r vs δ_c u^{3/2}): a few ulp apart.
      EXPECT_NEAR(p.delta_plus / g.delta_c, ref.values[2], 1e-12 * ref.values[2]);
      EXPECT_NEAR(*p.delta_minus / g.delta_c, ref.values[1], 1e-12 * ref.values[2]);
    }
  }
  const CubicRoots far = universal_roots(1e6);
  EXPECT_NEAR(far.values[2] / (std::sqrt(3.0) * 1e9), 1.0, 1e-6);  // δ+ → √b U^{3/2}
}

}  // namespace
}  // namespace dilatancy::reduced
