#include "dilatancy/fit/dilated_layer.hpp"

#include <cmath>
#include <cstddef>
#include <limits>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::fit {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Mean of `v` over the bins whose centre lies in [lo, hi) (hi_closed: [lo, hi]).
double mean_over(const ProfileView& p, std::span<const double> v, double lo, double hi,
                 bool hi_closed) {
  double s = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < p.y.size(); ++i) {
    if (p.y[i] < lo || p.y[i] > hi || (!hi_closed && p.y[i] == hi)) continue;
    s += v[i];
    ++n;
  }
  return n > 0 ? s / n : kNaN;
}

}  // namespace

DilatedLayer dilated_layer(const ProfileView& p, const LayerGeometry& g) {
  const std::size_t n = p.y.size();
  if (n < 2 || p.vx.size() != n || p.phi.size() != n || p.temperature.size() != n)
    throw core::ConfigError("dilated layer: the profiles must share at least 2 bins (y: " +
                            std::to_string(n) + ", vx: " + std::to_string(p.vx.size()) +
                            ", area_fraction: " + std::to_string(p.phi.size()) + ")");
  if (!(g.U > 0.0))
    throw core::ConfigError("dilated layer: shear.U = " + core::format_double(g.U) +
                            ": the flowing-layer criterion v_x >= threshold*U needs U > 0");
  DilatedLayer d;
  const double v_min = g.threshold * g.U;
  const double phi_top = g.top - g.wall_band;
  // The highest bin under the piston whose φ counts: the search for y_b starts there, below
  // the band where the piston's disks sit and bins may be partly empty.
  std::size_t k = n;
  for (std::size_t i = n; i-- > 0;)
    if (p.y[i] <= phi_top) {
      k = i;
      break;
    }
  if (k == n || p.vx[k] < v_min) {
    d.phi = d.phi_bulk = d.temperature = kNaN;
    return d;
  }
  d.found = true;
  std::size_t i = k;
  while (i > 0 && p.vx[i - 1] >= v_min) --i;
  if (i == 0) {
    d.whole_packing = true;
    d.bottom = 0.0;
  } else {
    // v_x crosses θU between the centres y[i−1] (below) and y[i] (at or above).
    const double v0 = p.vx[i - 1], v1 = p.vx[i];
    const double s = v1 > v0 ? (v_min - v0) / (v1 - v0) : 0.0;
    d.bottom = p.y[i - 1] + s * (p.y[i] - p.y[i - 1]);
  }
  d.thickness = g.top - d.bottom;
  d.phi = mean_over(p, p.phi, d.bottom, phi_top, true);
  d.temperature = mean_over(p, p.temperature, d.bottom, phi_top, true);
  d.phi_bulk = mean_over(p, p.phi, g.wall_band, d.bottom, false);
  return d;
}

}  // namespace dilatancy::fit
