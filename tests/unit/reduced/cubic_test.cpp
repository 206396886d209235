// The balance cubic δ³ − bU³δ + aU² = 0 solved in real arithmetic (SPEC §4), checked over
// 10⁴ random points against its definition and two independent solvers.
#include <gtest/gtest.h>

#include <algorithm>
#include <complex>
#include <cmath>
#include <limits>
#include <random>

#include "dilatancy/reduced/balance_model.hpp"
#include "dilatancy/reduced/cubic.hpp"
#include "dilatancy/reduced/cubic_oracles.hpp"
#include "random_model.hpp"

namespace dilatancy::reduced {
namespace {

constexpr int kRandomPoints = 10000;

int positive_count(const CubicRoots& r) {
  return static_cast<int>(std::count_if(r.values.begin(), r.values.begin() + r.count,
                                        [](double v) { return v > 0; }));
}

TEST(BalanceCubic, EveryRootOfTenThousandRandomPointsSatisfiesTheCubic) {
  std::mt19937_64 rng(20261213);
  int below = 0, above = 0;
  for (int n = 0; n < kRandomPoints; ++n) {
    const auto pt = testing::draw_point(rng);
    const GammaState g = evaluate_gamma(pt.params, pt.gamma);
    const PointState p = evaluate_point(g, pt.U);
    const double bU3 = g.b * pt.U * pt.U * pt.U, aU2 = g.a * pt.U * pt.U;
    ASSERT_TRUE(p.roots.count == 1 || p.roots.count == 3);
    for (int i = 0; i < p.roots.count; ++i) {
      const double delta = p.roots.values[i];
      ASSERT_TRUE(std::isfinite(delta));
      // Backward error |f|/(|δ³|+|pδ|+|q|): 1e-10 is the bound; the trigonometric
      // form reaches ~1e-15, so any failure here is a real loss of accuracy.
      EXPECT_LE(relative_residual(bU3, aU2, delta), 1e-10)
          << "U=" << pt.U << " gamma=" << pt.gamma << " root " << i << " = " << delta;
    }
    // Positive roots: none below U_c, two (δ− < δ+) above (SPEC §4, not "one" as the paper says).
    if (pt.U < g.U_c) {
      ++below;
      EXPECT_EQ(positive_count(p.roots), 0);
      EXPECT_EQ(p.delta_plus, 0.0);
      EXPECT_FALSE(p.delta_minus.has_value());
    } else {
      ++above;
      EXPECT_EQ(positive_count(p.roots), 2);
      EXPECT_LT(*p.delta_minus, p.delta_plus);
      EXPECT_LT(p.roots.values[0], 0.0);
    }
    EXPECT_TRUE(std::is_sorted(p.roots.values.begin(), p.roots.values.begin() + p.roots.count));
  }
  // The sample must exercise both sides of the fold for the counts to mean anything.
  EXPECT_GT(below, kRandomPoints / 10);
  EXPECT_GT(above, kRandomPoints / 10);
}

TEST(BalanceCubic, TrigonometricCardanoAndCompanionSolversAgree) {
  std::mt19937_64 rng(7);
  int compared = 0;
  for (int n = 0; n < kRandomPoints; ++n) {
    const auto pt = testing::draw_point(rng);
    const GammaState g = evaluate_gamma(pt.params, pt.gamma);
    const PointState p = evaluate_point(g, pt.U);
    // Within 1e-6 of the fold the roots are √ε-conditioned and the oracles' real/complex
    // classification is a matter of rounding; the fold is tested on its own (fold_test).
    if (std::abs(p.u - 1.0) < 1e-6) continue;
    const double bU3 = g.b * pt.U * pt.U * pt.U, aU2 = g.a * pt.U * pt.U;
    const double scale = std::max(std::abs(p.roots.values[0]), std::abs(p.roots.values[p.roots.count - 1]));
    const char* names[] = {"cardano", "companion"};
    int which = 0;
    for (const CubicRoots& other :
         {oracle::cardano_roots(bU3, aU2), oracle::companion_roots(bU3, aU2)}) {
      SCOPED_TRACE(names[which++]);
      ASSERT_EQ(other.count, p.roots.count) << "U=" << pt.U << " gamma=" << pt.gamma
                                            << " u=" << p.u;
      for (int i = 0; i < p.roots.count; ++i)
        // Both oracles carry absolute errors of a few ulp of the largest root (Cardano
        // subtracts nearly equal cube roots for δ−, the eigen-solver works at the matrix
        // norm), so agreement is judged on the scale of the largest root.
        EXPECT_NEAR(other.values[i], p.roots.values[i], 1e-9 * scale)
            << "U=" << pt.U << " gamma=" << pt.gamma << " root " << i;
    }
    ++compared;
  }
  EXPECT_GT(compared, kRandomPoints * 99 / 100);
}

TEST(BalanceCubic, PaperCardanoFormWithPrincipalBranchesIsDeltaPlusAboveUc) {
  // The paper's Eq. 15 is Cardano's principal root: right above U_c only with complex
  // arithmetic, where its square-root argument 81a²U⁴ − 12b³U⁹ is negative (SPEC §4).
  const ModelParameters params;
  const GammaState g = evaluate_gamma(params, 10.0);
  const double U = 14.0;
  const double a = g.a, b = g.b;
  const double radicand = 81 * a * a * std::pow(U, 4) - 12 * b * b * b * std::pow(U, 9);
  EXPECT_LT(radicand, 0.0);
  EXPECT_TRUE(std::isnan(std::sqrt(radicand)));  // what real arithmetic makes of it
  using C = std::complex<double>;
  const C s = std::sqrt(C(radicand, 0));
  const C c = std::pow(C(-9 * a * U * U, 0) + s, 1.0 / 3.0);
  const C delta = std::cbrt(2.0 / 3.0) * b * U * U * U / c + c / std::cbrt(18.0);
  const PointState p = evaluate_point(g, U);
  EXPECT_NEAR(delta.real(), p.delta_plus, 1e-12 * p.delta_plus);
  EXPECT_NEAR(delta.imag(), 0.0, 1e-12 * p.delta_plus);
}

TEST(BalanceCubic, NormalizedRootsAtTheEdgesOfTheirDomain) {
  // w = 0: t³ − 3t = 0 → {−√3, 0, √3}; w = 1: double root at 1 and t = −2.
  const CubicRoots zero = normalized_balance_roots(0.0, 1.0);
  ASSERT_EQ(zero.count, 3);
  EXPECT_NEAR(zero.values[0], -std::sqrt(3.0), 1e-15);
  EXPECT_EQ(zero.values[1], 0.0);
  EXPECT_NEAR(zero.values[2], std::sqrt(3.0), 1e-15);
  const CubicRoots fold = normalized_balance_roots(1.0, 0.0);
  ASSERT_EQ(fold.count, 3);
  EXPECT_NEAR(fold.values[0], -2.0, 1e-15);
  EXPECT_NEAR(fold.values[1], 1.0, 1e-15);
  EXPECT_NEAR(fold.values[2], 1.0, 1e-15);
  const CubicRoots far = normalized_balance_roots(1e200, -1e200);
  ASSERT_EQ(far.count, 1);
  EXPECT_TRUE(std::isfinite(far.values[0]));
  EXPECT_LE(relative_residual(3.0, 2e200, far.values[0]), 1e-13);  // a few ulp of cosh(acosh/3)
}

TEST(BalanceCubic, GeneralSolverMatchesDefinitionOnHandPickedCubics) {
  // (δ − 1)(δ − 2)(δ + 3) = δ³ − 7δ + 6.
  const CubicRoots r = balance_roots(7.0, 6.0);
  ASSERT_EQ(r.count, 3);
  EXPECT_NEAR(r.values[0], -3.0, 1e-14);
  EXPECT_NEAR(r.values[1], 1.0, 1e-14);
  EXPECT_NEAR(r.values[2], 2.0, 1e-14);
}

}  // namespace
}  // namespace dilatancy::reduced
