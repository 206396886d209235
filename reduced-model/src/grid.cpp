#include "dilatancy/reduced/grid.hpp"

#include <cmath>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::reduced {

void validate(const GridConfig& c) {
  using core::format_double;
  if (!(c.U_min < c.U_max))
    throw core::ConfigError("grid.U_min = " + format_double(c.U_min) + ", grid.U_max = " +
                            format_double(c.U_max) + ": expected U_min < U_max");
  if (!(c.gamma_min < c.gamma_max))
    throw core::ConfigError("grid.gamma_min = " + format_double(c.gamma_min) +
                            ", grid.gamma_max = " + format_double(c.gamma_max) +
                            ": expected gamma_min < gamma_max");
}

std::vector<double> log_spaced(double lo, double hi, std::int64_t n) {
  std::vector<double> v(static_cast<std::size_t>(n));
  const double log_lo = std::log(lo);
  const double step = (std::log(hi) - log_lo) / static_cast<double>(n - 1);
  for (std::int64_t i = 0; i < n; ++i)
    v[static_cast<std::size_t>(i)] = std::exp(log_lo + step * static_cast<double>(i));
  v.front() = lo;
  v.back() = hi;
  return v;
}

}  // namespace dilatancy::reduced
