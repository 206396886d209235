#pragma once
/// The bootstrap over runs behind every fit's uncertainty (Efron & Tibshirani 1993):
/// resample the runs with replacement, refit, and read the parameters' spread off the refits.
///
/// Runs at the same condition (U, γ', law) with different seeds form a group. Three ways to
/// draw (BootstrapMode), all of them the ordinary case resampling of the runs when every
/// condition has one seed:
///   runs        the runs themselves, as many as there are, with replacement (default)
///   conditions  the conditions with replacement, each with all its seeds (Davison & Hinkley
///               1997 §3.8: resampling clusters whole keeps within-condition structure)
///   two_stage   the conditions, then within each picked condition its seeds with replacement
///               (over-estimates the variance: within-condition noise is counted twice)
/// docs/fitting.md §5 gives the coverage each reached on synthetic sweeps with two seeds.
///
/// Intervals are percentile intervals of the draws (68%: the 16th to 84th percentile; 95%:
/// 2.5th to 97.5th), the percentile by linear interpolation between order statistics
/// (Hyndman & Fan type 7, numpy's default). The random numbers come from std::mt19937_64,
/// whose output the C++ standard fixes, through our own mapping to indices, so a seed gives
/// the same draws on every platform.
#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

namespace dilatancy::fit {

/// A uniform index in [0, n), n ≥ 1 (rejection sampling: no modulo bias).
[[nodiscard]] std::size_t uniform_index(std::mt19937_64& rng, std::size_t n);

enum class BootstrapMode { runs, conditions, two_stage };
/// "runs" / "conditions" / "two_stage"; ConfigError naming `key` otherwise.
[[nodiscard]] BootstrapMode parse_bootstrap_mode(const std::string& name, const std::string& key);

/// One bootstrap draw: indices into the runs; `groups` lists the runs of each condition.
[[nodiscard]] std::vector<std::size_t> resample(const std::vector<std::vector<std::size_t>>& groups,
                                                BootstrapMode mode, std::mt19937_64& rng);

/// q-quantile (q in [0, 1]) of `values` (any order), type 7.
[[nodiscard]] double percentile(std::vector<double> values, double q);

struct ParameterSpread {
  double sd = 0.0;                // standard deviation of the draws
  double ci68_lo = 0.0, ci68_hi = 0.0;
  double ci95_lo = 0.0, ci95_hi = 0.0;
};

/// The spread of one parameter's draws (at least two).
[[nodiscard]] ParameterSpread spread(std::span<const double> draws);

/// Pearson correlations of the columns of `draws` (row-major [n_draws][k]), k×k row-major; a
/// column that does not vary (a fixed or always-bounded parameter) has correlation 0 with the
/// others and 1 with itself.
[[nodiscard]] std::vector<double> correlation_matrix(std::span<const double> draws, std::size_t k);

}  // namespace dilatancy::fit
