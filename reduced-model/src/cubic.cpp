#include "dilatancy/reduced/cubic.hpp"

#include <cmath>
#include <numbers>

namespace dilatancy::reduced {

CubicRoots normalized_balance_roots(double w, double one_minus_w) noexcept {
  using std::numbers::pi;
  CubicRoots r;
  if (one_minus_w >= 0.0) {
    // Three real roots. Take the angle from whichever of w, 1 − w is small, so neither the
    // fold (w → 1) nor the far field (w → 0, where t₋ → 0) loses digits.
    double phi = 0.0, psi = 0.0;
    if (w < 0.5) {
      psi = std::asin(w);
      phi = 0.5 * pi - psi;
    } else {
      phi = 2.0 * std::asin(std::sqrt(0.5 * one_minus_w));
      psi = 0.5 * pi - phi;
    }
    r.count = 3;
    r.values = {-2.0 * std::cos(phi / 3.0), 2.0 * std::sin(psi / 3.0),
                2.0 * std::cos((pi - phi) / 3.0)};
  } else {
    r.count = 1;
    r.values = {-2.0 * std::cosh(std::acosh(w) / 3.0), 0.0, 0.0};
  }
  return r;
}

CubicRoots balance_roots(double p, double q) noexcept {
  const double scale = std::sqrt(p / 3.0);
  const double w = q / (2.0 * scale * scale * scale);
  CubicRoots r = normalized_balance_roots(w, 1.0 - w);
  for (int i = 0; i < r.count; ++i) r.values[i] *= scale;
  return r;
}

double relative_residual(double p, double q, double delta) noexcept {
  const double cube = delta * delta * delta;
  const double linear = p * delta;
  return std::abs(cube - linear + q) / (std::abs(cube) + std::abs(linear) + std::abs(q));
}

}  // namespace dilatancy::reduced
