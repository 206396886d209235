#include "collect_command.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/fields.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/fit/collect.hpp"
#include "dilatancy/fit/collected_table.hpp"
#include "dilatancy/fit/uc_estimate.hpp"
#include "dilatancy/io/plot.hpp"

namespace dilatancy::fit_app {

namespace {

namespace fs = std::filesystem;

struct CollectSettings {
  fs::path dir, table, csv;
  fit::UcOptions uc;
  bool json = false, plot = false, suggest = false;
};

CollectSettings load(core::CommandLine& cl) {
  CollectSettings s;
  s.json = cl.take_switch("--json");
  s.plot = cl.take_switch("--plot");
  s.suggest = cl.take_switch("--suggest-refinement");
  const auto out = cl.take_option("--out");
  const auto csv = cl.take_option("--csv");
  std::vector<std::string> known{"--json", "--plot", "--suggest-refinement", "--out", "--csv", "--help"};
  const core::FieldList fields = core::fields_of(s.uc);
  cl.apply(fields);
  for (const auto& f : fields) {
    known.push_back("--" + std::string(f.key));
    known.push_back(core::flag_for_key(f.key));
  }
  const std::vector<std::string> dirs = cl.take_positionals();
  cl.require_all_consumed(known);
  if (dirs.size() != 1)
    throw core::ConfigError("collect takes one sweep directory; got " + std::to_string(dirs.size()) +
                            " (usage: dilatancy-fit collect DIR [options])");
  if (s.uc.uc_axis != "U" && s.uc.uc_axis != "logU")
    throw core::ConfigError("--uc-axis = " + s.uc.uc_axis + ": expected \"U\" or \"logU\"");
  s.dir = dirs.front();
  s.table = out ? fs::path(*out) : s.dir / "collected.h5";
  s.csv = csv ? fs::path(*csv) : s.dir / "collected.csv";
  if (out) core::require_output_file(s.table, "--out");
  if (csv) core::require_output_file(s.csv, "--csv");
  return s;
}

/// Four significant digits: the text output is for reading; --json and the files have every bit.
std::string num(double v) {
  if (!std::isfinite(v)) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

std::string joined(const std::vector<double>& values) {
  std::string s;
  for (const double v : values) s.append(s.empty() ? "" : ", ").append(num(v));
  return s;
}

void print_text(const CollectSettings& s, const fit::CollectResult& r,
                const std::vector<fs::path>& pictures) {
  const auto& points = r.table.points;
  std::cout << "dilatancy-fit collect " << s.dir.string() << ": " << points.size() << " runs ("
            << "reduced: " << r.reduced << ", stored: " << r.stored << "), skipped: "
            << r.skipped.size() << ", other files ignored: " << r.ignored << "\n"
            << "  table: " << s.table.string() << ", " << s.csv.string() << "\n";
  std::printf("  %-6s %8s %8s %6s %10s %9s %7s %9s %9s %8s %6s  %s\n", "law", "gamma'", "U", "seed",
              "<delta>", "+- error", "N_eff", "<f>", "F", "x", "phi", "file");
  std::fflush(stdout);
  for (const auto& p : points)
    std::printf("  %-6s %8s %8s %6lld %10s %9s %7s %9s %9s %8s %6s  %s\n", p.law.c_str(),
                num(p.gamma).c_str(), num(p.U).c_str(), static_cast<long long>(p.seed),
                num(p.mean_delta).c_str(), num(p.mean_delta_error).c_str(),
                num(p.n_effective).c_str(), num(p.f_mean).c_str(), num(p.F).c_str(),
                num(p.x).c_str(), num(p.phi).c_str(), p.file.c_str());
  std::fflush(stdout);
  std::cout << "  U_c(gamma'), where <delta>(U) = the threshold:\n";
  for (const auto& e : r.table.uc) {
    std::cout << "    " << e.law << " gamma' = " << num(e.gamma) << ": ";
    if (e.estimated)
      std::cout << "U_c = " << num(e.U_c) << " +- " << num(e.U_c_error) << " at <delta> = "
                << num(e.threshold) << ", " << (e.bracketed ? "bracketed by" : "extrapolated from")
                << " U = " << num(e.U_below) << " (" << num(e.delta_below) << ") and "
                << num(e.U_above) << " (" << num(e.delta_above) << "); " << e.method << "\n";
    else
      std::cout << "no estimate\n";
    if (!e.warning.empty()) std::cout << "      warning: " << e.warning << "\n";
    if (s.suggest && e.estimated)
      std::cout << "      refine at U = " << joined(fit::suggest_refinement(e)) << "\n";
  }
  if (!r.skipped.empty()) {
    std::cout << "  skipped:\n";
    for (const auto& k : r.skipped) std::cout << "    " << k.file << ": " << k.reason << "\n";
  }
  if (r.warnings.empty()) std::cout << "  warnings: none\n";
  else {
    std::cout << "  warnings:\n";
    for (const auto& w : r.warnings) std::cout << "    - " << w << "\n";
  }
  for (const auto& p : pictures) std::cout << "  picture: " << p.string() << "\n";
}

void print_json(const CollectSettings& s, const fit::CollectResult& r,
                const std::vector<fs::path>& pictures) {
  core::JsonWriter j;
  j.begin_object();
  j.field("sweep_dir", std::string_view(r.table.sweep_dir));
  j.field("table", s.table.string()).field("csv", s.csv.string());
  j.field("tool_version", std::string_view(r.table.tool_version));
  j.field("rows", r.table.points.size()).field("reduced", r.reduced).field("stored", r.stored);
  j.field("ignored", r.ignored);
  j.key("points").begin_array();
  for (const auto& p : r.table.points) {
    j.begin_object();
    fit::write_json_fields(j, p);
    j.end_object();
  }
  j.end_array();
  j.key("uc").begin_array();
  for (const auto& e : r.table.uc) {
    j.begin_object();
    fit::write_json_fields(j, e);
    if (s.suggest) j.key("refinement").array(fit::suggest_refinement(e));
    j.end_object();
  }
  j.end_array();
  j.key("skipped").begin_array();
  for (const auto& k : r.skipped)
    j.begin_object()
        .field("file", std::string_view(k.file))
        .field("reason", std::string_view(k.reason))
        .end_object();
  j.end_array();
  j.key("warnings").begin_array();
  for (const auto& w : r.warnings) j.value(w);
  j.end_array();
  j.key("pictures").begin_array();
  for (const auto& p : pictures) j.value(p.string());
  j.end_array();
  std::cout << j.end_object().str();
}

}  // namespace

int run_collect(core::CommandLine& arguments, const std::string& command_line) {
  const CollectSettings s = load(arguments);
  const fit::CollectResult r = fit::collect(s.dir, s.uc, command_line);
  if (r.table.points.empty()) {
    std::string why = s.dir.string() + ": no complete run files to collect";
    if (!r.skipped.empty())
      why += " (" + std::to_string(r.skipped.size()) + " skipped, e.g. " + r.skipped.front().file +
             ": " + r.skipped.front().reason + ")";
    throw core::ConfigError(why);
  }
  fit::write_collected_table(r.table, s.table, s.csv);
  std::vector<fs::path> pictures;
  if (s.plot) {
    pictures = {s.dir / "delta_vs_U.png", s.dir / "delta_vs_gamma.png"};
    io::run_plot_script("fitting/plots/collect.py",
                        {s.table.string(), pictures[0].string(), pictures[1].string()});
  }
  if (s.json) print_json(s, r, pictures);
  else print_text(s, r, pictures);
  return core::kOk;
}

}  // namespace dilatancy::fit_app
