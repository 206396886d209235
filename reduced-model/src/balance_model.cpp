#include "dilatancy/reduced/balance_model.hpp"

#include <cmath>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::reduced {

namespace {

std::string at_gamma(double gamma) { return " at gamma = " + core::format_double(gamma); }

/// u = U/U_c → (w, 1 − w) with w = u^{−5/2}, both to full relative precision.
struct FoldDistance {
  double w, one_minus_w;
};
FoldDistance fold_distance(double u) noexcept {
  const double log_w = -2.5 * std::log(u);
  return {std::exp(log_w), -std::expm1(log_w)};
}

}  // namespace

GammaState evaluate_gamma(const ModelParameters& params, double gamma) {
  if (!(gamma > 0.0) || !std::isfinite(gamma))
    throw core::ConfigError("gamma = " + core::format_double(gamma) +
                            ": expected a finite number > 0");
  GammaState s;
  s.gamma = gamma;
  s.x = std::sqrt(params.g / params.sigma) / gamma;
  s.F = params.F.value(s.x);
  if (!(s.F > 0.0) || !std::isfinite(s.F))
    throw core::NumericalError(
        "F(x) = " + core::format_double(s.F) + " at x = " + core::format_double(s.x) +
        at_gamma(gamma) + ": the scaling function must be > 0 (<f> = gamma F is a frequency); "
        "check c0, c1, alpha, c2, beta");
  s.dlnF_dlnx = params.F.log_slope(s.x);
  const double log_F3 = 3.0 * std::log(s.F);
  const double log_gamma = std::log(gamma);
  const double log_a = std::log(params.C1 * params.phi * params.sigma) - 2.0 * log_gamma - log_F3;
  const double log_b = std::log(params.C2 / params.sigma) - 3.0 * log_gamma - log_F3;
  s.a = std::exp(log_a);
  s.b = std::exp(log_b);
  // In logarithms, so that extreme (γ, F) cannot overflow a² or b³.
  const double log_Uc = 0.2 * (std::log(27.0 / 4.0) + 2.0 * log_a - 3.0 * log_b);
  s.U_c = std::exp(log_Uc);
  s.delta_c = std::exp(0.5 * (log_b + 3.0 * log_Uc - std::log(3.0)));
  s.dlna_dlngamma = -2.0 + 3.0 * s.dlnF_dlnx;
  s.dlnb_dlngamma = -3.0 + 3.0 * s.dlnF_dlnx;
  s.dlnUc_dlngamma = 1.0 - 0.6 * s.dlnF_dlnx;
  const bool representable = std::isfinite(s.dlnF_dlnx) && std::isnormal(s.a) &&
                             std::isnormal(s.b) && std::isnormal(s.U_c) &&
                             std::isnormal(s.delta_c);
  if (!representable)
    throw core::NumericalError("the model's coefficients overflow" + at_gamma(gamma) +
                                 " (a = " + core::format_double(s.a) +
                                 ", b = " + core::format_double(s.b) + ")");
  return s;
}

PointState evaluate_point(const GammaState& g, double U) noexcept {
  PointState out;
  out.U = U;
  out.u = U / g.U_c;
  const double log_U = std::log(U);
  // r = sqrt(b U³ / 3): the roots are r·t with t the roots of t³ − 3t + 2w = 0.
  const double r = std::exp(0.5 * (std::log(g.b) + 3.0 * log_U - std::log(3.0)));
  const auto [w, one_minus_w] = fold_distance(out.u);
  out.roots = normalized_balance_roots(w, one_minus_w);
  for (int i = 0; i < out.roots.count; ++i) out.roots.values[i] *= r;
  out.asymptote = std::exp(0.5 * std::log(g.b) + 1.5 * log_U);

  if (out.roots.count == 3) {
    out.delta_plus = out.roots.values[2];
    out.delta_minus = out.roots.values[1];
  }
  if (out.roots.count == 3 && one_minus_w > 0.0) {
    // Implicit differentiation of f = δ³ − pδ + q, p = bU³, q = aU²:
    //   d ln δ/d ln U = (3pδ − 2q) / (δ f_δ),  d ln δ/d ln γ = (ε_b pδ − ε_a q) / (δ f_δ),
    // with f_δ = 3δ² − p written as 3r² sin φ / sin θ₊ (θ₊ = (π − φ)/3): exact, and free of
    // the cancellation 3δ² − p suffers near the fold.
    const double d = out.delta_plus;
    const double p = g.b * U * U * U;
    const double q = g.a * U * U;
    const double half_t = 0.5 * d / r;  // cos θ₊
    const double sin_theta = std::sqrt((1.0 - half_t) * (1.0 + half_t));
    const double sin_phi = std::sqrt(one_minus_w * (1.0 + w));
    const double f_delta = 3.0 * r * r * sin_phi / sin_theta;
    const double denominator = d * f_delta;
    out.dlndelta_dlnU = (3.0 * p * d - 2.0 * q) / denominator;
    out.dlndelta_dlngamma = (g.dlnb_dlngamma * p * d - g.dlna_dlngamma * q) / denominator;
  }
  return out;
}

CubicRoots universal_roots(double u) noexcept {
  const auto [w, one_minus_w] = fold_distance(u);
  CubicRoots r = normalized_balance_roots(w, one_minus_w);
  const double scale = u * std::sqrt(u);  // r/δ_c = u^{3/2}
  for (int i = 0; i < r.count; ++i) r.values[i] *= scale;
  return r;
}

NearFold near_fold_expansion(double u, bool with_next_order) noexcept {
  const double eps = u - 1.0;
  const double split = std::sqrt(5.0 * eps / 3.0);
  const double shift = with_next_order ? 11.0 / 9.0 * eps : 0.0;
  return {1.0 + split + shift, 1.0 - split + shift};
}

}  // namespace dilatancy::reduced
