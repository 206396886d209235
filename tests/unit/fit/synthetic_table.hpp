#pragma once
// Collected tables made from a known reduced model, for the fit tests: runs on a (γ', U, seed)
// grid whose F = ⟨f⟩/γ' is the model's F(x) with relative Gaussian noise and whose ⟨δ⟩ is the
// model's δ+ with Gaussian noise, each with its true standard error in the table.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "dilatancy/fit/collected_table.hpp"
#include "dilatancy/fit/dilation_fit.hpp"
#include "dilatancy/reduced/grid.hpp"
#include "dilatancy/reduced/model_parameters.hpp"

namespace dilatancy::fit::testing {

struct SyntheticDesign {
  std::vector<double> gammas = reduced::log_spaced(0.5, 500.0, 12);
  std::vector<double> Us = {2.0, 6.0, 20.0};
  int seeds = 1;
  double F_noise = 0.03;      // relative standard error of F
  double delta_noise = 0.05;  // relative standard error of ⟨δ⟩ (of max(δ+, 1))
};

inline CollectedTable synthetic_table(const reduced::ModelParameters& truth,
                                      const SyntheticDesign& d, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  CollectedTable t;
  t.tool_version = "test";
  for (const double gamma : d.gammas) {
    const double x = std::sqrt(truth.g / truth.sigma) / gamma;
    const double F = truth.F.value(x);
    for (const double U : d.Us)
      for (int seed = 1; seed <= d.seeds; ++seed) {
        CollectedPoint p;
        p.U = U;
        p.gamma = gamma;
        p.law = "hooke";
        p.seed = seed;
        p.x = x;
        p.F = F * (1.0 + d.F_noise * normal(rng));
        p.f_mean = p.F * gamma;
        p.f_mean_error = d.F_noise * F * gamma;
        const double delta = model_delta_plus(truth, U, gamma);
        p.mean_delta_error = d.delta_noise * std::max(delta, 1.0);
        p.mean_delta = delta + p.mean_delta_error * normal(rng);
        p.phi = truth.phi;
        p.sigma = truth.sigma;
        p.g = truth.g;
        char name[64];  // snprintf: GCC 12's -Wrestrict misfires on chains of string +
        std::snprintf(name, sizeof name, "g%g_U%g_s%d.h5", gamma, U, seed);
        p.file = name;
        t.points.push_back(p);
      }
  }
  return t;
}

}  // namespace dilatancy::fit::testing
