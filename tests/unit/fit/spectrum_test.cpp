// Welch's PSD and the spectral moments against signals with known spectra.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <numeric>
#include <random>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/fit/spectrum.hpp"
#include "synthetic_series.hpp"

namespace dilatancy::fit {
namespace {

constexpr double kDt = 0.01;             // the engine's default sample_dt
constexpr std::size_t kSamples = 20000;  // duration 200

double variance_of(const std::vector<double>& x) {
  const double m = std::accumulate(x.begin(), x.end(), 0.0) / double(x.size());
  double s = 0;
  for (const double v : x) s += (v - m) * (v - m);
  return s / double(x.size());
}

TEST(Welch, SegmentsFollowTheDocumentedRule) {
  // 8 segments with 50% overlap span n = M (1 + 7/2): M = 20000/4.5 = 4444, rounded down to
  // the even 2^a 3^b 5^c number 4374 = 2·3^7; step M/2, and (20000 − 4374)/2187 + 1 = 8.
  const PowerSpectrum p = welch_psd(std::vector<double>(kSamples, 0.0), kDt);
  EXPECT_EQ(p.segment_length, 4374U);
  EXPECT_EQ(p.step, 2187U);
  EXPECT_EQ(p.segment_count, 8U);
  EXPECT_DOUBLE_EQ(p.frequency.back(), 50.0);  // Nyquist of sample_dt = 0.01
  EXPECT_DOUBLE_EQ(p.nyquist(), 50.0);
  EXPECT_THROW((void)welch_psd(std::vector<double>(50, 0.0), kDt), core::ConfigError);
}

TEST(Welch, SinusoidPlusNoisePeaksRightAndObeysParseval) {
  // x = A sin(2π f0 t) + white noise (σ = 0.5), f0 = 3.7 between bins. Parseval: Σ S Δf is the
  // Hann-weighted mean of x² over the segments, which for a stationary signal equals its
  // variance A²/2 + σ² up to the sampling scatter of 8 segments (< 1% here): allow 2%.
  // Peak: the log-parabola through the Hann main lobe is good to a few % of a bin; allow 10%.
  const double A = 1.0, f0 = 3.7, sigma = 0.5;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<double> x(kSamples);
  for (std::size_t i = 0; i < kSamples; ++i)
    x[i] = A * std::sin(2.0 * std::numbers::pi * f0 * double(i) * kDt) + noise(rng);
  const double m = std::accumulate(x.begin(), x.end(), 0.0) / double(x.size());
  for (double& v : x) v -= m;
  const PowerSpectrum p = welch_psd(x, kDt);
  const double power = integrated_power(p), var = variance_of(x);
  const double f_peak = peak_frequency(p);
  std::printf("[ measured ] Welch: sum S df / variance = %.4f (variance %.4f, expected %.4f); "
              "f_peak = %.4f for f0 = %.4f (%.3f bins off, bin = %.4f)\n",
              power / var, var, A * A / 2 + sigma * sigma, f_peak, f0,
              (f_peak - f0) / p.resolution(), p.resolution());
  EXPECT_NEAR(power / var, 1.0, 0.02);
  EXPECT_NEAR(f_peak, f0, 0.1 * p.resolution());
}

TEST(MeanFrequency, OfAKnownDiscreteSpectrum) {
  // S(f) = f on bins f_k = k Δf: ⟨f⟩ = Σ k² / Σ k · Δf = (2K + 1)/3 · Δf over K bins, exactly;
  // the f = 0 bin, whatever it holds, is never counted; f_max selects the bins f_k ≤ f_max.
  PowerSpectrum p;
  p.sample_dt = 0.01;
  p.segment_length = 200;  // Δf = 0.5, 101 bins up to Nyquist 50
  for (std::size_t k = 0; k <= 100; ++k) {
    p.frequency.push_back(0.5 * double(k));
    p.density.push_back(k == 0 ? 1e9 : 0.5 * double(k));
  }
  EXPECT_NEAR(mean_frequency(p, 50.0), (2.0 * 100 + 1) / 3.0 * 0.5, 1e-12);
  EXPECT_NEAR(mean_frequency(p, 25.0), (2.0 * 50 + 1) / 3.0 * 0.5, 1e-12);
  EXPECT_NEAR(mean_frequency(p, 25.2), (2.0 * 50 + 1) / 3.0 * 0.5, 1e-12);
  EXPECT_TRUE(std::isnan(mean_frequency(p, 0.1)));  // no bin in (0, 0.1]
}

TEST(MeanFrequency, OfWhiteNoiseAndOfAr1MatchTheirSpectra) {
  // White noise: flat S, ⟨f⟩ = f_max/2. One Welch estimate of 8 Hann segments scatters by
  // ~40% per bin, neighbouring bins correlated, which leaves ~1% in the moment over ~1000 bins
  // (measured: −1.5% for one seed at f_max/2); the mean of 10 seeds is good to ~0.4%: allow 1%.
  // AR(1) with φ = 0.9:
  //   S(f) ∝ 1 / (1 − 2φ cos(2π f dt) + φ²),
  // whose ⟨f⟩ over (0, f_Nyq] we integrate numerically; Welch's estimate must agree within 3%
  // (the Hann window's leakage from the peak at f = 0 adds a little low-frequency power).
  const int seeds = 10;
  double white_full = 0, white_half = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937_64 rng(5 + static_cast<unsigned>(seed));
    const PowerSpectrum pw = welch_psd(testing::ar1(kSamples, 0.0, 1.0, rng), kDt);
    white_full += mean_frequency(pw, 50.0) / seeds;
    white_half += mean_frequency(pw, 25.0) / seeds;
  }
  EXPECT_NEAR(white_full / 25.0, 1.0, 0.01);
  EXPECT_NEAR(white_half / 12.5, 1.0, 0.01);

  const double phi = 0.9;
  double num = 0, den = 0;
  const int steps = 200000;
  for (int i = 1; i <= steps; ++i) {
    const double f = 50.0 * (double(i) - 0.5) / steps;
    const double S = 1.0 / (1.0 - 2.0 * phi * std::cos(2.0 * std::numbers::pi * f * kDt) + phi * phi);
    num += f * S;
    den += S;
  }
  const double exact = num / den;
  double estimate = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937_64 r(200 + static_cast<unsigned>(seed));
    const std::vector<double> x = testing::ar1(kSamples, phi, 1.0, r);
    estimate += mean_frequency(welch_psd(x, kDt), 50.0) / seeds;
  }
  std::printf("[ measured ] <f> of AR(1) phi = 0.9: Welch %.4f, exact %.4f (%+.2f%%); white noise %.4f (exact 25), at f_max = 25: %.4f (exact 12.5)\n",
              estimate, exact, 100.0 * (estimate / exact - 1.0), white_full, white_half);
  EXPECT_NEAR(estimate / exact, 1.0, 0.03);
}

}  // namespace
}  // namespace dilatancy::fit
