// The F(x) fits against data whose answer is known: noiseless points of each model give back
// its parameters; the sign of c2 is the data's to choose; both-exponent models come out in
// the canonical order α ≥ β; every fitted model is the reduced model's F(x); a fit whose
// optimum lies on a bound says so; and the minimizer itself on functions with known minima.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/fit/nlopt_minimizer.hpp"
#include "dilatancy/fit/scaling_fit.hpp"
#include "dilatancy/reduced/grid.hpp"

namespace dilatancy::fit {
namespace {

/// Noiseless (x, F) on the paper's range of x (γ' from 0.5 to 500), 2% errors.
std::vector<ScalingPoint> exact_points(const ScalingModelSpec& s, const std::vector<double>& p) {
  std::vector<ScalingPoint> out;
  for (const double gamma : reduced::log_spaced(0.5, 500.0, 15)) {
    const double x = 1.0 / gamma, F = scaling_value(s, p, x);
    out.push_back({x, F, 0.02 * std::fabs(F)});
  }
  return out;
}

void expect_recovered(ScalingModel m, const std::vector<double>& truth, double tolerance) {
  const ScalingModelSpec& s = spec(m);
  const ScalingFit fit = fit_scaling(m, exact_points(s, truth), {});
  ASSERT_EQ(fit.parameters.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i)
    EXPECT_NEAR(fit.parameters[i], truth[i], tolerance * std::max(1.0, std::fabs(truth[i])))
        << s.name << " " << s.parameters[i];
  EXPECT_LT(fit.chi2, 1e-8) << s.name;
  for (const int b : fit.on_bound) EXPECT_EQ(b, 0) << s.name;
  ASSERT_EQ(fit.stages.size(), 2u);
  EXPECT_EQ(fit.stages[0].stage, "global");
  EXPECT_EQ(fit.stages[0].algorithm_id, "G_MLSL_LDS+LN_BOBYQA");
  EXPECT_EQ(fit.stages[1].algorithm_id, "LN_BOBYQA");
  for (const StageReport& r : fit.stages) {
    EXPECT_GT(r.evaluations, 0);
    EXPECT_TRUE(r.succeeded()) << r.result_text;
    EXPECT_FALSE(r.result_text.empty());
  }
}

TEST(ScalingFit, NoiselessDataGiveBackEveryModel) {
  // Noiseless points: only the optimizer's tolerance limits the answer. The paper's exponents
  // 2/3 and 5/9 are close, so c1 and c2 are ill-conditioned (a 1e-6 change of β moves them by
  // ~1e-4): 1e-4 relative for those, 1e-6 for the well-separated models.
  expect_recovered(ScalingModel::three_term_alpha_fixed, {0.035, 2.781, 1.942, 5.0 / 9.0}, 1e-4);
  expect_recovered(ScalingModel::three_term, {0.1, 2.0, 1.0, 0.8, 0.5}, 1e-6);
  expect_recovered(ScalingModel::pure_power, {0.9, 0.7}, 1e-6);
  expect_recovered(ScalingModel::two_power, {2.0, 1.2, -0.5, 0.4}, 1e-6);
}

TEST(ScalingFit, TheSignOfC2IsTheDatas) {
  // SPEC §4: "+ 1.942 x^(5/9)" is c2 = −1.942 here; the fit must find the negative value.
  expect_recovered(ScalingModel::three_term_alpha_fixed, {0.035, 2.781, -1.942, 5.0 / 9.0}, 1e-4);
}

TEST(ScalingFit, BothExponentsFreeComeOutWithAlphaTheLarger) {
  // Data made with the terms' roles swapped (α < β): the same function is reported as
  // c1' = −c2, α' = β, c2' = −c1, β' = α.
  const ScalingModelSpec& s = spec(ScalingModel::two_power);
  const ScalingFit fit = fit_scaling(ScalingModel::two_power, exact_points(s, {0.5, 0.4, -2.0, 1.2}), {});
  EXPECT_NEAR(fit.parameters[0], 2.0, 1e-6);
  EXPECT_NEAR(fit.parameters[1], 1.2, 1e-6);
  EXPECT_NEAR(fit.parameters[2], -0.5, 1e-6);
  EXPECT_NEAR(fit.parameters[3], 0.4, 1e-6);
}

TEST(ScalingFit, EveryModelIsTheReducedModelsScalingFunction) {
  const std::vector<std::vector<double>> p{{0.035, 2.781, 1.942, 5.0 / 9.0},
                                           {0.1, 2.0, 1.0, 0.8, 0.5},
                                           {0.9, 0.7},
                                           {2.0, 1.2, -0.5, 0.4}};
  for (std::size_t m = 0; m < kScalingModels.size(); ++m) {
    const ScalingModelSpec& s = spec(kScalingModels[m]);
    const reduced::ScalingFunction F = to_scaling_function(kScalingModels[m], p[m]);
    for (const double x : {1e-3, 0.01, 0.1, 1.0, 3.0})
      EXPECT_NEAR(F.value(x), scaling_value(s, p[m], x), 1e-14 * std::max(1.0, std::fabs(F.value(x))))
          << s.name << " at x = " << x;
  }
}

TEST(ScalingFit, AnOptimumOnABoundIsReported) {
  // β = 0.55 in the data, β ≤ 0.4 allowed: the best β is the bound, and the fit says so.
  const ScalingModelSpec& s = spec(ScalingModel::pure_power);
  ScalingFitOptions o;
  o.exponent_max = 0.4;
  const ScalingFit fit = fit_scaling(ScalingModel::pure_power, exact_points(s, {0.9, 0.55}), o);
  EXPECT_DOUBLE_EQ(fit.parameters[1], 0.4);
  EXPECT_EQ(fit.on_bound[1], +1);
  EXPECT_EQ(fit.on_bound[0], 0);
  // A coefficient bound: |c| ≤ 0.5 for a c of 0.9.
  ScalingFitOptions small;
  small.coefficient_max = 0.5;
  const ScalingFit capped = fit_scaling(ScalingModel::pure_power, exact_points(s, {0.9, 0.55}), small);
  EXPECT_DOUBLE_EQ(capped.parameters[0], 0.5);
  EXPECT_EQ(capped.on_bound[0], +1);
}

TEST(ScalingFit, RefusesFewerPointsThanParameters) {
  const std::vector<ScalingPoint> three{{0.1, 1.0, 0.1}, {0.2, 1.1, 0.1}, {0.3, 1.2, 0.1}};
  EXPECT_THROW((void)fit_scaling(ScalingModel::three_term, three, {}), std::invalid_argument);
  EXPECT_THROW((void)parse_scaling_model("three_terms", "--models"), core::ConfigError);
}

TEST(ScalingFit, InformationCriteria) {
  EXPECT_DOUBLE_EQ(akaike(10.0, 3), 16.0);
  EXPECT_DOUBLE_EQ(bayes(10.0, 3, 20), 10.0 + 3.0 * std::log(20.0));
}

TEST(Minimizer, GlobalThenLocalFindTheMinimumOfABumpyFunction) {
  // Rastrigin-like in 2-D: many local minima, the global one at (0.3, −0.2). The global stage
  // must land in its basin (a local search from the corner would not), BOBYQA then to 1e-8.
  const Objective f = [](std::span<const double> x) {
    double v = 0.0;
    const double c[] = {0.3, -0.2};
    for (std::size_t i = 0; i < 2; ++i) {
      const double d = x[i] - c[i];
      v += d * d + 0.5 * (1.0 - std::cos(12.0 * d));
    }
    return v;
  };
  const Box box{{-2.0, -2.0}, {2.0, 2.0}};
  const std::vector<double> corner{1.9, 1.9};
  for (const GlobalAlgorithm a : {GlobalAlgorithm::mlsl_lds, GlobalAlgorithm::direct_l}) {
    MinimizerOptions o;
    o.global = a;
    const MinimizerResult g = minimize_global(f, box, corner, o);
    EXPECT_EQ(g.report.stage, "global");
    EXPECT_LE(g.report.evaluations, o.global_evaluations + 50);  // MLSL may finish a local search
    const MinimizerResult l = minimize_local(f, box, g.x, o);
    EXPECT_NEAR(l.x[0], 0.3, 1e-6) << to_string(a);
    EXPECT_NEAR(l.x[1], -0.2, 1e-6) << to_string(a);
    EXPECT_TRUE(l.report.converged()) << l.report.result_text;
    EXPECT_LE(l.objective, g.objective);
  }
  const MinimizerResult trapped = minimize_local(f, box, corner, {});
  EXPECT_GT(trapped.objective, 0.5) << "the bumps must be deep enough to trap a local search";
}

TEST(Minimizer, ReportsBoundsAndPassesTheObjectivesErrorsOn) {
  const Objective slope = [](std::span<const double> x) { return x[0] - 2.0 * x[1]; };
  const Box box{{0.0, 0.0}, {1.0, 1.0}};
  const MinimizerResult r = minimize_local(slope, box, std::vector<double>{0.5, 0.5}, {});
  EXPECT_EQ(on_bounds(r.x, box), (std::vector<int>{-1, +1}));
  const Objective broken = [](std::span<const double>) -> double {
    throw core::NumericalError("model undefined here");
  };
  EXPECT_THROW((void)minimize_local(broken, box, std::vector<double>{0.5, 0.5}, {}),
               core::NumericalError);
  EXPECT_THROW((void)minimize_global(broken, box, std::vector<double>{0.5, 0.5}, {}),
               core::NumericalError);
  EXPECT_THROW((void)parse_global_algorithm("direct", "--global-algorithm"), core::ConfigError);
}

}  // namespace
}  // namespace dilatancy::fit
