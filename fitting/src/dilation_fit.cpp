#include "dilatancy/fit/dilation_fit.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dilatancy/core/error.hpp"
#include "dilatancy/reduced/balance_model.hpp"
#include "dilatancy/reduced/cubic.hpp"

namespace dilatancy::fit {

namespace {

/// The model at one γ with C1 = C2 = 1. Everything else follows by scaling (SPEC §4): a ∝ C1,
/// b ∝ C2, so U_c = (27a²/(4b³))^{1/5} ∝ C1^{2/5} C2^{−3/5} and δ_c = sqrt(bU_c³/3) ∝
/// C1^{3/5} C2^{−2/5}, and δ+ = δ_c · t₊(U/U_c) with t₊ the universal curve
/// (reduced::universal_roots). So an evaluation of χ² costs two exponentials and one universal
/// root per point: F(x), a and b are computed once per fit, not once per evaluation.
struct UnitState {
  double U_c = 0.0, delta_c = 0.0;
};

/// The points grouped by γ, with the model's unit state at each γ.
struct GammaGroups {
  std::vector<double> gamma;       // distinct values
  std::vector<std::size_t> index;  // per point: its γ in `gamma`
  std::vector<UnitState> unit;     // per γ
};

/// NumericalError (F ≤ 0 at a γ) from evaluate_gamma.
GammaGroups group_by_gamma(std::span<const DilationPoint> points, reduced::ModelParameters model) {
  GammaGroups g;
  for (const DilationPoint& p : points) {
    const auto it = std::find(g.gamma.begin(), g.gamma.end(), p.gamma);
    g.index.push_back(static_cast<std::size_t>(it - g.gamma.begin()));
    if (it == g.gamma.end()) g.gamma.push_back(p.gamma);
  }
  model.C1 = model.C2 = 1.0;
  for (const double gamma : g.gamma) {
    const reduced::GammaState s = reduced::evaluate_gamma(model, gamma);
    g.unit.push_back({s.U_c, s.delta_c});
  }
  return g;
}

/// χ² at ln C1 = y0, ln C2 = y1.
double chi2_scaled(std::span<const DilationPoint> points, const GammaGroups& groups, double y0,
                   double y1) {
  const double U_scale = std::exp(0.4 * y0 - 0.6 * y1);
  const double delta_scale = std::exp(0.6 * y0 - 0.4 * y1);
  double chi2 = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const UnitState& unit = groups.unit[groups.index[i]];
    const reduced::CubicRoots t = reduced::universal_roots(points[i].U / (unit.U_c * U_scale));
    const double d = t.count == 3 ? t.values[2] * unit.delta_c * delta_scale : 0.0;
    const double r = (d - points[i].delta) / points[i].error;
    chi2 += r * r;
  }
  return chi2;
}

/// χ² as a function of (ln C1, ln C2).
Objective log_objective(std::span<const DilationPoint> points, const GammaGroups& groups) {
  return [points, &groups](std::span<const double> y) {
    return chi2_scaled(points, groups, y[0], y[1]);
  };
}

Box log_box(const DilationFitOptions& o) {
  if (!(o.C_min > 0.0) || !(o.C_min < o.C_max))
    throw core::ConfigError("--C-min = " + std::to_string(o.C_min) + ", --C-max = " +
                            std::to_string(o.C_max) + ": expected 0 < C_min < C_max");
  const double lo = std::log(o.C_min), hi = std::log(o.C_max);
  return {{lo, lo}, {hi, hi}};
}

void check_points(std::span<const DilationPoint> points) {
  if (points.size() < 2)
    throw std::invalid_argument("fit of C1, C2: " + std::to_string(points.size()) +
                                " points above the threshold; at least 2 are needed");
}

void finish(DilationFit& fit, const MinimizerResult& r) {
  fit.C1 = std::exp(r.x[0]);
  fit.C2 = std::exp(r.x[1]);
  fit.chi2 = r.objective;
  fit.on_bound = on_bounds(r.x, fit.box);
}

}  // namespace

double model_delta_plus(const reduced::ModelParameters& model, double U, double gamma) {
  return reduced::evaluate_point(reduced::evaluate_gamma(model, gamma), U).delta_plus;
}

std::vector<PointAtJump> points_at_jump(std::span<const DilationPoint> points,
                                        const reduced::ModelParameters& model, double tolerance) {
  std::vector<PointAtJump> out;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const reduced::GammaState g = reduced::evaluate_gamma(model, points[i].gamma);
    if (std::abs(points[i].U / g.U_c - 1.0) <= tolerance) out.push_back({i, g.U_c, g.delta_c});
  }
  return out;
}

double dilation_chi2(std::span<const DilationPoint> points, const reduced::ModelParameters& model) {
  double chi2 = 0.0;
  for (const DilationPoint& p : points) {
    const double r = (model_delta_plus(model, p.U, p.gamma) - p.delta) / p.error;
    chi2 += r * r;
  }
  return chi2;
}

AlgebraicStart algebraic_start(std::span<const DilationPoint> points,
                               const reduced::ModelParameters& model,
                               const DilationFitOptions& options) {
  // Rows of δ² = C2 (B U³) − C1 (A U²/δ), each divided by the error of δ², 2 δ s.
  double s11 = 0, s12 = 0, s22 = 0, r1 = 0, r2 = 0;
  std::vector<double> x1, x2, y;
  for (const DilationPoint& p : points) {
    const reduced::GammaState g = reduced::evaluate_gamma(model, p.gamma);
    const double A = g.a / (model.C1), B = g.b / (model.C2);  // a and b per unit C
    const double w = 1.0 / (2.0 * p.delta * p.error);
    x1.push_back(-A * p.U * p.U / p.delta * w);
    x2.push_back(B * p.U * p.U * p.U * w);
    y.push_back(p.delta * p.delta * w);
  }
  for (std::size_t i = 0; i < y.size(); ++i) {
    s11 += x1[i] * x1[i];
    s12 += x1[i] * x2[i];
    s22 += x2[i] * x2[i];
    r1 += x1[i] * y[i];
    r2 += x2[i] * y[i];
  }
  AlgebraicStart s;
  const double det = s11 * s22 - s12 * s12;
  s.raw_C1 = det != 0.0 ? (r1 * s22 - r2 * s12) / det : 0.0;
  s.raw_C2 = det != 0.0 ? (s11 * r2 - s12 * r1) / det : 0.0;
  s.C1 = s.raw_C1;
  s.C2 = s.raw_C2;
  if (!(s.C2 > 0.0) || !(s.C1 > 0.0)) {
    // No positive solution (e.g. no curvature near U_c in the data): keep the large-U
    // balance δ² = C2 B U³ alone, with C1 at its lower bound.
    s.clamped = true;
    s.C1 = options.C_min;
    s.C2 = s22 > 0.0 ? (r2 - s.C1 * s12) / s22 : 1.0;
    if (!(s.C2 > 0.0)) s.C2 = 1.0;
  }
  const double C1 = std::clamp(s.C1, options.C_min, options.C_max);
  const double C2 = std::clamp(s.C2, options.C_min, options.C_max);
  s.clamped = s.clamped || C1 != s.C1 || C2 != s.C2;
  s.C1 = C1;
  s.C2 = C2;
  return s;
}

DilationFit fit_dilation(std::span<const DilationPoint> points,
                         const reduced::ModelParameters& model, const DilationFitOptions& options) {
  check_points(points);
  // F ≤ 0 at a point's γ is a property of the fitted F, not of C1 and C2: NumericalError here.
  const GammaGroups groups = group_by_gamma(points, model);
  DilationFit fit;
  fit.n_points = points.size();
  fit.box = log_box(options);
  fit.start = algebraic_start(points, model, options);
  const Objective f = log_objective(points, groups);
  const std::vector<double> y0{std::log(fit.start.C1), std::log(fit.start.C2)};
  fit.start_chi2 = f(y0);
  const MinimizerResult global = minimize_global(f, fit.box, y0, options.minimizer);
  fit.stages.push_back(global.report);
  const std::vector<double>& from = global.objective <= fit.start_chi2 ? global.x : y0;
  const MinimizerResult local = minimize_local(f, fit.box, from, options.minimizer);
  fit.stages.push_back(local.report);
  finish(fit, local);
  return fit;
}

DilationFit refit_dilation(const DilationFit& from, std::span<const DilationPoint> points,
                           const reduced::ModelParameters& model,
                           const DilationFitOptions& options) {
  check_points(points);
  const GammaGroups groups = group_by_gamma(points, model);
  DilationFit fit;
  fit.n_points = points.size();
  fit.box = from.box;
  fit.start = from.start;
  const std::vector<double> y0{std::log(from.C1), std::log(from.C2)};
  // A resample moves ln C by a fraction of its interval: start with a trust region of 0.3
  // (a factor 1.35), not a tenth of the ±18 box.
  const std::vector<double> step{0.3, 0.3};
  MinimizerOptions mo = options.minimizer;  // a draw needs no more than 1e-7 relative
  mo.xtol_rel = std::max(mo.xtol_rel, 1e-7);
  mo.ftol_rel = std::max(mo.ftol_rel, 1e-10);
  const MinimizerResult local =
      minimize_local(log_objective(points, groups), fit.box, y0, mo, "bootstrap", step);
  fit.stages.push_back(local.report);
  finish(fit, local);
  return fit;
}

}  // namespace dilatancy::fit
