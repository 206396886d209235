#include "dilatancy/fit/theory_fit.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <stdexcept>
#include <utility>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/fields.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/fit/bootstrap.hpp"

namespace dilatancy::fit {

namespace {

using core::format_double;

/// The paper's F(x) (its Eq. 14) and how it states each constant.
struct PaperValue {
  std::string_view name;
  double value;
  std::string_view note;
};
constexpr PaperValue kPaperF[] = {
    {"c0", 0.035, "0.035 (Eq. 14)"},
    {"c1", 2.781, "2.781 (Eq. 14)"},
    {"alpha", kTheoryAlpha, "2/3 (theory: delta independent of sigma for thick layers)"},
    {"c2", 1.942, "1.942 (Eq. 14: - 1.942 x^(5/9); SPEC 4: the sign may be a typo)"},
    {"beta", 5.0 / 9.0, "5/9, the rational nearest its fitted 0.55 +- 0.03"},
};

std::size_t distinct(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return static_cast<std::size_t>(std::unique(v.begin(), v.end()) - v.begin());
}

MinimizerOptions minimizer_options(const FitOptions& o) {
  MinimizerOptions m;
  m.global = parse_global_algorithm(o.global_algorithm, "--global-algorithm");
  m.global_evaluations = o.global_evaluations;
  m.local_evaluations = o.local_evaluations;
  m.seed = static_cast<std::uint64_t>(o.seed);
  return m;
}

std::vector<ScalingPoint> scaling_points(const FitReport& r, std::span<const std::size_t> runs) {
  std::vector<ScalingPoint> out;
  for (const std::size_t i : runs)
    if (r.used_for_F[i]) out.push_back({r.points[i].x, r.points[i].F, r.F_error[i]});
  return out;
}

std::vector<DilationPoint> dilation_points(const FitReport& r, std::span<const std::size_t> runs) {
  std::vector<DilationPoint> out;
  for (const std::size_t i : runs)
    if (r.used_for_delta[i])
      out.push_back({r.points[i].U, r.points[i].gamma, r.points[i].mean_delta, r.delta_error[i]});
  return out;
}

/// The mean measured φ of the runs in the C1, C2 fit (those with a φ); 0 when none has one.
double measured_phi(const FitReport& r, std::span<const std::size_t> runs) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const std::size_t i : runs)
    if (r.used_for_delta[i] && std::isfinite(r.points[i].phi) && r.points[i].phi > 0.0) {
      sum += r.points[i].phi;
      ++n;
    }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

std::vector<double> xs(std::span<const ScalingPoint> p) {
  std::vector<double> v;
  for (const ScalingPoint& s : p) v.push_back(s.x);
  return v;
}

/// The runs of each condition (U, γ'): the bootstrap's groups (bootstrap.hpp).
std::vector<std::vector<std::size_t>> condition_groups(const FitReport& r) {
  std::map<std::pair<double, double>, std::vector<std::size_t>> by_condition;
  for (std::size_t i = 0; i < r.points.size(); ++i)
    if (r.used_for_F[i] || r.used_for_delta[i])
      by_condition[{r.points[i].gamma, r.points[i].U}].push_back(i);
  std::vector<std::vector<std::size_t>> groups;
  for (auto& [condition, runs] : by_condition) groups.push_back(std::move(runs));
  return groups;
}

void fill_statistics(FitResult& f, std::size_t k) {
  f.n_fitted_parameters = k;
  const std::size_t dof = f.n_points > k ? f.n_points - k : 0;
  f.chi2_per_dof = dof > 0 ? f.chi2 / static_cast<double>(dof) : 0.0;
  f.aic = akaike(f.chi2, k);
  f.bic = bayes(f.chi2, k, f.n_points);
}

FitResult scaling_result(const ScalingFit& fit) {
  const ScalingModelSpec& s = spec(fit.model);
  FitResult f;
  f.name = s.name;
  f.formula = s.formula;
  f.fitted = true;
  f.n_points = fit.n_points;
  f.chi2 = fit.chi2;
  f.stages = fit.stages;
  const bool paper_form = fit.model == ScalingModel::three_term_alpha_fixed ||
                          fit.model == ScalingModel::three_term;
  for (std::size_t i = 0; i < s.parameters.size(); ++i) {
    ParameterResult p;
    p.name = s.parameters[i];
    p.value = fit.parameters[i];
    p.lower_bound = fit.box.lower[i];
    p.upper_bound = fit.box.upper[i];
    p.on_bound = fit.on_bound[i];
    if (paper_form)
      for (const PaperValue& pv : kPaperF)
        if (pv.name == p.name) {
          p.paper = pv.value;
          p.paper_note = pv.note;
        }
    f.parameters.push_back(std::move(p));
  }
  fill_statistics(f, s.parameters.size());
  return f;
}

/// U_c = K σ γ F^{3/5} with K = (27 C1² φ² / (4 C2³))^{1/5} (SPEC §4): the slope of the
/// paper's Fig. 7 (U_c / F^{3/5} against γ).
double uc_prefactor(double C1, double C2, double phi) {
  return std::pow(27.0 * C1 * C1 * phi * phi / (4.0 * C2 * C2 * C2), 0.2);
}

std::vector<double> dilation_values(double C1, double C2, double phi) {
  return {C1, C2, C1 * phi, uc_prefactor(C1, C2, phi)};
}

FitResult dilation_result(const DilationFit& fit, double phi, const std::string& F_model) {
  FitResult f;
  f.name = "dilation";
  f.formula = "delta+(U, gamma; C1, C2, phi, F = " + F_model +
              ") of delta^3 - b U^3 delta + a U^2 = 0, 0 below U_c";
  f.fitted = true;
  f.n_points = fit.n_points;
  f.chi2 = fit.chi2;
  f.stages = fit.stages;
  const std::vector<double> v = dilation_values(fit.C1, fit.C2, phi);
  const char* names[] = {"C1", "C2", "C1_phi", "K"};
  for (std::size_t i = 0; i < v.size(); ++i) {
    ParameterResult p;
    p.name = names[i];
    p.value = v[i];
    p.derived = i >= 2;
    if (!p.derived) {
      p.lower_bound = std::exp(fit.box.lower[i]);
      p.upper_bound = std::exp(fit.box.upper[i]);
      p.on_bound = fit.on_bound[i];
      p.paper = 1.0;
      p.paper_note = "1: 'O(1)'; the paper's Eq. 16 sets C1 = C2 = 1";
    }
    f.parameters.push_back(std::move(p));
  }
  f.parameters[3].paper = uc_prefactor(1.0, 1.0, phi);
  f.parameters[3].paper_note = "(27 phi^2/4)^(1/5) (Eq. 16, C1 = C2 = 1) at this phi";
  fill_statistics(f, 2);
  return f;
}

/// Intervals and correlations from the accepted draws.
void summarize_draws(FitResult& f, std::vector<std::string>& warnings) {
  const std::size_t k = f.parameters.size();
  if (f.accepted_draws < 2) {
    for (ParameterResult& p : f.parameters)
      p.spread = {0.0, p.value, p.value, p.value, p.value};
    f.correlation.assign(k * k, 0.0);
    for (std::size_t a = 0; a < k; ++a) f.correlation[a * k + a] = 1.0;
    warnings.push_back(f.name + ": fewer than 2 bootstrap draws could be refitted; its intervals "
                                "are the point value and say nothing");
    return;
  }
  for (std::size_t a = 0; a < k; ++a) {
    std::vector<double> column;
    for (std::size_t d = 0; d < f.accepted_draws; ++d) column.push_back(f.draws[d * k + a]);
    f.parameters[a].spread = spread(column);
  }
  f.correlation = correlation_matrix(f.draws, k);
}

bool same(double a, double b) { return std::fabs(a - b) <= 1e-12 * std::max(std::fabs(a), std::fabs(b)); }

/// The table's points of the chosen law, their errors and which fit each enters.
void select_points(const CollectedTable& table, const FitOptions& o, FitReport& r) {
  std::set<std::string> laws;
  for (const CollectedPoint& p : table.points) laws.insert(p.law);
  if (table.points.empty())
    throw core::ConfigError(r.table_file + ": the table has no points (no runs were collected)");
  if (o.law.empty() && laws.size() > 1) {
    std::string list;
    for (const std::string& l : laws) list += (list.empty() ? "" : ", ") + l;
    throw core::ConfigError(r.table_file + " holds runs of several contact laws (" + list +
                            "): choose one with --law");
  }
  r.law = o.law.empty() ? *laws.begin() : o.law;
  if (!laws.contains(r.law))
    throw core::ConfigError("--law = " + r.law + ": " + r.table_file + " has no runs of that law");
  for (const CollectedPoint& p : table.points)
    if (p.law == r.law) r.points.push_back(p);
  for (const UcEstimate& u : table.uc)
    if (u.law == r.law || u.law.empty()) r.uc.push_back(u);
  r.sigma = r.points.front().sigma;
  r.g = r.points.front().g;
  for (const CollectedPoint& p : r.points)
    if (!same(p.sigma, r.sigma) || !same(p.g, r.g))
      throw core::ConfigError(r.table_file + ": runs with different sigma or g (" + p.file +
                              " has sigma = " + format_double(p.sigma) + ", g = " +
                              format_double(p.g) + "; " + r.points.front().file + " has " +
                              format_double(r.sigma) + ", " + format_double(r.g) +
                              "): the theory's x = sqrt(g/sigma)/gamma needs one of each");
  std::size_t no_F = 0, no_delta = 0;
  for (const CollectedPoint& p : r.points) {
    const bool F_ok = std::isfinite(p.F) && p.F > 0.0 && std::isfinite(p.x) && p.x > 0.0;
    const double f_error = std::isfinite(p.f_mean_error) ? std::fabs(p.f_mean_error) / p.gamma : 0.0;
    r.F_error.push_back(F_ok ? std::max(f_error, o.F_error_floor * p.F) : 0.0);
    r.used_for_F.push_back(F_ok ? 1 : 0);
    no_F += F_ok ? 0 : 1;
    const bool delta_finite = std::isfinite(p.mean_delta) && p.U > 0.0 && p.gamma > 0.0;
    const bool delta_ok = delta_finite && p.mean_delta >= o.delta_threshold && p.mean_delta > 0.0;
    const double d_error = std::isfinite(p.mean_delta_error) ? std::fabs(p.mean_delta_error) : 0.0;
    r.delta_error.push_back(delta_finite ? std::max(d_error, o.delta_error_floor * std::fabs(p.mean_delta))
                                         : 0.0);
    r.used_for_delta.push_back(delta_ok ? 1 : 0);
    no_delta += delta_finite ? 0 : 1;
  }
  if (no_F > 0)
    r.warnings.push_back(std::to_string(no_F) + " run(s) without a finite F > 0 are left out of "
                                                "the F(x) fits");
  if (no_delta > 0)
    r.warnings.push_back(std::to_string(no_delta) + " run(s) without a finite <delta> are left "
                                                    "out of the C1, C2 fit");
}

}  // namespace

bool FitResult::any_on_bound() const {
  return std::any_of(parameters.begin(), parameters.end(),
                     [](const ParameterResult& p) { return p.on_bound != 0; });
}

void validate(const FitOptions& o) {
  if (!(o.exponent_min > 0.0) || !(o.exponent_min < o.exponent_max))
    throw core::ConfigError("--exponent-min = " + format_double(o.exponent_min) +
                            ", --exponent-max = " + format_double(o.exponent_max) +
                            ": expected 0 < exponent_min < exponent_max");
  if (!(o.C_min < o.C_max))
    throw core::ConfigError("--C-min = " + format_double(o.C_min) + ", --C-max = " +
                            format_double(o.C_max) + ": expected C_min < C_max");
  const std::vector<ScalingModel> models = selected_models(o.models);
  const bool named = std::any_of(kScalingModels.begin(), kScalingModels.end(),
                                 [&o](ScalingModel m) { return spec(m).name == o.F_model; });
  if (o.F_model != "best_aic" && !named)
    throw core::ConfigError("--F-model = '" + o.F_model +
                            "': expected best_aic, three_term_alpha_fixed, three_term, "
                            "pure_power or two_power");
  if (o.F_model != "best_aic" &&
      std::find(models.begin(), models.end(), parse_scaling_model(o.F_model, "--F-model")) ==
          models.end())
    throw core::ConfigError("--F-model = " + o.F_model + ": not among --models = " + o.models);
  (void)parse_global_algorithm(o.global_algorithm, "--global-algorithm");
  (void)parse_bootstrap_mode(o.bootstrap_mode, "--bootstrap-mode");
  if (!o.law.empty() && o.law != "hooke" && o.law != "hertz")
    throw core::ConfigError("--law = " + o.law + ": expected hooke or hertz");
}

std::vector<ScalingModel> selected_models(const std::string& models) {
  if (models == "all") return {kScalingModels.begin(), kScalingModels.end()};
  std::set<ScalingModel> chosen;
  std::size_t start = 0;
  while (start <= models.size()) {
    const std::size_t comma = std::min(models.find(',', start), models.size());
    chosen.insert(parse_scaling_model(models.substr(start, comma - start), "--models"));
    start = comma + 1;
  }
  std::vector<ScalingModel> out;
  for (const ScalingModel m : kScalingModels)
    if (chosen.contains(m)) out.push_back(m);
  return out;
}

std::string options_text(FitOptions options) {
  std::string text;
  for (const core::FieldRef& f : core::fields_of(options)) {
    if (!text.empty()) text += ' ';
    text.append(f.key).append("=").append(core::field_value_text(f));
  }
  return text;
}

namespace {

FitResult not_fitted(const ScalingModelSpec& s, std::string why) {
  FitResult f;
  f.name = s.name;
  f.formula = s.formula;
  f.skipped_because = std::move(why);
  return f;
}

/// Every selected F(x) model that the runs can determine; the others reported as not fitted.
std::vector<std::optional<ScalingFit>> fit_F_models(FitReport& r,
                                                    std::span<const ScalingPoint> F_points,
                                                    const ScalingFitOptions& so) {
  const std::size_t distinct_x = distinct(xs(F_points));
  const std::vector<ScalingModel> selected = selected_models(r.options.models);
  std::vector<std::optional<ScalingFit>> fits;
  for (const ScalingModel m : kScalingModels) {
    const ScalingModelSpec& s = spec(m);
    const std::size_t k = s.parameters.size();
    std::string why;
    if (std::find(selected.begin(), selected.end(), m) == selected.end()) {
      why = "not among --models";
    } else if (distinct_x < k || F_points.size() <= k) {
      why = std::to_string(k) + " parameters but " + std::to_string(F_points.size()) +
            " usable runs at " + std::to_string(distinct_x) + " distinct gamma (need more than " +
            std::to_string(k) + " runs at " + std::to_string(k) + " or more distinct gamma)";
      r.warnings.push_back(std::string(s.name) + " not fitted: " + why);
    }
    if (!why.empty()) {
      r.scaling.push_back(not_fitted(s, why));
      r.scaling_functions.emplace_back();
      fits.emplace_back();
      continue;
    }
    const ScalingFit fit = fit_scaling(m, F_points, so);
    r.scaling.push_back(scaling_result(fit));
    r.scaling_functions.push_back(to_scaling_function(m, fit.parameters));
    fits.emplace_back(fit);
  }
  return fits;
}

/// The F(x) used with C1, C2: --F-model, or the fitted model with the lowest AIC.
std::size_t choose_F(const FitReport& r, const std::vector<std::optional<ScalingFit>>& fits,
                     std::size_t n_points) {
  if (r.options.F_model != "best_aic") {
    const auto chosen = static_cast<std::size_t>(parse_scaling_model(r.options.F_model, "--F-model"));
    if (!fits[chosen])
      throw core::ConfigError("--F-model = " + r.options.F_model + ": it could not be fitted (" +
                              r.scaling[chosen].skipped_because + ")");
    return chosen;
  }
  std::optional<std::size_t> best;
  for (std::size_t i = 0; i < fits.size(); ++i)
    if (fits[i] && (!best || r.scaling[i].aic < r.scaling[*best].aic)) best = i;
  if (!best)
    throw core::ConfigError(r.table_file + ": no F(x) model can be fitted: " +
                            std::to_string(n_points) + " usable runs (the smallest model, "
                            "pure_power, needs 3 runs at 2 distinct gamma)");
  return *best;
}

/// φ of the model: --phi, or the measured mean of the runs in the C1, C2 fit.
void choose_phi(FitReport& r, std::span<const std::size_t> all) {
  const double measured = measured_phi(r, all);
  if (r.options.phi) {
    r.phi = *r.options.phi;
    r.phi_source = "given (--phi)";
  } else if (measured > 0.0) {
    r.phi = std::min(measured, 1.0);
    r.phi_source = "measured: mean dilated-layer phi of the runs in the C1, C2 fit";
  } else {
    r.phi = 0.8;
    r.phi_source = "default 0.8 (no run in the C1, C2 fit has a measured phi)";
    r.warnings.push_back("no run in the C1, C2 fit has a measured phi: phi = 0.8 (pass --phi)");
  }
}

/// One warning per condition (γ', U) whose runs sit at the fitted model's jump (points_at_jump):
/// the seeds of one condition sit at the same step. Grouped as condition_groups groups runs.
void warn_of_runs_at_jump(FitReport& r, std::span<const DilationPoint> points) {
  std::map<std::pair<double, double>, std::vector<PointAtJump>> by_condition;
  for (const PointAtJump& j : points_at_jump(points, r.reduced_model))
    by_condition[{points[j.index].gamma, points[j.index].U}].push_back(j);
  for (const auto& [condition, runs] : by_condition) {
    std::string deltas;
    for (const PointAtJump& j : runs) deltas += (deltas.empty() ? "" : ", ") + format_double(points[j.index].delta);
    const PointAtJump& j = runs.front();
    r.warnings.push_back("C1, C2: the fitted U_c(gamma' = " + format_double(condition.first) + ") = " +
                         format_double(j.U_c) + " is at the " +
                         (runs.size() == 1 ? "run" : std::to_string(runs.size()) + " runs") + " at U = " +
                         format_double(condition.second) + " (<delta> = " + deltas +
                         "): chi2 jumps there (delta+ falls from delta_c = " + format_double(j.delta_c) +
                         " to 0 below U_c), so the optimum is pinned to that step, not a minimum, and C1, C2 "
                         "move with those runs");
  }
}

/// C1, C2 on all runs above the threshold; false (with the reason) when they cannot be fitted.
bool fit_constants(FitReport& r, std::span<const std::size_t> all, const DilationFitOptions& dopt) {
  const std::vector<DilationPoint> points = dilation_points(r, all);
  r.dilation.name = "dilation";
  if (points.size() < 3) {
    r.dilation.skipped_because = std::to_string(points.size()) + " runs with <delta> >= " +
                                 format_double(r.options.delta_threshold) +
                                 " (need 3 for C1 and C2)";
  } else {
    try {
      r.dilation_fit = fit_dilation(points, r.reduced_model, dopt);
    } catch (const core::NumericalError& e) {  // the chosen F(x) ≤ 0 at a γ' of the runs
      r.dilation.skipped_because = std::string(e.what()) + " (F model " + r.F_model +
                                   "; choose another with --F-model)";
    }
  }
  if (!r.dilation.skipped_because.empty()) {
    r.warnings.push_back("C1, C2 not fitted: " + r.dilation.skipped_because);
    return false;
  }
  r.dilation = dilation_result(r.dilation_fit, r.phi, r.F_model);
  r.reduced_model.C1 = r.dilation_fit.C1;
  r.reduced_model.C2 = r.dilation_fit.C2;
  warn_of_runs_at_jump(r, points);
  if (r.dilation_fit.start.clamped)
    r.warnings.push_back("the algebraic start of C1, C2 had no positive solution inside the "
                         "bounds and was clamped; the NLopt stages started from it anyway");
  return true;
}

/// The bootstrap over runs: each draw redoes every fit (F models, then C1, C2 with that draw's
/// F and φ), from the full-data optimum. A refit that cannot be done is counted, not kept.
void bootstrap(FitReport& r, const std::vector<std::optional<ScalingFit>>& fits,
               std::size_t chosen, bool with_constants, const ScalingFitOptions& so,
               const DilationFitOptions& dopt) {
  const std::vector<std::vector<std::size_t>> groups = condition_groups(r);
  const BootstrapMode mode = parse_bootstrap_mode(r.options.bootstrap_mode, "--bootstrap-mode");
  std::mt19937_64 rng(static_cast<std::uint64_t>(r.options.seed));
  r.draws = static_cast<std::size_t>(r.options.bootstrap);
  for (std::size_t d = 0; d < r.draws; ++d) {
    const std::vector<std::size_t> runs = resample(groups, mode, rng);
    const std::vector<ScalingPoint> Fp = scaling_points(r, runs);
    const std::size_t dx = distinct(xs(Fp));
    std::optional<ScalingFit> chosen_draw;
    for (std::size_t m = 0; m < fits.size(); ++m) {
      if (!fits[m]) continue;
      FitResult& f = r.scaling[m];
      const std::size_t k = fits[m]->parameters.size();
      if (dx < k || Fp.size() <= k) {
        ++f.skipped_draws;
        continue;
      }
      const ScalingFit refit = refit_scaling(*fits[m], Fp, so);
      f.draws.insert(f.draws.end(), refit.parameters.begin(), refit.parameters.end());
      ++f.accepted_draws;
      if (m == chosen) chosen_draw = refit;
    }
    if (!with_constants) continue;
    const std::vector<DilationPoint> Dp = dilation_points(r, runs);
    if (!chosen_draw || Dp.size() < 3) {
      ++r.dilation.skipped_draws;
      continue;
    }
    reduced::ModelParameters model = r.reduced_model;
    model.F = to_scaling_function(chosen_draw->model, chosen_draw->parameters);
    if (!r.options.phi) {
      const double phi = measured_phi(r, runs);
      if (phi > 0.0) model.phi = std::min(phi, 1.0);
    }
    try {
      const DilationFit refit = refit_dilation(r.dilation_fit, Dp, model, dopt);
      const std::vector<double> v = dilation_values(refit.C1, refit.C2, model.phi);
      r.dilation.draws.insert(r.dilation.draws.end(), v.begin(), v.end());
      ++r.dilation.accepted_draws;
    } catch (const core::NumericalError&) {
      ++r.dilation.failed_draws;  // this draw's F(x) ≤ 0 at a γ' of the fit
    }
  }
}

/// Warnings a reader must see: few accepted draws, optima on bounds, NLopt stages that failed.
void note_problems(FitReport& r, const FitResult& f) {
  if (!f.fitted) return;
  if (f.failed_draws + f.skipped_draws > r.draws / 10)
    r.warnings.push_back(f.name + ": only " + std::to_string(f.accepted_draws) + " of " +
                         std::to_string(r.draws) + " bootstrap draws refitted (" +
                         std::to_string(f.skipped_draws) + " with too few distinct points, " +
                         std::to_string(f.failed_draws) +
                         " failed): the intervals are conditional on the accepted ones");
  if (f.any_on_bound())
    r.warnings.push_back(f.name + ": the optimum lies on a bound (see on_bound); widen the "
                                  "bounds or read the parameter as a limit");
  for (const StageReport& s : f.stages)
    if (s.stage == "global" ? !s.succeeded() : !s.converged())
      r.warnings.push_back(f.name + ": NLopt " + s.stage + " stage ended with " + s.result_text +
                           " (" + s.stop_reason + ")");
}

}  // namespace

FitReport fit_theory(const CollectedTable& table, const FitOptions& options,
                     const std::string& table_file) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(options);
  FitReport r;
  r.table_file = table_file.empty() ? std::string("the table") : table_file;
  r.options = options;
  r.options_text = options_text(options);
  select_points(table, options, r);
  std::vector<std::size_t> all(r.points.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;

  ScalingFitOptions so;
  so.exponent_min = options.exponent_min;
  so.exponent_max = options.exponent_max;
  so.coefficient_max = options.coefficient_max;
  so.minimizer = minimizer_options(options);
  const std::vector<ScalingPoint> F_points = scaling_points(r, all);
  const std::vector<std::optional<ScalingFit>> fits = fit_F_models(r, F_points, so);
  const std::size_t chosen = choose_F(r, fits, F_points.size());
  r.F_model = r.scaling[chosen].name;

  r.reduced_model.sigma = r.sigma;
  r.reduced_model.g = r.g;
  r.reduced_model.F = r.scaling_functions[chosen];
  choose_phi(r, all);
  r.reduced_model.phi = r.phi;
  DilationFitOptions dopt;
  dopt.C_min = options.C_min;
  dopt.C_max = options.C_max;
  dopt.minimizer = minimizer_options(options);
  const bool with_constants = fit_constants(r, all, dopt);

  bootstrap(r, fits, chosen, with_constants, so, dopt);
  for (FitResult& f : r.scaling)
    if (f.fitted) summarize_draws(f, r.warnings);
  if (with_constants) summarize_draws(r.dilation, r.warnings);
  for (const FitResult& f : r.scaling) note_problems(r, f);
  note_problems(r, r.dilation);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace dilatancy::fit
