#pragma once
/// Weighted least-squares fits of the scaling function F(x) = ⟨f⟩/γ (paper Eq. 5 and 14,
/// SPEC §4–5) to the (x, F) points of simulated runs, in four models:
///
///   three_term_alpha_fixed   c0 + c1 x^(2/3) − c2 x^β     α fixed by the theory (SPEC §5)
///   three_term               c0 + c1 x^α − c2 x^β          α free
///   pure_power               c x^β
///   two_power                c1 x^α − c2 x^β
///
/// The signs of every coefficient are free (bounds ±coefficient_max), so the data can settle
/// SPEC §4's sign question: a fitted c2 < 0 means "+|c2| x^β". The objective is
///   χ²(p) = Σ_i ((F_model(x_i; p) − F_i) / s_i)²
/// with s_i the point's error (see FitOptions for the floor). The models are linear in their
/// coefficients, so NLopt works on the profile
///   χ²_P(θ) = min_{|c| ≤ c_max} χ²(c, θ)   (θ = the free exponents; the inner minimum is a
///                                         weighted linear least-squares solve with bounds)
/// — variable projection (Golub & Pereyra 1973): one or two dimensions for NLopt instead of
/// four or five, the coefficients exact at every θ, and the bounds of every parameter honoured.
/// The global stage and BOBYQA's polish both run on χ²_P.
///
/// With both exponents free the two power terms can trade places (c1 x^α − c2 x^β is the same
/// function as (−c2) x^β − (−c1) x^α); a fit is reported in the canonical order α ≥ β, the
/// paper's (2/3 > 5/9).
#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dilatancy/fit/nlopt_minimizer.hpp"
#include "dilatancy/reduced/scaling_function.hpp"

namespace dilatancy::fit {

enum class ScalingModel { three_term_alpha_fixed, three_term, pure_power, two_power };
inline constexpr std::array kScalingModels{ScalingModel::three_term_alpha_fixed,
                                           ScalingModel::three_term, ScalingModel::pure_power,
                                           ScalingModel::two_power};

/// The theory's exponent of F at large x (paper: δ independent of σ for thick layers).
inline constexpr double kTheoryAlpha = 2.0 / 3.0;

/// One term sign · p[coefficient] · x^e of a model, e = p[exponent] or `fixed_exponent`.
struct ScalingTerm {
  int coefficient = 0;         // index into the parameters
  double sign = 1.0;           // −1 for the "− c2 x^β" term
  int exponent = -1;           // index into the parameters, or −1: fixed_exponent
  double fixed_exponent = 0.0;
};

struct ScalingModelSpec {
  ScalingModel model;
  std::string_view name;                    // "three_term_alpha_fixed"
  std::string_view formula;                 // "c0 + c1 x^(2/3) - c2 x^beta"
  std::vector<std::string_view> parameters;  // reporting order, e.g. {c0, c1, c2, beta}
  std::vector<ScalingTerm> terms;
  std::vector<int> exponents;     // indices of the nonlinear parameters (θ)
  std::vector<int> coefficients;  // indices of the linear parameters (c), term order
  int alpha = -1, beta = -1;      // indices of α and β where both are free (canonical order)
};

[[nodiscard]] const ScalingModelSpec& spec(ScalingModel model);
/// By name; ConfigError naming `key` and the four names otherwise.
[[nodiscard]] ScalingModel parse_scaling_model(const std::string& name, const std::string& key);

/// F_model(x; p).
[[nodiscard]] double scaling_value(const ScalingModelSpec& s, std::span<const double> p, double x);

/// The fitted model as the reduced model's F(x) = c0 + c1 x^α − c2 x^β (every model is one:
/// pure_power is c0 = c1 = 0, c2 = −c; two_power has c0 = 0; α fixed is α = 2/3).
[[nodiscard]] reduced::ScalingFunction to_scaling_function(ScalingModel model,
                                                           std::span<const double> p);

struct ScalingPoint {
  double x = 0.0;      // sqrt(g/σ)/γ
  double F = 0.0;      // ⟨f⟩/γ
  double error = 0.0;  // s_i > 0
};

struct ScalingFitOptions {
  double exponent_min = 0.01;      // box of every free exponent
  double exponent_max = 3.0;
  double coefficient_max = 1000.0;  // |c| ≤ this for every coefficient
  MinimizerOptions minimizer;
};

struct ScalingFit {
  ScalingModel model = ScalingModel::three_term_alpha_fixed;
  std::vector<double> parameters;  // in spec(model).parameters order
  double chi2 = 0.0;
  std::size_t n_points = 0;
  Box box;                         // the bounds of every parameter
  std::vector<int> on_bound;       // per parameter: −1 lower, +1 upper, 0 inside
  std::vector<StageReport> stages;  // global, local (both on the profile χ²_P(θ))
};

/// The full fit: global stage, then BOBYQA's polish, on the profile χ²_P(θ).
/// std::invalid_argument for fewer points than parameters.
[[nodiscard]] ScalingFit fit_scaling(ScalingModel model, std::span<const ScalingPoint> points,
                                     const ScalingFitOptions& options);

/// A refit started from `from` (BOBYQA on the profile from its exponents): the bootstrap's fit.
[[nodiscard]] ScalingFit refit_scaling(const ScalingFit& from, std::span<const ScalingPoint> points,
                                       const ScalingFitOptions& options);

/// χ² of a model at p.
[[nodiscard]] double scaling_chi2(const ScalingModelSpec& s, std::span<const double> p,
                                  std::span<const ScalingPoint> points);

/// Information criteria with the errors taken as known (−2 ln L = χ² + const):
///   AIC = χ² + 2k,  BIC = χ² + k ln n.
[[nodiscard]] double akaike(double chi2, std::size_t k);
[[nodiscard]] double bayes(double chi2, std::size_t k, std::size_t n);

}  // namespace dilatancy::fit
