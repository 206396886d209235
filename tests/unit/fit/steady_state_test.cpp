// The steady-state statistics of the reduction against series whose answers are known:
// MSER-5 on a known transient, the error of the mean of AR(1) noise against σ sqrt(2τ_int/n),
// and the coverage of the nominal 68% interval.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/fit/steady_state.hpp"
#include "synthetic_series.hpp"

namespace dilatancy::fit {
namespace {

using testing::ar1;
using testing::ar1_phi_for_tau;

constexpr std::size_t kSamples = 20000;  // a default run: duration 200 at sample_dt 0.01

TEST(Mser, FindsTheEndOfAStepTransient) {
  // The first 3000 samples sit 3σ above the steady mean (τ_int = 5 samples): the best cut is the
  // step itself. MSER-5 can only cut at multiples of 5 and a few noisy batches on either side
  // of the step cost little, so allow 3% of the transient's length (90 samples).
  const std::size_t T = 3000;
  double worst = 0.0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937_64 rng(seed);
    std::vector<double> x = ar1(kSamples, ar1_phi_for_tau(5.0), 1.0, rng);
    for (std::size_t i = 0; i < T; ++i) x[i] += 3.0;
    const MserResult m = mser(x);
    EXPECT_FALSE(m.at_limit);
    const double miss = std::fabs(static_cast<double>(m.truncation) - static_cast<double>(T));
    worst = std::max(worst, miss);
    EXPECT_LE(miss, 0.03 * T) << "seed " << seed << ": cut at " << m.truncation;
  }
  std::printf("[ measured ] MSER-5 step transient T = %zu: worst |cut - T| over 20 seeds = %.0f samples (%.2f%%)\n",
              T, worst, 100.0 * worst / static_cast<double>(T));
}

TEST(Mser, FindsTheEndOfAnExponentialRelaxation) {
  // x_t = A exp(−t/τ_r) + AR(1) noise (σ = 1, τ_int = 5). The relaxation has no sharp end; the
  // transient MSER aims at is where the remaining bias stops paying for the samples it costs:
  // the minimum of the *expected* statistic, computed here from the noiseless curve and the
  // exact variance of a batch mean of AR(1) noise,
  //   E[MSER(d)] = [Σ_{j≥d} (m_j − m̄_d)² + (k − 2τ_b) σ_b²] / k²,  k = n_b − d,
  // where m_j are the batch means of the curve and τ_b ≈ τ_int/5 the batch means' own
  // correlation time. The cut found on noisy data must land within 5% of that oracle on
  // average over seeds (single seeds scatter more: the statistic is flat near its minimum).
  const double A = 5.0, tau_r = 1000.0, tau_int = 5.0, phi = ar1_phi_for_tau(tau_int);
  const std::size_t m = 5, n_b = kSamples / m;
  std::vector<double> curve(kSamples);
  for (std::size_t i = 0; i < kSamples; ++i) curve[i] = A * std::exp(-static_cast<double>(i) / tau_r);
  double var_b = 0.0;  // Var of the mean of m consecutive AR(1) samples, exactly
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = 0; j < m; ++j) var_b += std::pow(phi, std::fabs(double(i) - double(j)));
  var_b /= double(m * m);
  const double tau_b = tau_int / double(m);
  std::vector<double> mb(n_b);
  for (std::size_t j = 0; j < n_b; ++j) {
    double s = 0;
    for (std::size_t i = 0; i < m; ++i) s += curve[j * m + i];
    mb[j] = s / double(m);
  }
  std::size_t oracle = 0;
  double best = 1e300;
  for (std::size_t d = 0; d <= n_b / 2; ++d) {
    const double k = double(n_b - d);
    double mean = 0, ss = 0;
    for (std::size_t j = d; j < n_b; ++j) mean += mb[j];
    mean /= k;
    for (std::size_t j = d; j < n_b; ++j) ss += (mb[j] - mean) * (mb[j] - mean);
    const double e = (ss + (k - 2.0 * tau_b) * var_b) / (k * k);
    if (e < best) {
      best = e;
      oracle = d * m;
    }
  }
  double sum = 0.0;
  std::vector<double> cuts;
  const int seeds = 20;
  for (int seed = 1; seed <= seeds; ++seed) {
    std::mt19937_64 rng(100 + seed);
    std::vector<double> x = ar1(kSamples, phi, 1.0, rng);
    for (std::size_t i = 0; i < kSamples; ++i) x[i] += curve[i];
    const MserResult r = mser(x);
    EXPECT_FALSE(r.at_limit);
    cuts.push_back(double(r.truncation));
    sum += double(r.truncation);
  }
  const double mean_cut = sum / seeds;
  std::sort(cuts.begin(), cuts.end());
  std::printf("[ measured ] MSER-5 exponential relaxation: oracle cut %zu, mean cut over %d seeds %.0f (%+.2f%%), range %.0f..%.0f\n",
              oracle, seeds, mean_cut, 100.0 * (mean_cut - double(oracle)) / double(oracle), cuts.front(), cuts.back());
  EXPECT_NEAR(mean_cut, double(oracle), 0.05 * double(oracle));
}

TEST(Mser, FlagsASeriesWithoutSteadyState) {
  // A ramp never settles: the minimum sits at the half-way limit, and the flag says so.
  std::vector<double> x(1000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = double(i);
  EXPECT_TRUE(mser(x).at_limit);
  EXPECT_THROW((void)mser(std::vector<double>(19, 1.0)), core::ConfigError);  // < 4 batches
}

TEST(ErrorOfMean, MatchesTheAnalyticAr1ValueOnAverage) {
  // Var(x̄) = σ² 2τ_int / n for n ≫ τ_int (the finite-n correction is O(τ_int/n) = 0.05%).
  // One estimate scatters by ~1/sqrt(2 n_blocks) ≈ 8% (about 80 blocks at the plateau), so the
  // mean of 50 seeds is good to ~1.5% statistically; block averaging at the Lee–Needs–Towler
  // plateau can be biased by O(τ_int/B), a few %. Both together stay well inside the 15% asked
  // (measured: 0.99, 1.01, 1.02 at τ_int = 2, 10, 40).
  const double sigma = 1.0;
  for (const double tau : {2.0, 10.0, 40.0}) {
    const double analytic = sigma * std::sqrt(2.0 * tau / double(kSamples));
    double ratio_block = 0.0, ratio_tau = 0.0, tau_hat = 0.0;
    const int seeds = 50;
    for (int seed = 1; seed <= seeds; ++seed) {
      std::mt19937_64 rng(1000 * static_cast<unsigned>(tau) + static_cast<unsigned>(seed));
      const std::vector<double> x = ar1(kSamples, ar1_phi_for_tau(tau), sigma, rng);
      const SteadyMean s = steady_mean(x, 0);
      EXPECT_TRUE(s.blocks.plateau);
      EXPECT_TRUE(s.autocorrelation.window_found);
      ratio_block += s.error / analytic;
      ratio_tau += s.autocorrelation.error_of_mean / analytic;
      tau_hat += s.autocorrelation.tau_int;
    }
    ratio_block /= seeds;
    ratio_tau /= seeds;
    tau_hat /= seeds;
    std::printf("[ measured ] AR(1) tau_int = %g: <block error>/analytic = %.3f, <tau error>/analytic = %.3f, <tau_int> = %.2f\n",
                tau, ratio_block, ratio_tau, tau_hat);
    EXPECT_NEAR(ratio_block, 1.0, 0.15) << "tau_int " << tau;
    EXPECT_NEAR(ratio_tau, 1.0, 0.15) << "tau_int " << tau;
    // Sokal's window W ≈ 5τ_int drops the tail Σ_{t>W} φ^t ≈ τ e^{−5} (< 1%) and the estimate
    // scatters by τ sqrt(2(2W+1)/n) ≈ 7% at τ = 40, 1% over 50 seeds: allow 10%.
    EXPECT_NEAR(tau_hat / tau, 1.0, 0.10) << "tau_int " << tau;
  }
}

TEST(ErrorOfMean, WhiteNoiseHasTauOneHalfAndTheNaiveError) {
  std::mt19937_64 rng(7);
  const std::vector<double> x = ar1(kSamples, 0.0, 2.0, rng);
  const SteadyMean s = steady_mean(x, 0);
  // One draw: the estimates scatter by ~1/sqrt(2·n_blocks) and Madras–Sokal's error of τ_int is
  // 0.5·sqrt(2(2W+1)/n) ≈ 0.02 at W = 3; allow 4 of those.
  EXPECT_NEAR(s.autocorrelation.tau_int, 0.5, 0.08);
  EXPECT_NEAR(s.error / (2.0 / std::sqrt(double(kSamples))), 1.0, 0.2);
  EXPECT_GT(s.n_effective, 0.6 * double(kSamples));
}

TEST(ErrorOfMean, NominalOneSigmaIntervalCoversTheTrueMean) {
  // 200 independent AR(1) draws (τ_int = 10): the interval x̄ ± error must hold the true mean 0
  // in 68% of them. With 200 draws the binomial scatter is sqrt(0.68·0.32/200) = 3.3%, so
  // 60–76% is ±2.4 of it around the nominal value (a 5% low bias of the error would give 65%).
  int covered = 0;
  const int draws = 200;
  for (int k = 0; k < draws; ++k) {
    std::mt19937_64 rng(50000 + static_cast<unsigned>(k));
    const std::vector<double> x = ar1(kSamples, ar1_phi_for_tau(10.0), 1.0, rng);
    const SteadyMean s = steady_mean(x, 0);
    if (std::fabs(s.mean) <= s.error) ++covered;
  }
  const double coverage = double(covered) / draws;
  std::printf("[ measured ] coverage of the nominal 68%% interval: %d of %d = %.1f%%\n", covered,
              draws, 100.0 * coverage);
  EXPECT_GE(coverage, 0.60);
  EXPECT_LE(coverage, 0.76);
}

TEST(ErrorOfMean, ShortSeriesReportsNoPlateau) {
  // 400 samples with τ_int = 40: blocks would need B³ > 2·400·80² — far more than the series.
  std::mt19937_64 rng(3);
  const std::vector<double> x = ar1(400, ar1_phi_for_tau(40.0), 1.0, rng);
  const SteadyMean s = steady_mean(x, 0);
  EXPECT_FALSE(s.blocks.plateau);
  EXPECT_LT(s.n_effective, 20.0);
  EXPECT_THROW((void)steady_mean(x, 390), core::ConfigError);  // 10 steady samples
}

}  // namespace
}  // namespace dilatancy::fit
