#include "dilatancy/fit/steady_state.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numeric>
#include <string>
#include <unsupported/Eigen/FFT>

#include "dilatancy/core/error.hpp"

namespace dilatancy::fit {

namespace {

double mean_of(std::span<const double> x) {
  return std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
}

/// Unbiased variance of `x` about its mean, by the two-pass formula (no cancellation).
double sample_variance(std::span<const double> x) {
  const double m = mean_of(x);
  double s = 0.0;
  for (const double v : x) s += (v - m) * (v - m);
  return s / static_cast<double>(x.size() - 1);
}

/// The smallest 2^a 3^b 5^c >= n: FFT sizes kissfft handles in O(n log n).
std::size_t smooth_size_at_least(std::size_t n) {
  for (std::size_t m = std::max<std::size_t>(n, 1);; ++m) {
    std::size_t r = m;
    for (const std::size_t p : {2U, 3U, 5U})
      while (r % p == 0) r /= p;
    if (r == 1) return m;
  }
}

}  // namespace

MserResult mser(std::span<const double> x, std::size_t batch) {
  MserResult r;
  r.batch = std::max<std::size_t>(batch, 1);
  r.batches = x.size() / r.batch;
  if (r.batches < 4)
    throw core::ConfigError("MSER needs at least 4 batches of " + std::to_string(r.batch) +
                            " samples; the series has " + std::to_string(x.size()) + " samples");
  std::vector<double> z(r.batches);
  for (std::size_t j = 0; j < r.batches; ++j)
    z[j] = mean_of(x.subspan(j * r.batch, r.batch));
  // Suffix sums give every MSER(d) in O(n_b). The batch means are shifted by their overall mean
  // first, so that Σz² − (Σz)²/k does not lose digits for a series far from zero.
  const double shift = mean_of(z);
  const std::size_t d_max = r.batches / 2;
  r.statistic.assign(d_max + 1, 0.0);
  double s1 = 0.0, s2 = 0.0;
  std::size_t best = 0;
  for (std::size_t d = r.batches; d-- > 0;) {
    const double v = z[d] - shift;
    s1 += v;
    s2 += v * v;
    if (d > d_max) continue;
    const double k = static_cast<double>(r.batches - d);
    r.statistic[d] = std::max(0.0, s2 - s1 * s1 / k) / (k * k);
  }
  for (std::size_t d = 1; d <= d_max; ++d)
    if (r.statistic[d] < r.statistic[best]) best = d;
  r.truncation = best * r.batch;
  r.at_limit = best == d_max;
  return r;
}

BlockAverage block_average(std::span<const double> x) {
  if (x.size() < 8)
    throw core::ConfigError("block averaging needs at least 8 samples; got " +
                            std::to_string(x.size()));
  BlockAverage b;
  b.mean = mean_of(x);
  std::vector<double> level(x.begin(), x.end());
  std::size_t size = 1;
  while (level.size() >= 4) {
    const double n = static_cast<double>(level.size());
    const double error = std::sqrt(sample_variance(level) / n);
    b.levels.push_back({size, level.size(), error, error / std::sqrt(2.0 * (n - 1.0))});
    std::vector<double> next(level.size() / 2);
    for (std::size_t i = 0; i < next.size(); ++i) next[i] = 0.5 * (level[2 * i] + level[2 * i + 1]);
    level = std::move(next);
    size *= 2;
  }
  const double n = static_cast<double>(x.size());
  const double e1 = b.levels.front().error;
  for (std::size_t k = 0; k < b.levels.size(); ++k) {
    const double B = static_cast<double>(b.levels[k].block_size);
    const double ratio = e1 > 0.0 ? b.levels[k].error / e1 : 1.0;
    if (B * B * B > 2.0 * n * std::pow(ratio, 4)) {
      b.level = k;
      b.plateau = true;
      break;
    }
  }
  if (!b.plateau) {
    // No level is long enough: the largest error with a usable number of blocks (>= 8),
    // which still underestimates the true error.
    b.level = 0;
    for (std::size_t k = 0; k < b.levels.size(); ++k)
      if (b.levels[k].blocks >= 8 && b.levels[k].error > b.levels[b.level].error) b.level = k;
  }
  b.error = b.levels[b.level].error;
  return b;
}

AutocorrelationTime autocorrelation_time(std::span<const double> x, double c) {
  const std::size_t n = x.size();
  if (n < 8)
    throw core::ConfigError("the autocorrelation time needs at least 8 samples; got " +
                            std::to_string(n));
  const double m = mean_of(x);
  // C(t) = (1/n) Σ_i (x_i − x̄)(x_{i+t} − x̄) for all t at once: |FFT|² of the zero-padded
  // series (padding to >= 2n keeps the circular correlation from wrapping around).
  const std::size_t size = smooth_size_at_least(2 * n);
  std::vector<std::complex<double>> padded(size, 0.0), spectrum;
  for (std::size_t i = 0; i < n; ++i) padded[i] = x[i] - m;
  Eigen::FFT<double> fft;
  fft.fwd(spectrum, padded);
  for (auto& s : spectrum) s = std::norm(s);
  std::vector<std::complex<double>> correlation;
  fft.inv(correlation, spectrum);  // Eigen's inverse includes the 1/size
  AutocorrelationTime a;
  a.variance = correlation[0].real() / static_cast<double>(n);
  if (!(a.variance > 0.0)) {
    a.window_found = true;  // a constant series: no fluctuation, zero error
    return a;
  }
  double tau = 0.5;
  const std::size_t w_max = n / 2;
  std::size_t w = 1;
  for (; w < w_max; ++w) {
    tau += correlation[w].real() / static_cast<double>(n) / a.variance;
    if (static_cast<double>(w) >= c * tau) {
      a.window_found = true;
      break;
    }
  }
  a.window = w;
  // A negative or tiny sum (anticorrelated noise) cannot give a variance below zero.
  a.tau_int = std::max(tau, 1.0 / (2.0 * static_cast<double>(n)));
  a.tau_error = a.tau_int * std::sqrt(2.0 * (2.0 * static_cast<double>(w) + 1.0) / static_cast<double>(n));
  a.error_of_mean = std::sqrt(a.variance * 2.0 * a.tau_int / static_cast<double>(n));
  return a;
}

SteadyMean steady_mean(std::span<const double> x, std::size_t start) {
  if (start >= x.size() || x.size() - start < 16)
    throw core::ConfigError("the steady part needs at least 16 samples; from sample " +
                            std::to_string(start) + " of " + std::to_string(x.size()) +
                            " there are " + std::to_string(start < x.size() ? x.size() - start : 0));
  SteadyMean s;
  const std::span<const double> steady = x.subspan(start);
  s.start = start;
  s.samples = steady.size();
  s.blocks = block_average(steady);
  s.autocorrelation = autocorrelation_time(steady);
  s.mean = s.blocks.mean;
  s.error = s.blocks.error;
  const double var = sample_variance(steady);
  s.n_effective = s.error > 0.0 ? std::min(var / (s.error * s.error), static_cast<double>(s.samples))
                                : static_cast<double>(s.samples);
  return s;
}

}  // namespace dilatancy::fit
