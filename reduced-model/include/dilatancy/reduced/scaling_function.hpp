#pragma once
/// The scaling function of the mean frequency, ⟨f⟩ = γ F(x), x = sqrt(g/σ)/γ (paper Eq. 5):
///   F(x) = c0 + c1 x^α − c2 x^β            (paper Eq. 14; SPEC §4)
/// Defaults are the paper's fit: c0 = 0.035, c1 = 2.781, α = 2/3, c2 = 1.942, β = 5/9.
/// The sign in front of c2 is the paper's as printed; SPEC §4 shows it may be a typo
/// (c2 = −1.942 gives the −1/2 … −2/3 exponents the paper claims). The signs of c0, c1, c2
/// are free here, so either reading can be evaluated.
#include "dilatancy/core/parameter.hpp"

namespace dilatancy::reduced {

struct ScalingFunction {
  double c0 = 0.035;
  double c1 = 2.781;
  double alpha = 2.0 / 3.0;
  double c2 = 1.942;
  double beta = 5.0 / 9.0;

  /// F(x) for x > 0.
  [[nodiscard]] double value(double x) const noexcept;
  /// The local exponent s = d ln F / d ln x = x F'(x) / F(x).
  [[nodiscard]] double log_slope(double x) const noexcept;
};

template <class Field>
void describe(ScalingFunction& f, Field&& field) {
  field("c0", f.c0, "constant term of F(x) = c0 + c1 x^alpha - c2 x^beta", core::bounds::finite);
  field("c1", f.c1, "coefficient of x^alpha in F(x)", core::bounds::finite);
  field("alpha", f.alpha, "first exponent of F(x) (theory: 2/3)", core::bounds::finite);
  field("c2", f.c2, "coefficient of -x^beta in F(x) (sign as printed in the paper)",
        core::bounds::finite);
  field("beta", f.beta, "second exponent of F(x) (paper: 5/9)", core::bounds::finite);
}

}  // namespace dilatancy::reduced
