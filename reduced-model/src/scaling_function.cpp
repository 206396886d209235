#include "dilatancy/reduced/scaling_function.hpp"

#include <cmath>

namespace dilatancy::reduced {

double ScalingFunction::value(double x) const noexcept {
  return c0 + c1 * std::pow(x, alpha) - c2 * std::pow(x, beta);
}

double ScalingFunction::log_slope(double x) const noexcept {
  return (c1 * alpha * std::pow(x, alpha) - c2 * beta * std::pow(x, beta)) / value(x);
}

}  // namespace dilatancy::reduced
