#include "dilatancy/scene/walls.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::scene {

namespace {

// Relative slack of the tiling-feasibility test: lets d_min = d_max = Lx/m pass despite Lx/d
// being one ulp off an integer.
constexpr double kFeasibleSlack = 1e-12;

[[noreturn]] void reject(const std::string& key, double value, const std::string& expected) {
  throw core::ConfigError(key + " = " + core::format_double(value) + ": expected " + expected);
}

bool tiles(std::size_t m, double Lx, const WallRowConfig& c) noexcept {
  const double md = static_cast<double>(m);
  return m > 0 && md * c.d_min <= Lx * (1.0 + kFeasibleSlack) &&
         md * c.d_max >= Lx * (1.0 - kFeasibleSlack);
}

void validate(double Lx, const WallRowConfig& c) {
  if (!(std::isfinite(c.d_min) && c.d_min > 0.0)) reject("walls.d_min", c.d_min, "a finite number > 0");
  if (!(std::isfinite(c.d_max) && c.d_max >= c.d_min))
    reject("walls.d_max", c.d_max, "a finite number >= walls.d_min = " + core::format_double(c.d_min));
  if (!(std::isfinite(Lx) && Lx > c.d_max))
    reject("box.Lx", Lx, "a finite number > walls.d_max = " + core::format_double(c.d_max));
  // The counts that can tile are the integers in [Lx/d_max, Lx/d_min]; there may be none
  // when d_max < 2 d_min (e.g. Lx = 2.3 with diameters in [1, 1.1]).
  const double m_lo = std::ceil(Lx / c.d_max * (1.0 - kFeasibleSlack));
  const double m_hi = std::floor(Lx / c.d_min * (1.0 + kFeasibleSlack));
  if (m_lo > m_hi)
    reject("box.Lx", Lx,
           "a length some number m of disks with diameters in [walls.d_min, walls.d_max] = [" +
               core::format_double(c.d_min) + ", " + core::format_double(c.d_max) +
               "] can tile (m d_min <= Lx <= m d_max)");
}

// Uniform in [0, 1) from the top 53 bits: std::uniform_real_distribution is implementation
// defined, and a seed must give the same wall everywhere.
double unit_uniform(std::mt19937_64& rng) noexcept {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

}  // namespace

WallRow make_wall_row(double Lx, std::mt19937_64& rng, const WallRowConfig& config) {
  validate(Lx, config);
  const double d_min = config.d_min, d_max = config.d_max;
  const double span = d_max - d_min;

  std::vector<double> d;
  double sum = 0.0;
  while (sum < Lx) {
    d.push_back(d_min + span * unit_uniform(rng));
    sum += d.back();
  }
  const std::size_t n = d.size();
  const double sum_before = sum - d.back();

  // Keep n or n − 1 disks, whichever can tile and is closer; at least one of them can whenever
  // any count can (n − 1 < Lx/d_min and n ≥ Lx/d_max), and the lowest feasible count is the
  // fallback should rounding break that argument.
  std::size_t m = 0;
  if (tiles(n, Lx, config)) m = n;
  if (tiles(n - 1, Lx, config) && (m == 0 || Lx - sum_before < sum - Lx)) m = n - 1;
  if (m == 0) m = static_cast<std::size_t>(std::ceil(Lx / d_max * (1.0 - kFeasibleSlack)));
  while (d.size() < m) d.push_back(d_min + span * unit_uniform(rng));
  d.resize(m);

  const double md = static_cast<double>(m);
  sum = std::accumulate(d.begin(), d.end(), 0.0);
  if (sum > Lx && sum - md * d_min > 0.0) {
    const double t = std::clamp((Lx - md * d_min) / (sum - md * d_min), 0.0, 1.0);
    for (double& di : d) di = d_min + (di - d_min) * t;
  } else if (sum < Lx && md * d_max - sum > 0.0) {
    const double u = std::clamp((md * d_max - Lx) / (md * d_max - sum), 0.0, 1.0);
    for (double& di : d) di = d_max - (d_max - di) * u;
  }
  const double others = std::accumulate(d.begin(), d.end() - 1, 0.0);
  d.back() = std::clamp(Lx - others, d_min, d_max);

  WallRow row;
  row.x.resize(m);
  row.radius.resize(m);
  double left = 0.0;  // [σ1] left edge of disk k = Σ_{l<k} d_l
  for (std::size_t k = 0; k < m; ++k) {
    row.radius[k] = 0.5 * d[k];
    row.x[k] = left + row.radius[k];
    left += d[k];
  }
  return row;
}

double max_radius(const WallRow& row) noexcept {
  return row.radius.empty() ? 0.0 : *std::max_element(row.radius.begin(), row.radius.end());
}

}  // namespace dilatancy::scene
