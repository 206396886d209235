#pragma once
/// The (U, γ) grids the model is evaluated on: logarithmically spaced, endpoints exact.
#include <cstdint>
#include <vector>

#include "dilatancy/core/parameter.hpp"

namespace dilatancy::reduced {

inline constexpr core::Bound grid_size{2.0, 100000.0, false, false, "an integer in [2, 100000]"};

/// [grid] in a TOML file; flags --U-min --U-max --n-U --gamma-min --gamma-max --n-gamma.
struct GridConfig {
  double U_min = 0.1;       // [σ1/time]
  double U_max = 100.0;     // [σ1/time]
  std::int64_t n_U = 200;
  double gamma_min = 0.1;   // [1/time]
  double gamma_max = 1000.0;
  std::int64_t n_gamma = 200;
};

template <class Field>
void describe(GridConfig& c, Field&& field) {
  field("U_min", c.U_min, "smallest shear velocity U of the grid", core::bounds::positive);
  field("U_max", c.U_max, "largest shear velocity U of the grid", core::bounds::positive);
  field("n_U", c.n_U, "number of U values (log-spaced)", grid_size);
  field("gamma_min", c.gamma_min, "smallest damping gamma of the grid", core::bounds::positive);
  field("gamma_max", c.gamma_max, "largest damping gamma of the grid", core::bounds::positive);
  field("n_gamma", c.n_gamma, "number of gamma values (log-spaced)", grid_size);
}

/// ConfigError for an empty or inverted range (U_min >= U_max, gamma_min >= gamma_max).
void validate(const GridConfig& c);

/// n log-spaced values from lo to hi inclusive; the first and last are lo and hi exactly.
[[nodiscard]] std::vector<double> log_spaced(double lo, double hi, std::int64_t n);

}  // namespace dilatancy::reduced
