#pragma once
/// One-sided power spectral density by Welch's method and the spectral moments of SPEC §3.
///
/// Welch (1967): the series (minus its mean, which the caller subtracts: SPEC's δ(t) − ⟨δ⟩) is
/// cut into K segments of M samples overlapping by a fraction o, each multiplied by the
/// periodic Hann window w_i = ½(1 − cos(2π i/M)), Fourier transformed (Eigen's FFT, kissfft),
/// and the periodograms averaged:
///   S(f_k) = (2 / (f_s Σ w_i²)) ⟨|X_k|²⟩_segments,   f_k = k f_s/M,  k = 0 … ⌊M/2⌋,
/// with the factor 2 left out at k = 0 and (M even) at the Nyquist bin, so that
///   Σ_k S(f_k) Δf = ⟨Σ_i w_i² x_i² / Σ_i w_i²⟩_segments ≈ Var(x)     (Parseval).
/// Units: [x]² × time.
#include <cstddef>
#include <span>
#include <vector>

namespace dilatancy::fit {

struct WelchOptions {
  std::size_t segments = 8;  // K asked for: M = n / (1 + (K−1)(1−o)), then M is rounded down
  double overlap = 0.5;      // o, in [0, 1)
};

struct PowerSpectrum {
  std::vector<double> frequency;  // f_k [1/time], from 0 to the Nyquist frequency
  std::vector<double> density;    // S(f_k) [x² · time]
  std::size_t segment_length = 0; // M [samples]: a 2^a 3^b 5^c number (fast FFT), even
  std::size_t segment_count = 0;  // K actually used
  std::size_t step = 0;           // samples between segment starts, round(M (1 − o))
  double sample_dt = 0.0;         // 1/f_s [time]
  [[nodiscard]] double nyquist() const noexcept { return 0.5 / sample_dt; }
  [[nodiscard]] double resolution() const noexcept {
    return 1.0 / (sample_dt * static_cast<double>(segment_length));
  }
};

/// Welch PSD of `x` sampled every `dt`. ConfigError when a segment would hold fewer than 16
/// samples or the options are out of range.
[[nodiscard]] PowerSpectrum welch_psd(std::span<const double> x, double dt,
                                      const WelchOptions& options = {});

/// ⟨f⟩ = Σ f_k S_k / Σ S_k over the bins 0 < f_k ≤ f_max (SPEC §3: ∫ f S df / ∫ S df over
/// (0, f_max]; the uniform Δf cancels). The f = 0 bin is left out: it holds the segments'
/// offsets, not a fluctuation. NaN when no bin qualifies or the spectrum there is zero.
[[nodiscard]] double mean_frequency(const PowerSpectrum& psd, double f_max);

/// The frequency of the largest S(f_k), k ≥ 1, refined by a parabola through ln S at the
/// three bins around it (exact for a Gaussian peak, within a few percent of a bin for the
/// Hann window's main lobe). NaN for an all-zero spectrum.
[[nodiscard]] double peak_frequency(const PowerSpectrum& psd);

/// Σ S_k Δf over all bins: the variance the spectrum holds.
[[nodiscard]] double integrated_power(const PowerSpectrum& psd);

}  // namespace dilatancy::fit
