#pragma once
/// Synthetic series with known statistics for the reduction's tests.
///   AR(1):  x_t = φ x_{t−1} + sqrt(1 − φ²) σ ε_t,  ε ~ N(0, 1), started from the stationary
///   law, so Var x = σ², ρ(t) = φ^|t| and τ_int = ½ + Σ_{t≥1} φ^t = (1 + φ) / (2 (1 − φ)).
#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

namespace dilatancy::fit::testing {

/// φ that gives the integrated autocorrelation time τ_int (in samples, τ_int > ½).
inline double ar1_phi_for_tau(double tau_int) { return (2.0 * tau_int - 1.0) / (2.0 * tau_int + 1.0); }

inline std::vector<double> ar1(std::size_t n, double phi, double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> x(n);
  const double kick = std::sqrt(1.0 - phi * phi) * sigma;
  double v = sigma * normal(rng);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = v;
    v = phi * v + kick * normal(rng);
  }
  return x;
}

}  // namespace dilatancy::fit::testing
