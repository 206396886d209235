#pragma once
/// Parameters of the reduced (scaling) model, SPEC §4:
///   δ³ − b U³ δ + a U² = 0,  a = C1 φ σ / (γ² F(x)³),  b = C2 / (σ γ³ F(x)³),  x = sqrt(g/σ)/γ.
/// C1 = C2 = 1 only fixes the shape; real sizes need C1, C2 fitted to simulations (SPEC §5).
#include "dilatancy/core/parameter.hpp"
#include "dilatancy/reduced/scaling_function.hpp"

namespace dilatancy::reduced {

struct ModelParameters {
  double C1 = 1.0;     // viscous-dissipation constant [1]
  double C2 = 1.0;     // collisional-dissipation constant [1]
  double phi = 0.8;    // area fraction of the dilated layer [1]
  double sigma = 1.0;  // grain diameter in x and in a, b [σ1]
  double g = 1.0;      // gravity [σ1 / time²]
  ScalingFunction F;
};

template <class Field>
void describe(ModelParameters& p, Field&& field) {
  field("C1", p.C1, "viscous dissipation constant C1", core::bounds::positive);
  field("C2", p.C2, "collisional dissipation constant C2", core::bounds::positive);
  field("phi", p.phi, "area fraction of the dilated layer", core::bounds::unit_interval_open_closed);
  field("sigma", p.sigma, "grain diameter sigma [sigma1]", core::bounds::positive);
  field("g", p.g, "gravitational acceleration g", core::bounds::positive);
  describe(p.F, field);
}

}  // namespace dilatancy::reduced
