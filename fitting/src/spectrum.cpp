#include "dilatancy/fit/spectrum.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <string>
#include <unsupported/Eigen/FFT>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::fit {

namespace {

/// The largest even 2^a 3^b 5^c <= n (n >= 2): kissfft is fast on these, and an even length
/// has a Nyquist bin and takes Eigen's real-input path.
std::size_t smooth_even_at_most(std::size_t n) {
  for (std::size_t m = n - n % 2; m >= 2; m -= 2) {
    std::size_t r = m;
    for (const std::size_t p : {2U, 3U, 5U})
      while (r % p == 0) r /= p;
    if (r == 1) return m;
  }
  return 2;
}

}  // namespace

PowerSpectrum welch_psd(std::span<const double> x, double dt, const WelchOptions& options) {
  if (!(dt > 0.0) || !std::isfinite(dt))
    throw core::ConfigError("Welch PSD: sample interval = " + core::format_double(dt) +
                            ": expected a finite number > 0");
  if (options.segments < 1)
    throw core::ConfigError("--welch-segments = 0: expected an integer >= 1");
  if (!(options.overlap >= 0.0 && options.overlap < 1.0))
    throw core::ConfigError("--welch-overlap = " + core::format_double(options.overlap) +
                            ": expected a number in [0, 1)");
  const double n = static_cast<double>(x.size());
  const double span_factor =
      1.0 + static_cast<double>(options.segments - 1) * (1.0 - options.overlap);
  const auto wanted = static_cast<std::size_t>(std::floor(n / span_factor));
  if (wanted < 16)
    throw core::ConfigError("Welch PSD: " + std::to_string(x.size()) + " samples give " +
                            std::to_string(options.segments) + " segments of " +
                            std::to_string(wanted) + " samples; at least 16 are needed");
  PowerSpectrum p;
  p.sample_dt = dt;
  p.segment_length = smooth_even_at_most(wanted);
  const std::size_t M = p.segment_length;
  p.step = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::lround(static_cast<double>(M) * (1.0 - options.overlap))));
  p.segment_count = (x.size() - M) / p.step + 1;

  std::vector<double> window(M);
  double w2 = 0.0;
  for (std::size_t i = 0; i < M; ++i) {
    window[i] = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(i) /
                                      static_cast<double>(M)));
    w2 += window[i] * window[i];
  }
  const std::size_t bins = M / 2 + 1;
  std::vector<double> power(bins, 0.0), segment(M);
  std::vector<std::complex<double>> spectrum;
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  for (std::size_t s = 0; s < p.segment_count; ++s) {
    const std::size_t first = s * p.step;
    for (std::size_t i = 0; i < M; ++i) segment[i] = window[i] * x[first + i];
    fft.fwd(spectrum, segment);
    for (std::size_t k = 0; k < bins; ++k) power[k] += std::norm(spectrum[k]);
  }
  const double fs = 1.0 / dt;
  const double scale = 1.0 / (fs * w2 * static_cast<double>(p.segment_count));
  p.frequency.resize(bins);
  p.density.resize(bins);
  for (std::size_t k = 0; k < bins; ++k) {
    p.frequency[k] = static_cast<double>(k) * fs / static_cast<double>(M);
    const bool unpaired = k == 0 || k == M / 2;  // DC and Nyquist have no mirror bin
    p.density[k] = (unpaired ? 1.0 : 2.0) * scale * power[k];
  }
  return p;
}

double mean_frequency(const PowerSpectrum& psd, double f_max) {
  double num = 0.0, den = 0.0;
  // A relative slack of 1e-9 bin, so that f_max = Nyquist (or any bin's own frequency)
  // includes that bin despite rounding in k f_s/M.
  const double limit = f_max + 1e-9 * psd.resolution();
  for (std::size_t k = 1; k < psd.frequency.size() && psd.frequency[k] <= limit; ++k) {
    num += psd.frequency[k] * psd.density[k];
    den += psd.density[k];
  }
  return den > 0.0 ? num / den : std::numeric_limits<double>::quiet_NaN();
}

double peak_frequency(const PowerSpectrum& psd) {
  const std::size_t bins = psd.density.size();
  if (bins < 2) return std::numeric_limits<double>::quiet_NaN();
  const auto top = std::max_element(psd.density.begin() + 1, psd.density.end());
  if (!(*top > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  const auto k = static_cast<std::size_t>(top - psd.density.begin());
  double offset = 0.0;
  if (k >= 2 && k + 1 < bins && psd.density[k - 1] > 0.0 && psd.density[k + 1] > 0.0) {
    const double a = std::log(psd.density[k - 1]), b = std::log(psd.density[k]),
                 c = std::log(psd.density[k + 1]);
    const double curvature = a - 2.0 * b + c;
    if (curvature < 0.0) offset = std::clamp(0.5 * (a - c) / curvature, -0.5, 0.5);
  }
  return (static_cast<double>(k) + offset) * psd.resolution();
}

double integrated_power(const PowerSpectrum& psd) {
  double s = 0.0;
  for (const double d : psd.density) s += d;
  return s * psd.resolution();
}

}  // namespace dilatancy::fit
