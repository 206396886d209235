#pragma once
/// The reduced model evaluated at one damping γ and one shear velocity U (SPEC §4).
/// Everything that depends on γ alone (x, F, a, b, U_c, δ_c, d ln U_c/d ln γ) is computed once
/// per γ in GammaState, then reused for every U: the phase diagram and the single-point
/// command call the same two functions, so they agree bit for bit.
#include <optional>

#include "dilatancy/reduced/cubic.hpp"
#include "dilatancy/reduced/model_parameters.hpp"

namespace dilatancy::reduced {

struct GammaState {
  double gamma = 0;           // damping γ [1/time]
  double x = 0;               // sqrt(g/σ)/γ [1]
  double F = 0;               // F(x) [1]
  double dlnF_dlnx = 0;       // s = d ln F / d ln x [1]
  double a = 0;               // C1 φ σ / (γ² F³)
  double b = 0;               // C2 / (σ γ³ F³)
  double U_c = 0;             // (27 a² / (4 b³))^{1/5} [σ1/time]
  double delta_c = 0;         // 3a/(2 b U_c) = sqrt(b U_c³/3) [σ1]
  double dlnUc_dlngamma = 0;  // 1 − 3s/5 [1]
  double dlna_dlngamma = 0;   // −2 + 3s
  double dlnb_dlngamma = 0;   // −3 + 3s
};

struct PointState {
  double U = 0;                     // shear velocity [σ1/time]
  double u = 0;                     // U / U_c [1]
  CubicRoots roots;                 // all real roots of δ³ − bU³δ + aU² = 0, ascending [σ1]
  double delta_plus = 0;            // stable dilated branch; 0 below U_c (no dilation) [σ1]
  std::optional<double> delta_minus;  // unstable threshold, only for U ≥ U_c [σ1]
  double asymptote = 0;             // sqrt(b) U^{3/2}, the large-U limit of δ+ [σ1]
  /// Local exponents of δ+; defined strictly above U_c (they diverge at the fold).
  std::optional<double> dlndelta_dlnU;
  std::optional<double> dlndelta_dlngamma;
};

/// NumericalError if F(x) ≤ 0 or any coefficient is not finite at this γ; γ must be > 0.
[[nodiscard]] GammaState evaluate_gamma(const ModelParameters& params, double gamma);

/// U must be > 0.
[[nodiscard]] PointState evaluate_point(const GammaState& g, double U) noexcept;

/// Roots of the balance cubic scaled by δ_c, as functions of u = U/U_c alone (SPEC §4):
/// the universal curve. Same numbers as evaluate_point(...).roots / δ_c up to rounding.
[[nodiscard]] CubicRoots universal_roots(double u) noexcept;

/// The near-fold expansion δ±/δ_c ≈ 1 ± sqrt(5ε/3) + (11/9) ε, ε = u − 1 (first order is
/// SPEC §4's δ_c ± (U_c/3) sqrt(5 b (U − U_c)); the (11/9) ε term is its next order).
struct NearFold {
  double plus = 0, minus = 0;
};
[[nodiscard]] NearFold near_fold_expansion(double u, bool with_next_order) noexcept;

}  // namespace dilatancy::reduced
