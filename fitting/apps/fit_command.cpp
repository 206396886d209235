#include "fit_command.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/fields.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/fit/collected_table.hpp"
#include "dilatancy/fit/fit_output.hpp"
#include "dilatancy/fit/theory_fit.hpp"
#include "dilatancy/io/plot.hpp"

namespace dilatancy::fit_app {

namespace {

namespace fs = std::filesystem;

struct FitSettings {
  fs::path table, out, markdown;
  fit::FitOptions options;
  bool json = false, plot = false;
};

FitSettings load(core::CommandLine& cl) {
  FitSettings s;
  s.json = cl.take_switch("--json");
  s.plot = cl.take_switch("--plot");
  const auto out = cl.take_option("--out");
  std::vector<std::string> known{"--json", "--plot", "--out", "--help"};
  const core::FieldList fields = core::fields_of(s.options);
  cl.apply(fields);
  for (const auto& f : fields) {
    known.push_back("--" + std::string(f.key));
    known.push_back(core::flag_for_key(f.key));
  }
  const std::vector<std::string> files = cl.take_positionals();
  cl.require_all_consumed(known);
  if (files.size() != 1)
    throw core::ConfigError("fit takes one collected table; got " + std::to_string(files.size()) +
                            " (usage: dilatancy-fit fit TABLE.h5 --out FIT.h5 [options])");
  if (out && out->empty()) throw core::ConfigError("--out = '': expected a file name");
  s.table = files.front();
  s.out = out ? fs::path(*out) : s.table.parent_path() / "fit.h5";
  s.markdown = fs::path(s.out).replace_extension(".md");
  if (out) core::require_output_file(s.out, "--out");
  fit::validate(s.options);
  return s;
}

std::string num(double v) {
  if (!std::isfinite(v)) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

/// The pictures fit.py draws from FIT.h5: FIT.F.png, FIT.collapse.png, FIT.Uc.png, FIT.delta.png.
std::vector<fs::path> pictures_for(const fs::path& out) {
  std::vector<fs::path> p;
  for (const char* name : {".F.png", ".collapse.png", ".Uc.png", ".delta.png"})
    p.push_back(fs::path(out).replace_extension(name));
  return p;
}

void print_parameters(const fit::FitResult& f) {
  for (const auto& p : f.parameters)
    std::cout << "      " << p.name << " = " << num(p.value) << "  68% [" << num(p.spread.ci68_lo)
              << ", " << num(p.spread.ci68_hi) << "]  95% [" << num(p.spread.ci95_lo) << ", "
              << num(p.spread.ci95_hi) << "]"
              << (p.on_bound < 0 ? "  ON LOWER BOUND" : (p.on_bound > 0 ? "  ON UPPER BOUND" : ""))
              << (p.paper ? "   paper: " + num(*p.paper) : std::string()) << "\n";
}

void print_text(const FitSettings& s, const fit::FitReport& r, const std::vector<fs::path>& pictures) {
  std::size_t nF = 0, nD = 0;
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    nF += r.used_for_F[i];
    nD += r.used_for_delta[i];
  }
  std::cout << "dilatancy-fit fit " << s.table.string() << ": law " << r.law << ", "
            << r.points.size() << " runs (" << nF << " in F(x), " << nD << " with <delta> >= "
            << num(r.options.delta_threshold) << " in C1, C2), " << r.draws
            << " bootstrap draws, " << num(r.seconds) << " s\n";
  for (const auto& f : r.scaling) {
    if (!f.fitted) {
      std::cout << "  F(x) " << f.name << ": not fitted (" << f.skipped_because << ")\n";
      continue;
    }
    std::cout << "  F(x) " << f.name << " = " << f.formula << (f.name == r.F_model ? "  [used for C1, C2]" : "")
              << "\n      chi2 = " << num(f.chi2) << "  chi2/dof = " << num(f.chi2_per_dof)
              << "  AIC = " << num(f.aic) << "  BIC = " << num(f.bic) << "\n";
    print_parameters(f);
  }
  if (r.dilation.fitted) {
    std::cout << "  C1, C2 (F = " << r.F_model << ", phi = " << num(r.phi) << ", " << r.phi_source
              << ")\n      chi2 = " << num(r.dilation.chi2) << "  chi2/dof = "
              << num(r.dilation.chi2_per_dof) << "  (algebraic start C1 = "
              << num(r.dilation_fit.start.C1) << ", C2 = " << num(r.dilation_fit.start.C2) << ")\n";
    print_parameters(r.dilation);
  } else {
    std::cout << "  C1, C2: not fitted (" << r.dilation.skipped_because << ")\n";
  }
  if (r.warnings.empty()) std::cout << "  warnings: none\n";
  else {
    std::cout << "  warnings:\n";
    for (const auto& w : r.warnings) std::cout << "    - " << w << "\n";
  }
  std::cout << "  wrote " << s.out.string() << ", " << s.markdown.string() << "\n";
  for (const auto& p : pictures) std::cout << "  picture: " << p.string() << "\n";
}

void json_fit(core::JsonWriter& j, const fit::FitResult& f) {
  j.begin_object().field("name", std::string_view(f.name)).field("fitted", f.fitted);
  j.field("formula", std::string_view(f.formula));
  if (!f.fitted) {
    j.field("skipped_because", std::string_view(f.skipped_because));
    j.end_object();
    return;
  }
  j.field("n_points", f.n_points).field("n_parameters", f.n_fitted_parameters);
  j.field("chi2", f.chi2).field("chi2_per_dof", f.chi2_per_dof).field("aic", f.aic).field("bic", f.bic);
  j.field("accepted_draws", f.accepted_draws).field("skipped_draws", f.skipped_draws);
  j.field("failed_draws", f.failed_draws).field("any_on_bound", f.any_on_bound());
  j.key("parameters").begin_array();
  for (const auto& p : f.parameters) {
    j.begin_object().field("name", std::string_view(p.name)).field("value", p.value);
    j.field("derived", p.derived);
    if (!p.derived) j.field("lower_bound", p.lower_bound).field("upper_bound", p.upper_bound);
    j.field("on_bound", p.on_bound).field("sd", p.spread.sd);
    const double ci68[] = {p.spread.ci68_lo, p.spread.ci68_hi};
    const double ci95[] = {p.spread.ci95_lo, p.spread.ci95_hi};
    j.key("ci68").array(ci68);
    j.key("ci95").array(ci95);
    j.field("paper", p.paper);
    j.end_object();
  }
  j.end_array();
  j.key("correlation").array(f.correlation);
  j.key("nlopt").begin_array();
  for (const auto& s : f.stages) {
    j.begin_object().field("stage", std::string_view(s.stage));
    j.field("algorithm", std::string_view(s.algorithm)).field("algorithm_id", std::string_view(s.algorithm_id));
    j.field("evaluations", s.evaluations).field("result_code", s.result_code);
    j.field("result_text", std::string_view(s.result_text));
    j.field("stop_reason", std::string_view(s.stop_reason)).field("objective", s.objective);
    j.end_object();
  }
  j.end_array();
  j.end_object();
}

void print_json(const FitSettings& s, const fit::FitReport& r, const std::vector<fs::path>& pictures) {
  core::JsonWriter j;
  j.begin_object();
  j.field("table", s.table.string()).field("law", std::string_view(r.law));
  j.field("runs", r.points.size()).field("bootstrap", r.draws).field("seed", r.options.seed);
  j.field("seconds", r.seconds).field("F_model", std::string_view(r.F_model));
  j.field("phi", r.phi).field("phi_source", std::string_view(r.phi_source));
  j.field("options", std::string_view(r.options_text));
  j.key("models").begin_array();
  for (const auto& f : r.scaling) json_fit(j, f);
  j.end_array();
  j.key("dilation");
  json_fit(j, r.dilation);
  if (r.dilation.fitted) {
    j.key("reduced_model").begin_object();
    reduced::ModelParameters model = r.reduced_model;
    for (const auto& f : core::fields_of(model)) j.field(f.key, *std::get<double*>(f.target));
    j.end_object();
  }
  j.key("warnings").begin_array();
  for (const auto& w : r.warnings) j.value(w);
  j.end_array();
  j.field("file", s.out.string()).field("markdown", s.markdown.string());
  j.key("pictures").begin_array();
  for (const auto& p : pictures) j.value(p.string());
  j.end_array();
  std::cout << j.end_object().str();
}

}  // namespace

int run_fit(core::CommandLine& arguments, const std::string& command_line) {
  const FitSettings s = load(arguments);
  const fit::CollectedTable table = fit::read_collected_table(s.table);
  const fit::FitReport r = fit::fit_theory(table, s.options, s.table.string());
  fit::write_fit_file(s.out, r, {command_line, table.created_by, table.tool_version, table.sweep_dir});
  fit::write_text_file(s.markdown, fit::fit_markdown(r));
  std::vector<fs::path> pictures;
  if (s.plot) {
    pictures = pictures_for(s.out);
    std::vector<std::string> args{s.out.string()};
    for (const auto& p : pictures) args.push_back(p.string());
    io::run_plot_script("fitting/plots/fit.py", args);
  }
  if (s.json) print_json(s, r, pictures);
  else print_text(s, r, pictures);
  return core::kOk;
}

}  // namespace dilatancy::fit_app
