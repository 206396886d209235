#pragma once
// Random model parameters and (U, γ) points for the property tests of the reduced model.
#include <cmath>
#include <optional>
#include <random>

#include "dilatancy/core/error.hpp"
#include "dilatancy/reduced/balance_model.hpp"

namespace dilatancy::reduced::testing {

struct RandomPoint {
  ModelParameters params;
  double U = 0, gamma = 0;
};

/// Log-uniform in [lo, hi].
inline double log_uniform(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> d(std::log(lo), std::log(hi));
  return std::exp(d(rng));
}

/// U and γ over the whole range the issue asks for (1e-3 … 1e4), parameters over wide ranges,
/// F the paper's form with perturbed coefficients (either sign of c2). Draws where F(x) ≤ 0 are
/// redrawn: the model is undefined there and evaluate_gamma refuses them (tested apart).
inline RandomPoint draw_point(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (;;) {
    RandomPoint p;
    p.U = log_uniform(rng, 1e-3, 1e4);
    p.gamma = log_uniform(rng, 1e-3, 1e4);
    p.params.C1 = log_uniform(rng, 1e-2, 1e2);
    p.params.C2 = log_uniform(rng, 1e-2, 1e2);
    p.params.phi = 0.05 + 0.95 * unit(rng);
    p.params.sigma = log_uniform(rng, 0.5, 2.0);
    p.params.g = log_uniform(rng, 0.1, 10.0);
    p.params.F.c0 = 0.02 + 0.03 * unit(rng);
    p.params.F.c1 = 2.0 + 1.5 * unit(rng);
    p.params.F.c2 = (unit(rng) < 0.5 ? -1.0 : 1.0) * (1.0 + 1.0 * unit(rng));
    try {
      (void)evaluate_gamma(p.params, p.gamma);
      return p;
    } catch (const core::NumericalError&) {
    }
  }
}

}  // namespace dilatancy::reduced::testing
