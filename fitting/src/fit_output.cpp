#include "dilatancy/fit/fit_output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/fields.hpp"
#include "dilatancy/io/atomic_output.hpp"
#include "dilatancy/io/h5_file.hpp"
#include "dilatancy/reduced/balance_model.hpp"
#include "dilatancy/reduced/grid.hpp"

namespace dilatancy::fit {

namespace {

using io::H5Group;

constexpr std::int64_t kCurvePoints = 200;

template <class T, class Member>
std::vector<T> column(const std::vector<CollectedPoint>& points, Member member) {
  std::vector<T> v;
  for (const CollectedPoint& p : points) v.push_back(static_cast<T>(p.*member));
  return v;
}

std::vector<double> sorted_distinct(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

/// Log-spaced values over [lo/1.5, hi·1.5]: the data's range with a margin.
std::vector<double> widened(double lo, double hi) {
  if (!(lo < hi)) hi = lo * 2.0;
  return reduced::log_spaced(lo / 1.5, hi * 1.5, kCurvePoints);
}

const FitResult* best_scaling(const FitReport& r, double FitResult::*criterion) {
  const FitResult* best = nullptr;
  for (const FitResult& f : r.scaling)
    if (f.fitted && (best == nullptr || f.*criterion < best->*criterion)) best = &f;
  return best;
}

void write_stage(const H5Group& parent, const StageReport& s) {
  const H5Group g = parent.create_group(s.stage);
  g.attribute("algorithm", s.algorithm);
  g.attribute("algorithm_id", s.algorithm_id);
  g.attribute("evaluations", s.evaluations);
  g.attribute("result_code", std::int64_t{s.result_code});
  g.attribute("result_text", s.result_text);
  g.attribute("stop_reason", s.stop_reason);
  g.attribute("objective", s.objective);
}

void write_fit(const H5Group& fits, const FitResult& f, const FitReport& r) {
  const H5Group g = fits.create_group(f.name);
  g.attribute("fitted", std::int64_t{f.fitted ? 1 : 0});
  g.attribute("formula", f.formula);
  if (!f.fitted) {
    g.attribute("skipped_because", f.skipped_because);
    return;
  }
  g.attribute("n_points", static_cast<std::int64_t>(f.n_points));
  g.attribute("n_parameters", static_cast<std::int64_t>(f.n_fitted_parameters));
  g.attribute("chi2", f.chi2);
  g.attribute("chi2_per_dof", f.chi2_per_dof);
  g.attribute("aic", f.aic);
  g.attribute("bic", f.bic);
  if (f.name != "dilation") {
    g.attribute("delta_aic", f.aic - best_scaling(r, &FitResult::aic)->aic);
    g.attribute("delta_bic", f.bic - best_scaling(r, &FitResult::bic)->bic);
  }
  g.attribute("bootstrap_draws", static_cast<std::int64_t>(r.draws));
  g.attribute("accepted_draws", static_cast<std::int64_t>(f.accepted_draws));
  g.attribute("skipped_draws", static_cast<std::int64_t>(f.skipped_draws));
  g.attribute("failed_draws", static_cast<std::int64_t>(f.failed_draws));
  g.attribute("any_on_bound", std::int64_t{f.any_on_bound() ? 1 : 0});
  std::vector<std::string> names;
  std::vector<double> value, lo, hi, sd, c68l, c68h, c95l, c95h, paper;
  std::vector<std::int64_t> on_bound;
  std::vector<std::uint8_t> derived, has_paper;
  for (const ParameterResult& p : f.parameters) {
    names.push_back(p.name);
    value.push_back(p.value);
    lo.push_back(p.lower_bound);
    hi.push_back(p.upper_bound);
    on_bound.push_back(p.on_bound);
    derived.push_back(p.derived ? 1 : 0);
    sd.push_back(p.spread.sd);
    c68l.push_back(p.spread.ci68_lo);
    c68h.push_back(p.spread.ci68_hi);
    c95l.push_back(p.spread.ci95_lo);
    c95h.push_back(p.spread.ci95_hi);
    paper.push_back(p.paper.value_or(0.0));
    has_paper.push_back(p.paper ? 1 : 0);
  }
  g.attribute("parameter_names", std::span<const std::string>(names));
  g.write("value", value, {"1", "fitted value of each parameter (order: parameter_names)"});
  g.write("lower_bound", lo, {"1", "lower bound of the fit (0 for derived parameters)"});
  g.write("upper_bound", hi, {"1", "upper bound of the fit (0 for derived parameters)"});
  g.write("on_bound", on_bound, {"1", "-1: the optimum lies on the lower bound, +1 upper, 0 inside"});
  g.write("derived", derived, {"1", "1: a function of the fitted parameters, not fitted itself"});
  g.write("sd", sd, {"1", "standard deviation of the bootstrap draws"});
  g.write("ci68_lo", c68l, {"1", "16th percentile of the bootstrap draws"});
  g.write("ci68_hi", c68h, {"1", "84th percentile of the bootstrap draws"});
  g.write("ci95_lo", c95l, {"1", "2.5th percentile of the bootstrap draws"});
  g.write("ci95_hi", c95h, {"1", "97.5th percentile of the bootstrap draws"});
  g.write("paper_value", paper, {"1", "the paper's value; 0 where has_paper_value = 0"});
  g.write("has_paper_value", has_paper, {"1", "1 where the paper gives a value"});
  const std::uint64_t k = f.parameters.size();
  g.write("correlation", f.correlation, {"1", "correlation of the parameters over the draws [k, k]"},
          {k, k});
  if (f.accepted_draws > 0)
    g.write("draws", f.draws, {"1", "every accepted bootstrap draw [draw, parameter]"},
            {static_cast<std::uint64_t>(f.accepted_draws), k});
  const H5Group nlopt = g.create_group("nlopt");
  for (const StageReport& s : f.stages) write_stage(nlopt, s);
}

void write_scaling_function(const H5Group& g, const reduced::ScalingFunction& F) {
  reduced::ScalingFunction copy = F;
  g.create_group("scaling_function").attributes(core::fields_of(copy));
}

void write_data(const H5Group& root, const FitReport& r) {
  const H5Group d = root.create_group("data");
  const auto& p = r.points;
  d.attribute("law", r.law);
  d.write("U", column<double>(p, &CollectedPoint::U), {"sigma1/time", "shear velocity U"});
  d.write("gamma", column<double>(p, &CollectedPoint::gamma), {"1/time", "contact damping gamma'"});
  d.write("seed", column<std::int64_t>(p, &CollectedPoint::seed), {"1", "run.seed"});
  d.write("mean_delta", column<double>(p, &CollectedPoint::mean_delta),
          {"sigma1", "steady-state mean dilation <delta>"});
  d.write("mean_delta_error", column<double>(p, &CollectedPoint::mean_delta_error),
          {"sigma1", "standard error of <delta> from the table"});
  d.write("delta_error", r.delta_error,
          {"sigma1", "error of <delta> used by the fit: max(mean_delta_error, floor * <delta>)"});
  d.write("f_mean", column<double>(p, &CollectedPoint::f_mean), {"1/time", "mean frequency <f>"});
  d.write("f_mean_error", column<double>(p, &CollectedPoint::f_mean_error),
          {"1/time", "|<f>(f_max) - <f>(f_max/2)| from the table"});
  d.write("F", column<double>(p, &CollectedPoint::F), {"1", "F = <f>/gamma"});
  d.write("F_error", r.F_error,
          {"1", "error of F used by the fit: max(f_mean_error/gamma, floor * F); 0 if unused"});
  d.write("x", column<double>(p, &CollectedPoint::x), {"1", "x = sqrt(g/sigma)/gamma"});
  std::vector<double> phi;
  std::vector<std::uint8_t> measured;
  for (const CollectedPoint& q : p) {
    const bool ok = std::isfinite(q.phi);
    phi.push_back(ok ? q.phi : 0.0);
    measured.push_back(ok ? 1 : 0);
  }
  d.write("phi", phi, {"1", "dilated-layer area fraction; 0 where phi_measured = 0"});
  d.write("phi_measured", measured, {"1", "1 where the run measured phi (it had profiles)"});
  d.write("used_for_F", r.used_for_F, {"1", "1: the run is one of the F(x) fits' points"});
  d.write("used_for_delta", r.used_for_delta,
          {"1", "1: the run is one of the C1, C2 fit's points (<delta> >= delta_threshold)"});
}

void write_uc(const H5Group& root, const FitReport& r) {
  std::vector<double> gamma, U_c, error, F, ratio, ratio_error;
  std::vector<std::uint8_t> bracketed;
  for (const UcEstimate& u : r.uc) {
    if (!u.estimated || !std::isfinite(u.U_c)) continue;
    const double f = r.reduced_model.F.value(std::sqrt(r.g / r.sigma) / u.gamma);
    if (!(f > 0.0)) continue;
    gamma.push_back(u.gamma);
    U_c.push_back(u.U_c);
    error.push_back(std::isfinite(u.U_c_error) ? u.U_c_error : 0.0);
    bracketed.push_back(u.bracketed ? 1 : 0);
    F.push_back(f);
    ratio.push_back(u.U_c / std::pow(f, 0.6));
    ratio_error.push_back(error.back() / std::pow(f, 0.6));
  }
  const H5Group g = root.create_group("uc");
  g.write("gamma", gamma, {"1/time", "gamma' of the U_c estimate"});
  g.write("U_c", U_c, {"sigma1/time", "U_c from the table (<delta>(U) crossing its threshold)"});
  g.write("U_c_error", error, {"sigma1/time", "its error from the table"});
  g.write("bracketed", bracketed, {"1", "1: interpolated between runs, 0: extrapolated"});
  g.write("F", F, {"1", "the chosen F(x) fit at this gamma"});
  g.write("Uc_over_F35", ratio, {"sigma1/time", "U_c / F^(3/5) (paper Fig. 7)"});
  g.write("Uc_over_F35_error", ratio_error, {"sigma1/time", "its error (from U_c's alone)"});
}

void write_curves(const H5Group& root, const FitReport& r) {
  const H5Group curves = root.create_group("curves");
  std::vector<double> x_data, U_data, gamma_data;
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    if (r.used_for_F[i]) x_data.push_back(r.points[i].x);
    U_data.push_back(r.points[i].U);
    gamma_data.push_back(r.points[i].gamma);
  }
  const H5Group Fc = curves.create_group("F");
  const std::vector<double> x =
      widened(*std::min_element(x_data.begin(), x_data.end()), *std::max_element(x_data.begin(), x_data.end()));
  Fc.write("x", x, {"1", "x grid of the curves"});
  const reduced::ScalingFunction paper;  // the defaults are the paper's Eq. 14
  std::vector<double> values;
  for (const double xi : x) values.push_back(paper.value(xi));
  Fc.write("paper", values, {"1", "the paper's F(x) = 0.035 + 2.781 x^(2/3) - 1.942 x^(5/9)"});
  for (std::size_t m = 0; m < r.scaling.size(); ++m) {
    if (!r.scaling[m].fitted) continue;
    values.clear();
    for (const double xi : x) values.push_back(r.scaling_functions[m].value(xi));
    Fc.write(r.scaling[m].name, values, {"1", "the fitted F(x) of this model"});
  }
  if (!r.dilation.fitted) return;

  const std::vector<double> gammas = sorted_distinct(gamma_data);
  const std::vector<double> U =
      widened(*std::min_element(U_data.begin(), U_data.end()), *std::max_element(U_data.begin(), U_data.end()));
  std::vector<double> delta, U_c, delta_c;
  std::vector<std::uint8_t> defined;
  for (const double gamma : gammas) {
    try {
      const reduced::GammaState g = reduced::evaluate_gamma(r.reduced_model, gamma);
      for (const double u : U) delta.push_back(reduced::evaluate_point(g, u).delta_plus);
      U_c.push_back(g.U_c);
      delta_c.push_back(g.delta_c);
      defined.push_back(1);
    } catch (const core::NumericalError&) {  // F ≤ 0 at this γ: nothing to draw
      delta.insert(delta.end(), U.size(), 0.0);
      U_c.push_back(0.0);
      delta_c.push_back(0.0);
      defined.push_back(0);
    }
  }
  const H5Group dc = curves.create_group("delta");
  dc.write("gamma", gammas, {"1/time", "the runs' gamma' values (rows)"});
  dc.write("U", U, {"sigma1/time", "U grid (columns)"});
  dc.write("delta_plus", delta, {"sigma1", "fitted model's delta+ [gamma, U]; 0 below U_c"},
           {gammas.size(), U.size()});
  dc.write("U_c", U_c, {"sigma1/time", "fitted model's U_c at each gamma'; 0 where defined = 0"});
  dc.write("delta_c", delta_c, {"sigma1", "fitted model's jump delta_c at U_c"});
  dc.write("defined", defined, {"1", "0 where the fitted F(x) <= 0 at this gamma'"});

  const std::vector<double> gamma_grid = widened(gammas.front(), gammas.back());
  std::vector<double> sqrt_b, model, paper_uc;
  std::vector<std::uint8_t> ok;
  const double K = r.dilation.parameters[3].value;
  const double K_paper = r.dilation.parameters[3].paper.value_or(0.0);
  for (const double gamma : gamma_grid) {
    double s = 0.0;
    std::uint8_t good = 0;
    try {
      s = std::sqrt(reduced::evaluate_gamma(r.reduced_model, gamma).b);
      good = 1;
    } catch (const core::NumericalError&) {
    }
    sqrt_b.push_back(s);
    ok.push_back(good);
    model.push_back(K * r.sigma * gamma);
    paper_uc.push_back(K_paper * r.sigma * gamma);
  }
  const H5Group cc = curves.create_group("collapse");
  cc.write("gamma", gamma_grid, {"1/time", "gamma grid"});
  cc.write("sqrt_b", sqrt_b, {"time^1.5/sigma1^0.5 ... [sigma1^-1/2 time^3/2]",
                              "large-U limit of <delta>/U^(3/2) = sqrt(b(gamma)) of the fit"});
  cc.write("defined", ok, {"1", "0 where the fitted F(x) <= 0"});
  const H5Group uc = curves.create_group("uc");
  uc.write("gamma", gamma_grid, {"1/time", "gamma grid"});
  uc.write("model", model, {"sigma1/time", "U_c / F^(3/5) = K sigma gamma of the fit"});
  uc.write("paper", paper_uc,
           {"sigma1/time", "U_c / F^(3/5) = (27 phi^2/4)^(1/5) sigma gamma (paper Eq. 16)"});
}

std::string num(double v) {
  if (!std::isfinite(v)) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

std::string bound_text(int b) { return b < 0 ? "**lower**" : (b > 0 ? "**upper**" : ""); }

void parameter_table(std::ostringstream& md, const FitResult& f) {
  md << "| parameter | fit | 68% interval | 95% interval | bootstrap sd | paper | on bound |\n"
     << "|---|---|---|---|---|---|---|\n";
  for (const ParameterResult& p : f.parameters) {
    md << "| " << p.name << (p.derived ? " (derived)" : "") << " | " << num(p.value) << " | ["
       << num(p.spread.ci68_lo) << ", " << num(p.spread.ci68_hi) << "] | [" << num(p.spread.ci95_lo)
       << ", " << num(p.spread.ci95_hi) << "] | " << num(p.spread.sd) << " | "
       << (p.paper_note.empty() ? "—" : p.paper_note) << " | " << bound_text(p.on_bound) << " |\n";
  }
  md << "\nCorrelations over the bootstrap draws:\n\n|   |";
  const std::size_t k = f.parameters.size();
  for (const ParameterResult& p : f.parameters) md << " " << p.name << " |";
  md << "\n|---|";
  for (std::size_t i = 0; i < k; ++i) md << "---|";
  md << "\n";
  for (std::size_t a = 0; a < k; ++a) {
    md << "| " << f.parameters[a].name << " |";
    for (std::size_t b = 0; b < k; ++b) {
      char cell[16];
      std::snprintf(cell, sizeof cell, " %.2f |", f.correlation[a * k + b]);
      md << cell;
    }
    md << "\n";
  }
  md << "\nNLopt:\n\n| stage | algorithm | evaluations | result | objective |\n|---|---|---|---|---|\n";
  for (const StageReport& s : f.stages)
    md << "| " << s.stage << " | " << s.algorithm_id << " | " << s.evaluations << " | "
       << s.result_text << ": " << s.stop_reason << " | " << num(s.objective) << " |\n";
  md << "\nBootstrap: " << f.accepted_draws << " draws refitted";
  if (f.skipped_draws + f.failed_draws > 0)
    md << " (" << f.skipped_draws << " skipped for too few distinct points, " << f.failed_draws
       << " failed)";
  md << ".\n\n";
}

}  // namespace

void write_text_file(const std::filesystem::path& file, const std::string& text) {
  io::AtomicOutput out(file);
  {
    std::ofstream stream(out.temporary(), std::ios::binary);
    stream << text;
    stream.flush();
    if (!stream) throw core::IoError(out.temporary().string() + ": cannot write (disk full?)");
  }
  out.commit();
}

void write_fit_file(const std::filesystem::path& file, const FitReport& r,
                    const FitOutputContext& context) {
  io::AtomicOutput out(file);
  {
    io::H5File h5 = io::H5File::create(out.temporary());
    {
      const H5Group root = h5.root();
      io::write_provenance(root, "dilatancy-fit", kFitSchema, context.command_line);
      root.attribute("table", r.table_file);
      root.attribute("table_created_by", context.table_created_by);
      root.attribute("table_tool_version", context.table_tool_version);
      root.attribute("sweep_dir", context.sweep_dir);
      root.attribute("law", r.law);
      root.attribute("F_model", r.F_model);
      root.attribute("phi", r.phi);
      root.attribute("phi_source", r.phi_source);
      root.attribute("bootstrap", static_cast<std::int64_t>(r.draws));
      root.attribute("seed", r.options.seed);
      root.attribute("options", r.options_text);
      root.attribute("seconds", r.seconds);
      if (!r.warnings.empty()) root.attribute("warnings", std::span<const std::string>(r.warnings));
      FitOptions options = r.options;
      root.create_group("options").attributes(core::fields_of(options));
      write_data(root, r);
      write_uc(root, r);
      const H5Group fits = root.create_group("fits");
      for (std::size_t m = 0; m < r.scaling.size(); ++m) {
        write_fit(fits, r.scaling[m], r);
        if (r.scaling[m].fitted)
          write_scaling_function(fits.open_group(r.scaling[m].name), r.scaling_functions[m]);
      }
      if (r.dilation.fitted) {
        write_fit(fits, r.dilation, r);
        const H5Group d = fits.open_group("dilation");
        d.attribute("F_model", r.F_model);
        d.attribute("phi", r.phi);
        d.attribute("phi_source", r.phi_source);
        d.attribute("delta_threshold", r.options.delta_threshold);
        d.attribute("algebraic_C1", r.dilation_fit.start.C1);
        d.attribute("algebraic_C2", r.dilation_fit.start.C2);
        d.attribute("algebraic_raw_C1", r.dilation_fit.start.raw_C1);
        d.attribute("algebraic_raw_C2", r.dilation_fit.start.raw_C2);
        d.attribute("algebraic_clamped", std::int64_t{r.dilation_fit.start.clamped ? 1 : 0});
        d.attribute("algebraic_chi2", r.dilation_fit.start_chi2);
        reduced::ModelParameters model = r.reduced_model;
        const H5Group rm = root.create_group("reduced_model");
        rm.attributes(core::fields_of(model));
        rm.attribute("F_model", r.F_model);
        rm.attribute("phi_source", r.phi_source);
      } else {
        const H5Group d = fits.create_group("dilation");
        d.attribute("fitted", std::int64_t{0});
        d.attribute("skipped_because", r.dilation.skipped_because);
      }
      write_curves(root, r);
    }
    h5.close();
  }
  out.commit();
}

std::string fit_markdown(const FitReport& r) {
  std::ostringstream md;
  std::size_t nF = 0, nD = 0;
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    nF += r.used_for_F[i];
    nD += r.used_for_delta[i];
  }
  md << "# Fits of the scaling theory to " << r.table_file << "\n\n"
     << "Law " << r.law << ": " << r.points.size() << " runs, " << nF << " in the F(x) fits, "
     << nD << " with <delta> >= " << num(r.options.delta_threshold) << " sigma1 in the C1, C2 fit. "
     << "Bootstrap: " << r.draws << " draws over runs (seed " << r.options.seed << "). "
     << "Intervals are bootstrap percentiles; 'paper' is Das, Hentschel & Procaccia (Eq. 14, 16). "
     << "Fitted in " << num(r.seconds) << " s.\n\n"
     << "Options: `" << r.options_text << "`\n\n";

  md << "## F(x) = <f>/gamma: model comparison\n\n"
     << "Weighted least squares, errors max(f_mean_error/gamma, " << num(r.options.F_error_floor)
     << " F). AIC = chi2 + 2k, BIC = chi2 + k ln n (errors taken as known).\n\n"
     << "| model | formula | k | n | chi2 | chi2/dof | AIC | dAIC | BIC | dBIC |\n"
     << "|---|---|---|---|---|---|---|---|---|---|\n";
  const FitResult* best_aic = best_scaling(r, &FitResult::aic);
  const FitResult* best_bic = best_scaling(r, &FitResult::bic);
  for (const FitResult& f : r.scaling) {
    if (!f.fitted) {
      md << "| " << f.name << " | " << f.formula << " | not fitted: " << f.skipped_because
         << " | | | | | | | |\n";
      continue;
    }
    md << "| " << f.name << (f.name == r.F_model ? " (used for C1, C2)" : "") << " | "
       << f.formula << " | " << f.n_fitted_parameters << " | " << f.n_points << " | "
       << num(f.chi2) << " | " << num(f.chi2_per_dof) << " | " << num(f.aic) << " | "
       << num(f.aic - best_aic->aic) << " | " << num(f.bic) << " | " << num(f.bic - best_bic->bic)
       << " |\n";
  }
  md << "\nThe paper: F(x) = 0.035 + 2.781 x^(2/3) - 1.942 x^(5/9), its exponent fit beta = 0.55 +- 0.03.\n\n";
  for (const FitResult& f : r.scaling) {
    if (!f.fitted) continue;
    md << "### " << f.name << ": F(x) = " << f.formula << "\n\n";
    parameter_table(md, f);
  }
  md << "## C1, C2 of the balance model\n\n";
  if (!r.dilation.fitted) {
    md << "Not fitted: " << r.dilation.skipped_because << ".\n\n";
  } else {
    md << "delta+ of delta^3 - b U^3 delta + a U^2 = 0 (0 below U_c) against <delta>, weighted by "
       << "max(error, " << num(r.options.delta_error_floor) << " <delta>), F = " << r.F_model
       << ", phi = " << num(r.phi) << " (" << r.phi_source << "). C1 and phi enter only as C1 phi. "
       << "K = (27 C1^2 phi^2 / (4 C2^3))^(1/5) is the slope of U_c/F^(3/5) against sigma gamma.\n\n"
       << "Algebraic start (linear least squares of the balance): C1 = "
       << num(r.dilation_fit.start.C1) << ", C2 = " << num(r.dilation_fit.start.C2)
       << ", chi2 there " << num(r.dilation_fit.start_chi2) << "; fit: chi2 = " << num(r.dilation.chi2)
       << ", chi2/dof = " << num(r.dilation.chi2_per_dof) << ", AIC = " << num(r.dilation.aic)
       << ", BIC = " << num(r.dilation.bic) << ".\n\n";
    parameter_table(md, r.dilation);
  }
  if (!r.warnings.empty()) {
    md << "## Warnings\n\n";
    for (const std::string& w : r.warnings) md << "- " << w << "\n";
    md << "\n";
  }
  return md.str();
}

}  // namespace dilatancy::fit
