#include "dilatancy/fit/bootstrap.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "dilatancy/core/error.hpp"

namespace dilatancy::fit {

std::size_t uniform_index(std::mt19937_64& rng, std::size_t n) {
  if (n == 0) throw std::invalid_argument("uniform_index: n = 0");
  const std::uint64_t range = n;
  // The largest multiple of n that fits: values at or above it would favour small indices.
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                              std::numeric_limits<std::uint64_t>::max() % range;
  std::uint64_t v = rng();
  while (v >= limit) v = rng();
  return static_cast<std::size_t>(v % range);
}

BootstrapMode parse_bootstrap_mode(const std::string& name, const std::string& key) {
  if (name == "runs") return BootstrapMode::runs;
  if (name == "conditions") return BootstrapMode::conditions;
  if (name == "two_stage") return BootstrapMode::two_stage;
  throw core::ConfigError(key + " = '" + name + "': expected runs, conditions or two_stage");
}

std::vector<std::size_t> resample(const std::vector<std::vector<std::size_t>>& groups,
                                  BootstrapMode mode, std::mt19937_64& rng) {
  std::vector<std::size_t> out;
  if (mode == BootstrapMode::runs) {
    std::vector<std::size_t> runs;
    for (const auto& g : groups) runs.insert(runs.end(), g.begin(), g.end());
    for (std::size_t i = 0; i < runs.size(); ++i) out.push_back(runs[uniform_index(rng, runs.size())]);
    return out;
  }
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const std::vector<std::size_t>& runs = groups[uniform_index(rng, groups.size())];
    if (mode == BootstrapMode::conditions) {
      out.insert(out.end(), runs.begin(), runs.end());
      continue;
    }
    for (std::size_t r = 0; r < runs.size(); ++r) out.push_back(runs[uniform_index(rng, runs.size())]);
  }
  return out;
}

double percentile(std::vector<double> values, double q) {
  if (values.empty()) throw std::invalid_argument("percentile of no values");
  std::sort(values.begin(), values.end());
  const double h = q * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (h - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

ParameterSpread spread(std::span<const double> draws) {
  if (draws.size() < 2) throw std::invalid_argument("spread of fewer than two draws");
  const std::vector<double> v(draws.begin(), draws.end());
  double mean = 0.0;
  for (const double d : v) mean += d;
  mean /= static_cast<double>(v.size());
  double ss = 0.0;
  for (const double d : v) ss += (d - mean) * (d - mean);
  ParameterSpread s;
  s.sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
  s.ci68_lo = percentile(v, 0.16);
  s.ci68_hi = percentile(v, 0.84);
  s.ci95_lo = percentile(v, 0.025);
  s.ci95_hi = percentile(v, 0.975);
  return s;
}

std::vector<double> correlation_matrix(std::span<const double> draws, std::size_t k) {
  const std::size_t n = k == 0 ? 0 : draws.size() / k;
  std::vector<double> mean(k, 0.0), sd(k, 0.0), c(k * k, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t a = 0; a < k; ++a) mean[a] += draws[i * k + a] / static_cast<double>(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t a = 0; a < k; ++a)
      for (std::size_t b = 0; b < k; ++b)
        c[a * k + b] += (draws[i * k + a] - mean[a]) * (draws[i * k + b] - mean[b]);
  for (std::size_t a = 0; a < k; ++a) sd[a] = std::sqrt(c[a * k + a]);
  for (std::size_t a = 0; a < k; ++a)
    for (std::size_t b = 0; b < k; ++b) {
      const double denominator = sd[a] * sd[b];
      c[a * k + b] = a == b ? 1.0 : (denominator > 0.0 ? c[a * k + b] / denominator : 0.0);
    }
  return c;
}

}  // namespace dilatancy::fit
