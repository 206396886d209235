// The honesty of the fits' intervals: synthetic sweeps from a known model, fitted with the
// bootstrap over runs, 200 times; the nominal 68% percentile interval of every parameter must
// hold the truth in 60–76% of the 200 (the binomial spread of a true 68% over 200 trials is
// ±3.3%, so the window is ±2.4σ) — for the five parameters of F(x) with α free, and for C1, C2.
#include <gtest/gtest.h>

#include <ctime>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "dilatancy/fit/theory_fit.hpp"
#include "synthetic_table.hpp"

namespace dilatancy::fit {
namespace {

constexpr int kSweeps = 200;

struct Coverage {
  std::vector<int> inside68, inside95;
  explicit Coverage(std::size_t k) : inside68(k, 0), inside95(k, 0) {}
  void count(const FitResult& f, const std::vector<double>& truth) {
    for (std::size_t i = 0; i < truth.size(); ++i) {
      const ParameterSpread& s = f.parameters[i].spread;
      inside68[i] += s.ci68_lo <= truth[i] && truth[i] <= s.ci68_hi;
      inside95[i] += s.ci95_lo <= truth[i] && truth[i] <= s.ci95_hi;
    }
  }
};

void report(const char* what, const FitResult& any, const Coverage& c, double seconds) {
  for (std::size_t i = 0; i < c.inside68.size(); ++i) {
    std::printf("[ measured ] %s %s: truth inside the 68%% interval in %.1f%%, the 95%% in %.1f%% of %d sweeps\n",
                what, any.parameters[i].name.c_str(), 100.0 * c.inside68[i] / kSweeps,
                100.0 * c.inside95[i] / kSweeps, kSweeps);
    EXPECT_GE(c.inside68[i], 120) << any.parameters[i].name;  // 60% of 200
    EXPECT_LE(c.inside68[i], 152) << any.parameters[i].name;  // 76% of 200
  }
  std::printf("[ measured ] %s: %d sweeps in %.2f s of CPU time\n", what, kSweeps, seconds);
}

TEST(FitCoverage, FOfXWithAlphaFree) {
  // A well-separated truth (α = 1, β = 1/2, F > 0.02 on the data): the paper's own exponents
  // 2/3 and 5/9 are so close that c1 and c2 are 0.999 correlated and the bootstrap
  // distribution is far from normal; this test is about the intervals, not about that.
  reduced::ModelParameters truth;
  truth.F = {0.1, 2.0, 1.0, 0.8, 0.5};
  testing::SyntheticDesign design;
  design.Us = {2.0, 6.0, 20.0};
  FitOptions o;
  o.models = "three_term";
  o.F_model = "three_term";
  o.bootstrap = 60;          // enough for the 16th/84th percentiles; more only costs time
  o.global_evaluations = 400;  // the profile over (α, β) is two-dimensional
  o.delta_threshold = 1e9;   // F only
  const std::vector<double> p{0.1, 2.0, 1.0, 0.8, 0.5};
  Coverage c(p.size());
  const std::clock_t t0 = std::clock();
  FitResult last;
  for (int sweep = 0; sweep < kSweeps; ++sweep) {
    std::mt19937_64 rng(1000 + sweep);
    const CollectedTable table = testing::synthetic_table(truth, design, rng);
    o.seed = sweep + 1;
    const FitReport r = fit_theory(table, o);
    last = r.scaling[1];
    c.count(last, p);
  }
  report("F(x) three_term", last,
         c, double(std::clock() - t0) / CLOCKS_PER_SEC);
}

TEST(FitCoverage, C1AndC2) {
  reduced::ModelParameters truth;  // the paper's F; δ ≈ 3–60 σ1, U_c from 3 to 26 in the data
  truth.C1 = 5e-3;
  truth.C2 = 6e-3;
  testing::SyntheticDesign design;
  design.gammas = reduced::log_spaced(1.0, 100.0, 6);
  design.Us = {5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 80.0};
  FitOptions o;
  o.models = "three_term_alpha_fixed";
  o.F_model = "three_term_alpha_fixed";
  o.bootstrap = 50;
  o.global_evaluations = 200;  // the point estimate's global stage is not what is tested here
  const std::vector<double> p{truth.C1, truth.C2};
  Coverage c(p.size());
  const std::clock_t t0 = std::clock();
  FitResult last;
  for (int sweep = 0; sweep < kSweeps; ++sweep) {
    std::mt19937_64 rng(5000 + sweep);
    const CollectedTable table = testing::synthetic_table(truth, design, rng);
    o.seed = sweep + 1;
    const FitReport r = fit_theory(table, o);
    last = r.dilation;
    c.count(last, p);
  }
  report("C1, C2", last, c,
         double(std::clock() - t0) / CLOCKS_PER_SEC);
}

}  // namespace
}  // namespace dilatancy::fit
