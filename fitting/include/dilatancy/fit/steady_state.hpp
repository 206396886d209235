#pragma once
/// The steady-state mean of a sampled series and its honest error bar (SPEC §3, docs/reduction.md):
///   1. the end of the transient, by MSER-5 (White 1997; Franklin & White 2008), or given;
///   2. ⟨x⟩ over the steady part, with the error of the mean from block averaging
///      (Flyvbjerg & Petersen 1989) at the plateau of Lee, Needs & Towler (2011),
///   3. cross-checked by the integrated autocorrelation time with Sokal's automatic window.
/// All times here are in samples; the reduction converts them with the sampling interval.
#include <cstddef>
#include <span>
#include <vector>

namespace dilatancy::fit {

/// MSER-m truncation. The series is cut into n_b = ⌊n/m⌋ batch means Z_j of m consecutive
/// samples (the last n mod m samples are left out of the statistic), and
///   MSER(d) = Σ_{j>=d} (Z_j − Z̄_d)² / (n_b − d)²,   Z̄_d the mean of Z_d … Z_{n_b−1},
/// is minimised over d = 0 … ⌊n_b/2⌋: the truncation that best trades the bias of the
/// transient against the variance lost with the samples dropped. The steady part starts at
/// sample m·d*. The search stops at half the series, as usual for MSER, because near the end
/// of a series the statistic can fall by chance; d* at that limit means no steady state was
/// found (`at_limit`).
struct MserResult {
  std::size_t truncation = 0;     // first sample of the steady part, m·d*
  std::size_t batch = 5;          // m
  std::size_t batches = 0;        // n_b
  bool at_limit = false;          // d* = ⌊n_b/2⌋: the run may not have reached a steady state
  std::vector<double> statistic;  // MSER(d), d = 0 … ⌊n_b/2⌋
};

/// MSER-`batch` of `x` (needs at least 4 batches; ConfigError otherwise).
[[nodiscard]] MserResult mser(std::span<const double> x, std::size_t batch = 5);

/// One level of the blocking transformation: blocks of `block_size` consecutive samples.
struct BlockLevel {
  std::size_t block_size = 1;
  std::size_t blocks = 0;
  double error = 0.0;           // sqrt(s²_blocks / blocks), s² the unbiased variance of the block means
  double error_of_error = 0.0;  // error / sqrt(2 (blocks − 1)), the estimate's own scatter
};

/// Error of the mean by block averaging. Levels double the block size (an odd block left over
/// is dropped) while at least 4 blocks remain. The chosen level is the first one with
///   B³ > 2 n (ε_B/ε_1)⁴
/// (Lee, Needs & Towler 2011, as in pyblock): (ε_B/ε_1)² ≈ 2τ_int, so this asks for blocks
/// long against the correlation time, yet as many as possible. If no level qualifies the
/// plateau is not reached (`plateau` false) and the largest error among the levels with at
/// least 8 blocks is used: a lower bound, and the reduction warns.
struct BlockAverage {
  double mean = 0.0;
  double error = 0.0;
  std::size_t level = 0;  // index into levels
  bool plateau = false;
  std::vector<BlockLevel> levels;
};

[[nodiscard]] BlockAverage block_average(std::span<const double> x);

/// Integrated autocorrelation time with Sokal's window:
///   τ_int(W) = 1/2 + Σ_{t=1}^{W} ρ(t),  ρ(t) = C(t)/C(0)  (C from an FFT, biased 1/n normalisation),
/// W the smallest lag with W ≥ c τ_int(W) (c = 5). Var(x̄) ≈ C(0)·2τ_int/n; for white noise
/// τ_int = 1/2. The Madras–Sokal error of τ_int is τ_int sqrt(2(2W+1)/n).
struct AutocorrelationTime {
  double tau_int = 0.5;       // [samples]
  double tau_error = 0.0;     // [samples]
  std::size_t window = 0;     // W [samples]
  bool window_found = false;  // false: no W < n/2 satisfied the criterion (series too short)
  double variance = 0.0;      // C(0), the (biased) variance of the series
  double error_of_mean = 0.0; // sqrt(C(0)·2τ_int/n)
};

[[nodiscard]] AutocorrelationTime autocorrelation_time(std::span<const double> x, double c = 5.0);

/// Everything the reduction says about ⟨x⟩ over the steady part x[start…].
struct SteadyMean {
  std::size_t start = 0;     // first steady sample
  std::size_t samples = 0;   // n, the steady samples
  double mean = 0.0;
  double error = 0.0;        // block-averaging error (the one reported)
  double n_effective = 0.0;  // s²/error²: the number of independent samples it is worth
  BlockAverage blocks;
  AutocorrelationTime autocorrelation;
};

/// ⟨x⟩ over x[start…] with both error estimates (needs at least 16 samples).
[[nodiscard]] SteadyMean steady_mean(std::span<const double> x, std::size_t start);

}  // namespace dilatancy::fit
