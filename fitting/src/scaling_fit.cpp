#include "dilatancy/fit/scaling_fit.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "dilatancy/core/error.hpp"

namespace dilatancy::fit {

namespace {

const std::array<ScalingModelSpec, 4>& specs() {
  static const std::array<ScalingModelSpec, 4> all{{
      {ScalingModel::three_term_alpha_fixed, "three_term_alpha_fixed",
       "c0 + c1 x^(2/3) - c2 x^beta", {"c0", "c1", "c2", "beta"},
       {{0, 1.0, -1, 0.0}, {1, 1.0, -1, kTheoryAlpha}, {2, -1.0, 3, 0.0}}, {3}, {0, 1, 2}, -1, 3},
      {ScalingModel::three_term, "three_term", "c0 + c1 x^alpha - c2 x^beta",
       {"c0", "c1", "alpha", "c2", "beta"},
       {{0, 1.0, -1, 0.0}, {1, 1.0, 2, 0.0}, {3, -1.0, 4, 0.0}}, {2, 4}, {0, 1, 3}, 2, 4},
      {ScalingModel::pure_power, "pure_power", "c x^beta", {"c", "beta"}, {{0, 1.0, 1, 0.0}},
       {1}, {0}, -1, 1},
      {ScalingModel::two_power, "two_power", "c1 x^alpha - c2 x^beta",
       {"c1", "alpha", "c2", "beta"}, {{0, 1.0, 1, 0.0}, {2, -1.0, 3, 0.0}}, {1, 3}, {0, 2}, 1, 3},
  }};
  return all;
}

double term_exponent(const ScalingTerm& t, std::span<const double> p) {
  return t.exponent >= 0 ? p[static_cast<std::size_t>(t.exponent)] : t.fixed_exponent;
}

/// At most three terms: the normal equations live on the stack.
using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;
using SmallVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1>;

/// The points as the profile needs them: ln x (x^e = exp(e ln x), cheaper than pow), 1/s, F/s,
/// and a workspace for the weighted basis, reused by every evaluation of the profile.
struct Design {
  Eigen::ArrayXd log_x, weight, target;  // ln x_i, 1/s_i, F_i/s_i
  mutable Eigen::MatrixXd basis;         // A_ij = sign_j x_i^e_j / s_i
  explicit Design(std::span<const ScalingPoint> points)
      : log_x(static_cast<Eigen::Index>(points.size())),
        weight(static_cast<Eigen::Index>(points.size())),
        target(static_cast<Eigen::Index>(points.size())) {
    for (std::size_t i = 0; i < points.size(); ++i) {
      const auto k = static_cast<Eigen::Index>(i);
      log_x(k) = std::log(points[i].x);
      weight(k) = 1.0 / points[i].error;
      target(k) = points[i].F / points[i].error;
    }
  }
};

/// min ‖A c − b‖² over |c_j| ≤ c_max, A = the weighted basis at the exponents in p, b = F/s.
/// Solved through the normal equations G c = h (G = AᵀA, at most 3×3), Jacobi-scaled and
/// factored by a complete orthogonal decomposition: rank-revealing, so coinciding exponents
/// (collinear columns) give the minimum-norm solution instead of a division by zero. When the
/// solution leaves the box, every assignment of the m ≤ 3 coefficients to free / lower / upper
/// is tried (3^m reduced solves) and the best feasible one kept — exact for this convex
/// problem, since the optimum's free coefficients minimise the problem reduced to them.
/// Returns χ² from the residual itself (no cancellation), c in `c`.
double bounded_least_squares(const ScalingModelSpec& s, std::span<const double> p,
                             const Design& d, double c_max, SmallVector& c) {
  const Eigen::Index n = d.log_x.size(), m = static_cast<Eigen::Index>(s.terms.size());
  Eigen::MatrixXd& A = d.basis;
  A.resize(n, m);
  for (Eigen::Index j = 0; j < m; ++j) {
    const ScalingTerm& t = s.terms[static_cast<std::size_t>(j)];
    A.col(j) = (t.sign * (term_exponent(t, p) * d.log_x).exp() * d.weight).matrix();
  }
  const Eigen::VectorXd b = d.target.matrix();
  SmallMatrix G = A.transpose() * A;
  const SmallVector h = A.transpose() * b;
  SmallVector scale(m);
  for (Eigen::Index j = 0; j < m; ++j) scale(j) = G(j, j) > 0.0 ? 1.0 / std::sqrt(G(j, j)) : 1.0;
  // Solves the problem restricted to the coefficients with free(j), the others held at c.
  auto solve_free = [&](const std::array<bool, 3>& free, SmallVector& x) {
    std::array<Eigen::Index, 3> index{};
    Eigen::Index k = 0;
    for (Eigen::Index j = 0; j < m; ++j)
      if (free[static_cast<std::size_t>(j)]) index[static_cast<std::size_t>(k++)] = j;
    if (k == 0) return;
    SmallMatrix Gf(k, k);
    SmallVector hf(k);
    for (Eigen::Index a = 0; a < k; ++a) {
      const Eigen::Index ja = index[static_cast<std::size_t>(a)];
      hf(a) = h(ja);
      for (Eigen::Index j = 0; j < m; ++j)
        if (!free[static_cast<std::size_t>(j)]) hf(a) -= G(ja, j) * x(j);
      for (Eigen::Index bb = 0; bb < k; ++bb)
        Gf(a, bb) = G(ja, index[static_cast<std::size_t>(bb)]) * scale(ja) *
                    scale(index[static_cast<std::size_t>(bb)]);
      hf(a) *= scale(ja);
    }
    const SmallVector y = Gf.completeOrthogonalDecomposition().solve(hf);
    for (Eigen::Index a = 0; a < k; ++a)
      x(index[static_cast<std::size_t>(a)]) = y(a) * scale(index[static_cast<std::size_t>(a)]);
  };
  auto chi2_of = [&](const SmallVector& x) { return (A * x - b).squaredNorm(); };
  c = SmallVector::Zero(m);
  solve_free({true, true, true}, c);
  if ((c.array().abs() <= c_max).all()) return chi2_of(c);
  int combinations = 1;
  for (Eigen::Index j = 0; j < m; ++j) combinations *= 3;
  double best = std::numeric_limits<double>::infinity();
  SmallVector best_c = c.cwiseMax(-c_max).cwiseMin(c_max);
  for (int code = 0; code < combinations; ++code) {
    SmallVector trial = SmallVector::Zero(m);
    std::array<bool, 3> free{false, false, false};
    int digits = code;
    for (Eigen::Index j = 0; j < m; ++j, digits /= 3) {
      const int state = digits % 3;  // 0 free, 1 lower, 2 upper
      free[static_cast<std::size_t>(j)] = state == 0;
      if (state != 0) trial(j) = state == 1 ? -c_max : c_max;
    }
    solve_free(free, trial);
    if ((trial.array().abs() > c_max * (1.0 + 1e-12)).any()) continue;
    const double chi2 = chi2_of(trial);
    if (chi2 < best) {
      best = chi2;
      best_c = trial;
    }
  }
  c = best_c;
  return std::isfinite(best) ? best : chi2_of(c);
}

Box exponent_box(const ScalingModelSpec& s, const ScalingFitOptions& o) {
  Box box;
  for (std::size_t i = 0; i < s.exponents.size(); ++i) {
    box.lower.push_back(o.exponent_min);
    box.upper.push_back(o.exponent_max);
  }
  return box;
}

Box full_box(const ScalingModelSpec& s, const ScalingFitOptions& o) {
  Box box;
  box.lower.assign(s.parameters.size(), -o.coefficient_max);
  box.upper.assign(s.parameters.size(), o.coefficient_max);
  for (const int e : s.exponents) {
    box.lower[static_cast<std::size_t>(e)] = o.exponent_min;
    box.upper[static_cast<std::size_t>(e)] = o.exponent_max;
  }
  return box;
}

/// The profile: p with its exponents set to θ and its coefficients the bounded least-squares
/// solution there; χ²_P(θ) in chi2.
std::vector<double> profile_parameters(const ScalingModelSpec& s, std::span<const double> theta,
                                       const Design& d, double c_max, double& chi2) {
  std::vector<double> p(s.parameters.size(), 0.0);
  for (std::size_t i = 0; i < s.exponents.size(); ++i)
    p[static_cast<std::size_t>(s.exponents[i])] = theta[i];
  SmallVector c;
  chi2 = bounded_least_squares(s, p, d, c_max, c);
  for (std::size_t j = 0; j < s.terms.size(); ++j)
    p[static_cast<std::size_t>(s.terms[j].coefficient)] = c(static_cast<Eigen::Index>(j));
  return p;
}

Objective profile_objective(const ScalingModelSpec& s, const Design& d, double c_max) {
  return [&s, &d, c_max](std::span<const double> theta) {
    double chi2 = 0.0;
    (void)profile_parameters(s, theta, d, c_max, chi2);
    return chi2;
  };
}

std::vector<double> exponents_of(const ScalingModelSpec& s, std::span<const double> p) {
  std::vector<double> theta;
  for (const int e : s.exponents) theta.push_back(p[static_cast<std::size_t>(e)]);
  return theta;
}

/// c1 x^α − c2 x^β written with α ≥ β (the swap leaves the function unchanged). In every
/// spec with both exponents free the coefficient sits just before its exponent.
void canonicalize(const ScalingModelSpec& s, std::vector<double>& p) {
  if (s.alpha < 0) return;
  const auto a = static_cast<std::size_t>(s.alpha), b = static_cast<std::size_t>(s.beta);
  const auto ca = static_cast<std::size_t>(s.alpha - 1), cb = static_cast<std::size_t>(s.beta - 1);
  if (p[a] >= p[b]) return;
  std::swap(p[a], p[b]);
  const double c1 = p[ca], c2 = p[cb];
  p[ca] = -c2;
  p[cb] = -c1;
}

void check_size(const ScalingModelSpec& s, std::span<const ScalingPoint> points) {
  if (points.size() < s.parameters.size())
    throw std::invalid_argument("fit of " + std::string(s.name) + ": " +
                                std::to_string(points.size()) + " points for " +
                                std::to_string(s.parameters.size()) + " parameters");
}

/// The fit at the profile's optimum θ.
void finish(const ScalingModelSpec& s, std::span<const double> theta, const Design& d,
            double c_max, std::span<const ScalingPoint> points, ScalingFit& fit) {
  double chi2 = 0.0;
  std::vector<double> p = profile_parameters(s, theta, d, c_max, chi2);
  canonicalize(s, p);
  fit.chi2 = scaling_chi2(s, p, points);
  fit.on_bound = on_bounds(p, fit.box);
  fit.parameters = std::move(p);
  fit.n_points = points.size();
}

}  // namespace

const ScalingModelSpec& spec(ScalingModel model) {
  return specs()[static_cast<std::size_t>(model)];
}

ScalingModel parse_scaling_model(const std::string& name, const std::string& key) {
  for (const ScalingModelSpec& s : specs())
    if (s.name == name) return s.model;
  throw core::ConfigError(key + " = '" + name +
                          "': expected three_term_alpha_fixed, three_term, pure_power or two_power");
}

double scaling_value(const ScalingModelSpec& s, std::span<const double> p, double x) {
  double v = 0.0;
  for (const ScalingTerm& t : s.terms)
    v += t.sign * p[static_cast<std::size_t>(t.coefficient)] * std::pow(x, term_exponent(t, p));
  return v;
}

reduced::ScalingFunction to_scaling_function(ScalingModel model, std::span<const double> p) {
  reduced::ScalingFunction f;
  switch (model) {
    case ScalingModel::three_term_alpha_fixed:
      f = {p[0], p[1], kTheoryAlpha, p[2], p[3]};
      break;
    case ScalingModel::three_term:
      f = {p[0], p[1], p[2], p[3], p[4]};
      break;
    case ScalingModel::pure_power:
      f = {0.0, 0.0, kTheoryAlpha, -p[0], p[1]};  // c x^β = −(−c) x^β; α is then irrelevant
      break;
    case ScalingModel::two_power:
      f = {0.0, p[0], p[1], p[2], p[3]};
      break;
  }
  return f;
}

double scaling_chi2(const ScalingModelSpec& s, std::span<const double> p,
                    std::span<const ScalingPoint> points) {
  double chi2 = 0.0;
  for (const ScalingPoint& pt : points) {
    const double r = (scaling_value(s, p, pt.x) - pt.F) / pt.error;
    chi2 += r * r;
  }
  return chi2;
}

double akaike(double chi2, std::size_t k) { return chi2 + 2.0 * static_cast<double>(k); }

double bayes(double chi2, std::size_t k, std::size_t n) {
  return chi2 + static_cast<double>(k) * std::log(static_cast<double>(n));
}

ScalingFit fit_scaling(ScalingModel model, std::span<const ScalingPoint> points,
                       const ScalingFitOptions& options) {
  const ScalingModelSpec& s = spec(model);
  check_size(s, points);
  const Design d(points);
  ScalingFit fit;
  fit.model = model;
  fit.box = full_box(s, options);
  const Box theta_box = exponent_box(s, options);
  // Start where the theory and the paper point: α = 2/3, β = 1/2 (clamped into the box).
  std::vector<double> theta0;
  for (const int e : s.exponents) {
    const double guess = e == s.alpha ? kTheoryAlpha : 0.5;
    theta0.push_back(std::clamp(guess, options.exponent_min, options.exponent_max));
  }
  const Objective profile = profile_objective(s, d, options.coefficient_max);
  const MinimizerResult global = minimize_global(profile, theta_box, theta0, options.minimizer);
  fit.stages.push_back(global.report);
  const MinimizerResult local = minimize_local(profile, theta_box, global.x, options.minimizer);
  fit.stages.push_back(local.report);
  finish(s, local.x, d, options.coefficient_max, points, fit);
  return fit;
}

ScalingFit refit_scaling(const ScalingFit& from, std::span<const ScalingPoint> points,
                         const ScalingFitOptions& options) {
  const ScalingModelSpec& s = spec(from.model);
  check_size(s, points);
  const Design d(points);
  ScalingFit fit;
  fit.model = from.model;
  fit.box = from.box;
  // A resample moves the exponents by a fraction of their interval: a first trust region of
  // 0.05, not a tenth of the whole box; and a bootstrap draw needs no more than 1e-7 relative.
  MinimizerOptions mo = options.minimizer;
  mo.xtol_rel = std::max(mo.xtol_rel, 1e-7);
  mo.ftol_rel = std::max(mo.ftol_rel, 1e-10);
  const std::vector<double> step(s.exponents.size(), 0.05);
  const MinimizerResult local =
      minimize_local(profile_objective(s, d, options.coefficient_max), exponent_box(s, options),
                     exponents_of(s, from.parameters), mo, "bootstrap", step);
  fit.stages.push_back(local.report);
  finish(s, local.x, d, options.coefficient_max, points, fit);
  return fit;
}

}  // namespace dilatancy::fit
