#pragma once
/// Real roots of the balance cubic in real arithmetic only (SPEC §4).
///
/// With δ = r t, r = sqrt(p/3), the cubic δ³ − p δ + q = 0 (p > 0, q ≥ 0) becomes
///   t³ − 3 t + 2 w = 0,   w = 3√3 q / (2 p^{3/2}) ≥ 0.
/// For the model, p = b U³, q = a U², and w = u^{−5/2} with u = U/U_c.
///   w ≤ 1 (U ≥ U_c): three real roots, written with φ = arccos w ∈ [0, π/2]:
///     t₊ = 2 cos((π − φ)/3),  t₋ = 2 cos((π + φ)/3) = 2 sin(ψ/3) (ψ = π/2 − φ),
///     t₀ = −2 cos(φ/3)  (negative, unphysical).
///   w > 1 (U < U_c): one real root, t₀ = −2 cosh(arccosh(w)/3) < 0: no dilation.
/// The paper's Cardano form (its Eq. 15) needs complex principal branches exactly where the
/// physical roots exist; this form has no complex step and no cancellation: φ is taken from
/// 1 − w near the fold and ψ from w far from it, and t₋ from sin(ψ/3) when it is small.
#include <array>

namespace dilatancy::reduced {

/// Real roots in ascending order; only the first `count` entries are meaningful.
struct CubicRoots {
  int count = 0;
  std::array<double, 3> values{};
};

/// Roots of t³ − 3t + 2w = 0 for w ≥ 0; `one_minus_w` is 1 − w computed accurately by the
/// caller (it decides the branch and the fold's resolution).
[[nodiscard]] CubicRoots normalized_balance_roots(double w, double one_minus_w) noexcept;

/// Roots of δ³ − p δ + q = 0 for p > 0, q ≥ 0 (scaled from normalized_balance_roots).
[[nodiscard]] CubicRoots balance_roots(double p, double q) noexcept;

/// |f(δ)| / (|δ³| + |p δ| + |q|): the backward error of a root of δ³ − p δ + q.
[[nodiscard]] double relative_residual(double p, double q, double delta) noexcept;

}  // namespace dilatancy::reduced
