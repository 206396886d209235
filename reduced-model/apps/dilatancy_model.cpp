// dilatancy-model: the reduced (scaling) model of SPEC §4 from the command line.
//   point | scan | phase | universal | bench        (every one that prints numbers: --json)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/command_line.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/fields.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/core/tool_main.hpp"
#include "dilatancy/io/h5_file.hpp"
#include "dilatancy/io/plot.hpp"
#include "dilatancy/io/toml_document.hpp"
#include "dilatancy/reduced/phase_diagram.hpp"

namespace {

using namespace dilatancy;
using core::format_double;
using reduced::GammaState;
using reduced::PointState;

struct PointConfig {
  double U = 14.0;
  double gamma = 10.0;
};
template <class Field>
void describe(PointConfig& c, Field&& field) {
  field("U", c.U, "shear velocity U [sigma1/time]", core::bounds::positive);
  field("gamma", c.gamma, "damping gamma [1/time]", core::bounds::positive);
}

struct ScanConfig {
  double gamma = 10.0;
};
template <class Field>
void describe(ScanConfig& c, Field&& field) {
  field("gamma", c.gamma, "damping gamma of the U-scan [1/time]", core::bounds::positive);
}

struct UniversalConfig {
  double u_max = 100.0;
  std::int64_t n_u = 400;
};
template <class Field>
void describe(UniversalConfig& c, Field&& field) {
  field("u_max", c.u_max, "largest u = U/U_c of the universal curve",
        core::Bound{1.0, 1e12, true, false, "a number in (1, 1e12]"});
  field("n_u", c.n_u, "number of u values", reduced::grid_size);
}

struct Settings {
  reduced::ModelParameters model;
  reduced::GridConfig grid;
  PointConfig point;
  ScanConfig scan;
  UniversalConfig universal;
  bool json = false;
  bool plot = true;
  std::filesystem::path out;
  std::int64_t repeat = 30;
  std::string command_line;
  std::filesystem::path fit_file;  // --fit: the model parameters came from it
  std::string fit_F_model, fit_law;
  std::filesystem::path table_file;  // --table (phase): measured points to overlay
};

constexpr const char* kUsage = R"(usage: dilatancy-model COMMAND [options]

The reduced scaling model of SPEC §4:  delta^3 - b U^3 delta + a U^2 = 0,
  a = C1 phi sigma / (gamma^2 F(x)^3),  b = C2 / (sigma gamma^3 F(x)^3),  x = sqrt(g/sigma)/gamma,
  F(x) = c0 + c1 x^alpha - c2 x^beta.

commands:
  point      [--U 14 --gamma 10]           all real roots at one point, U_c, delta_c, exponents
  scan       [--gamma 10] [--out F.h5]     U-scan at one gamma: table; HDF5 + PNG with --out
  phase      [--out phase_diagram.h5]      (U, gamma) grid into HDF5 + PNG
  universal  [--u-max 100 --n-u 400] [--out F.h5]   delta±/delta_c against U/U_c
  bench      [--repeat 30]                 time of the default 200x200 phase diagram

model (defaults: the paper's values; table [model] in --config FILE):
  --C1 1 --C2 1 --phi 0.8 --sigma 1 --g 1 --c0 0.035 --c1 2.781 --alpha 2/3 --c2 1.942 --beta 5/9
grid (table [grid]): --U-min 0.1 --U-max 100 --n-U 200 --gamma-min 0.1 --gamma-max 1000 --n-gamma 200
fitted parameters: --fit FIT.h5 (from `dilatancy-fit fit`) sets C1 C2 phi sigma g and F(x) from
  the fit; phase --table TABLE.h5 (from `dilatancy-fit collect`) draws the runs' <delta> on it
other: --config FILE  --json  --no-plot  --help  --version
Tables [point], [scan], [universal] hold those commands' keys. The order of precedence is
defaults < --config < --fit < flags.
)";

template <class Cfg>
void add_flags(std::vector<std::string>& known, Cfg& cfg) {
  for (const auto& f : core::fields_of(cfg)) {
    known.push_back("--" + std::string(f.key));
    known.push_back(core::flag_for_key(f.key));
  }
}

/// True for `major` itself ("dilatancy.fit/1") and its later minor versions ("dilatancy.fit/1.2"):
/// a reader takes what it was written for and refuses another major version. (The names are
/// spelt here, not taken from fitting/, which this tool does not depend on.)
bool schema_is(const std::string& schema, std::string_view major) {
  return schema == major || (schema.size() > major.size() && schema.compare(0, major.size(), major) == 0 &&
                             schema[major.size()] == '.');
}

/// --fit FIT.h5: the parameters `dilatancy-fit fit` found, its group /reduced_model, whose
/// attributes are ModelParameters' keys (docs/fitting.md).
void read_fit(const std::filesystem::path& file, Settings& s) {
  const io::H5File h5 = io::H5File::open_read(file);
  const io::H5Group root = h5.root();
  const std::string schema = root.has_attribute("schema") ? root.read_string_attribute("schema") : "";
  if (!schema_is(schema, "dilatancy.fit/1"))
    throw core::ConfigError("--fit " + file.string() + ": not a fit file (schema '" + schema +
                            "', expected dilatancy.fit/1 from dilatancy-fit fit)");
  if (!root.has("reduced_model")) {
    std::string why = "its C1, C2 fit did not run";
    if (root.has("fits") && root.open_group("fits").has("dilation")) {
      const io::H5Group d = root.open_group("fits").open_group("dilation");
      if (d.has_attribute("skipped_because")) why += ": " + d.read_string_attribute("skipped_because");
    }
    throw core::ConfigError("--fit " + file.string() + " has no /reduced_model (" + why + ")");
  }
  const io::H5Group rm = root.open_group("reduced_model");
  for (const auto& f : core::fields_of(s.model)) {
    const std::string key(f.key);
    if (!rm.has_attribute(key))
      throw core::ConfigError("--fit " + file.string() + ": /reduced_model has no " + key);
    const double v = rm.read_double_attribute(key);
    core::check_bound(f, v, "/reduced_model " + key + " in " + file.string());
    *std::get<double*>(f.target) = v;
  }
  s.fit_file = file;
  s.fit_F_model = rm.has_attribute("F_model") ? rm.read_string_attribute("F_model") : "";
  s.fit_law = root.has_attribute("law") ? root.read_string_attribute("law") : "";
}

/// --table TABLE.h5: the runs' ⟨δ⟩(U, γ') of a collected table (schema dilatancy.collected/1),
/// those of the fit's contact law when --fit named one.
reduced::MeasuredPoints read_measured(const std::filesystem::path& file, const std::string& law) {
  const io::H5File h5 = io::H5File::open_read(file);
  const io::H5Group root = h5.root();
  const std::string schema = root.has_attribute("schema") ? root.read_string_attribute("schema") : "";
  if (!schema_is(schema, "dilatancy.collected/1") || !root.has("points"))
    throw core::ConfigError("--table " + file.string() + ": not a collected table (schema '" +
                            schema + "', expected dilatancy.collected/1 from dilatancy-fit collect)");
  const io::H5Group p = root.open_group("points");
  const std::vector<double> U = p.read_doubles("U"), gamma = p.read_doubles("gamma"),
                            delta = p.read_doubles("mean_delta"),
                            error = p.read_doubles("mean_delta_error");
  const std::vector<std::string> laws = p.has("law") ? p.read_strings("law") : std::vector<std::string>{};
  // One row per run: a column of another length is a damaged table, not fewer runs.
  for (const auto& [name, size] : {std::pair{"gamma", gamma.size()}, {"mean_delta", delta.size()},
                                   {"mean_delta_error", error.size()}, {"law", laws.empty() ? U.size() : laws.size()}})
    if (size != U.size())
      throw core::ConfigError("--table " + file.string() + ": /points/" + name + " has " + std::to_string(size) +
                              " rows, /points/U " + std::to_string(U.size()) + ": expected one row per run");
  reduced::MeasuredPoints m;
  m.source = file.string();
  for (std::size_t i = 0; i < U.size() && i < gamma.size() && i < delta.size() && i < error.size(); ++i) {
    if (!law.empty() && i < laws.size() && laws[i] != law) continue;
    if (!std::isfinite(U[i]) || !std::isfinite(gamma[i]) || !std::isfinite(delta[i])) continue;
    m.U.push_back(U[i]);
    m.gamma.push_back(gamma[i]);
    m.mean_delta.push_back(delta[i]);
    m.mean_delta_error.push_back(std::isfinite(error[i]) ? error[i] : 0.0);
  }
  return m;
}

Settings load_settings(const std::string& command, core::CommandLine& cl) {
  Settings s;
  s.json = cl.take_switch("--json");
  s.plot = !cl.take_switch("--no-plot");
  const bool uses_grid = command == "scan" || command == "phase";
  if (auto file = cl.take_option("--config")) {
    io::TomlDocument doc(*file);
    doc.read("model", core::fields_of(s.model));
    doc.read("grid", core::fields_of(s.grid));
    doc.read("point", core::fields_of(s.point));
    doc.read("scan", core::fields_of(s.scan));
    doc.read("universal", core::fields_of(s.universal));
    doc.require_all_consumed();
  }
  if (auto fit = cl.take_option("--fit")) read_fit(*fit, s);
  std::vector<std::string> known{"--json", "--no-plot", "--config", "--fit", "--out", "--help"};
  if (command == "phase") {
    known.push_back("--table");
    if (auto table = cl.take_option("--table")) s.table_file = *table;
  }
  cl.apply(core::fields_of(s.model));
  add_flags(known, s.model);
  if (uses_grid) {
    cl.apply(core::fields_of(s.grid));
    add_flags(known, s.grid);
  }
  if (command == "point") {
    cl.apply(core::fields_of(s.point));
    add_flags(known, s.point);
  } else if (command == "scan") {
    cl.apply(core::fields_of(s.scan));
    add_flags(known, s.scan);
  } else if (command == "universal") {
    cl.apply(core::fields_of(s.universal));
    add_flags(known, s.universal);
  } else if (command == "bench") {
    if (auto r = cl.take_option("--repeat")) {
      core::FieldRef f{"repeat", &s.repeat, "repetitions", core::bounds::at_least_one};
      core::assign_from_text(f, *r, "--repeat");
    }
    known.push_back("--repeat");
  }
  if (auto out = cl.take_option("--out")) {
    if (out->empty()) throw core::ConfigError("--out = '': expected a file name");
    s.out = *out;
    core::require_output_file(s.out, "--out");
  }
  cl.require_all_consumed(known);
  if (uses_grid) reduced::validate(s.grid);
  // Each grid point is a dozen numbers in memory and in the file: 100000 x 100000 would ask for
  // terabytes and end in bad_alloc or the OOM killer, not in a message.
  constexpr std::int64_t kMaxPhasePoints = 4'000'000;
  if (command == "phase" && s.grid.n_U * s.grid.n_gamma > kMaxPhasePoints)
    throw core::ConfigError("grid.n_U x grid.n_gamma = " + std::to_string(s.grid.n_U) + " x " +
                            std::to_string(s.grid.n_gamma) + " = " +
                            std::to_string(s.grid.n_U * s.grid.n_gamma) +
                            " points: expected at most 4000000 (e.g. 2000 x 2000)");
  return s;
}

void json_parameters(core::JsonWriter& j, Settings& s, bool with_grid) {
  j.key("parameters").begin_object();
  for (const auto& f : core::fields_of(s.model)) j.field(f.key, *std::get<double*>(f.target));
  if (with_grid)
    for (const auto& f : core::fields_of(s.grid))
      j.field(f.key, std::holds_alternative<double*>(f.target)
                         ? *std::get<double*>(f.target)
                         : static_cast<double>(*std::get<std::int64_t*>(f.target)));
  j.end_object();
}

std::string parameter_line(Settings& s, bool with_grid) {
  std::string line = "parameters:";
  auto append = [&line](const core::FieldList& fields) {
    for (const auto& f : fields) {
      line.append(" ").append(f.key).append("=").append(core::field_value_text(f));
    }
  };
  append(core::fields_of(s.model));
  if (with_grid) append(core::fields_of(s.grid));
  return line;
}

std::string opt(const std::optional<double>& v) { return v ? format_double(*v) : "undefined"; }

int run_point(Settings& s) {
  const GammaState g = reduced::evaluate_gamma(s.model, s.point.gamma);
  const PointState p = reduced::evaluate_point(g, s.point.U);
  const std::span<const double> roots(p.roots.values.data(), static_cast<std::size_t>(p.roots.count));
  if (s.json) {
    core::JsonWriter j;
    j.begin_object();
    j.field("U", p.U).field("gamma", g.gamma).field("u", p.u);
    j.key("roots").array(roots);
    j.field("delta_plus", p.delta_plus).field("delta_minus", p.delta_minus);
    j.field("U_c", g.U_c).field("delta_c", g.delta_c).field("a", g.a).field("b", g.b);
    j.field("F", g.F).field("x", g.x).field("dlnF_dlnx", g.dlnF_dlnx);
    j.field("asymptote", p.asymptote);
    j.field("dlndelta_dlnU", p.dlndelta_dlnU).field("dlndelta_dlngamma", p.dlndelta_dlngamma);
    j.field("dlnUc_dlngamma", g.dlnUc_dlngamma);
    json_parameters(j, s, false);
    j.end_object();
    std::cout << j.str();
    return core::kOk;
  }
  std::cout << "dilatancy-model point: U = " << format_double(p.U) << ", gamma = "
            << format_double(g.gamma) << "  (U/U_c = " << format_double(p.u) << ")\n"
            << "  x = " << format_double(g.x) << "   F(x) = " << format_double(g.F)
            << "   d ln F/d ln x = " << format_double(g.dlnF_dlnx) << "\n"
            << "  a = " << format_double(g.a) << "   b = " << format_double(g.b) << "\n"
            << "  U_c = " << format_double(g.U_c) << "   delta_c = " << format_double(g.delta_c)
            << "   d ln U_c/d ln gamma = " << format_double(g.dlnUc_dlngamma) << "\n"
            << "  real roots of delta^3 - b U^3 delta + a U^2 = 0 (ascending):\n";
  for (int i = 0; i < p.roots.count; ++i) {
    const double r = p.roots.values[i];
    std::string why;
    if (r < 0) why = "negative: not a dilation";
    else if (i == 2) why = "delta+: stable, the dilated steady state (net power h falls through 0)";
    else why = "delta-: unstable, the kick a compact packing needs before it dilates";
    std::cout << "    " << format_double(r) << "   " << why << "\n";
  }
  if (p.roots.count == 1)
    std::cout << "  U < U_c: the only real root is negative, so the packing stays compact "
                 "(delta+ = 0)\n";
  std::cout << "  delta+ = " << format_double(p.delta_plus) << "   delta- = " << opt(p.delta_minus)
            << "   large-U asymptote sqrt(b) U^(3/2) = " << format_double(p.asymptote) << "\n"
            << "  local exponents: d ln delta+/d ln U = " << opt(p.dlndelta_dlnU)
            << "   d ln delta+/d ln gamma = " << opt(p.dlndelta_dlngamma) << "\n"
            << parameter_line(s, false) << "\n";
  return core::kOk;
}

std::filesystem::path png_beside(const std::filesystem::path& h5) {
  std::filesystem::path png = h5;
  return png.replace_extension(".png");
}

void draw(const Settings& s, const std::string& script, const std::filesystem::path& h5) {
  if (!s.plot) return;
  io::run_plot_script("reduced-model/plots/" + script, {h5.string(), png_beside(h5).string()});
}

int run_scan(Settings& s) {
  const reduced::Scan scan = reduced::compute_scan(s.model, s.scan.gamma, s.grid);
  const GammaState& g = scan.at_gamma;
  if (!s.out.empty()) {
    reduced::write_scan(s.out, scan, s.model, s.grid, {s.command_line});
    draw(s, "scan.py", s.out);
  }
  if (s.json) {
    core::JsonWriter j;
    j.begin_object().field("gamma", g.gamma).field("U_c", g.U_c).field("delta_c", g.delta_c);
    j.field("F", g.F).field("x", g.x).field("a", g.a).field("b", g.b);
    j.key("points").begin_array();
    for (const auto& p : scan.points) {
      j.begin_object().field("U", p.U).field("delta_plus", p.delta_plus);
      j.field("delta_minus", p.delta_minus).field("asymptote", p.asymptote);
      j.field("dlndelta_dlnU", p.dlndelta_dlnU).end_object();
    }
    j.end_array();
    json_parameters(j, s, true);
    if (!s.out.empty()) j.field("file", s.out.string());
    std::cout << j.end_object().str();
    return core::kOk;
  }
  std::printf("# U-scan at gamma = %s: U_c = %s, delta_c = %s\n", format_double(g.gamma).c_str(),
              format_double(g.U_c).c_str(), format_double(g.delta_c).c_str());
  std::printf("%14s %14s %14s %14s %12s\n", "U", "delta_plus", "delta_minus", "sqrt(b)U^1.5",
              "dlnd/dlnU");
  for (const auto& p : scan.points)
    std::printf("%14.6g %14.6g %14s %14.6g %12s\n", p.U, p.delta_plus,
                p.delta_minus ? format_double(*p.delta_minus).substr(0, 14).c_str() : "-",
                p.asymptote,
                p.dlndelta_dlnU ? format_double(*p.dlndelta_dlnU).substr(0, 12).c_str() : "-");
  std::cout << "# " << parameter_line(s, true) << "\n";
  if (!s.out.empty())
    std::cout << "# wrote " << s.out.string() << (s.plot ? " and " + png_beside(s.out).string() : "")
              << "\n";
  return core::kOk;
}

int run_phase(Settings& s) {
  if (s.out.empty()) s.out = "phase_diagram.h5";
  const auto t0 = std::chrono::steady_clock::now();
  const reduced::PhaseDiagram pd = reduced::compute_phase_diagram(s.model, s.grid);
  const auto t1 = std::chrono::steady_clock::now();
  std::optional<reduced::MeasuredPoints> measured;
  if (!s.table_file.empty()) measured = read_measured(s.table_file, s.fit_law);
  reduced::write_phase_diagram(s.out, pd, s.model, s.grid, {s.command_line},
                               measured ? &*measured : nullptr);
  draw(s, "phase_diagram.py", s.out);
  const double ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  const std::size_t dilated = static_cast<std::size_t>(
      std::count(pd.dilated.begin(), pd.dilated.end(), std::uint8_t{1}));
  if (s.json) {
    core::JsonWriter j;
    j.begin_object().field("file", s.out.string());
    if (s.plot) j.field("picture", png_beside(s.out).string());
    j.field("n_U", pd.U.size()).field("n_gamma", pd.gamma.size());
    j.field("dilated_points", dilated).field("compute_ms", ms);
    if (!s.fit_file.empty()) j.field("fit", s.fit_file.string()).field("F_model", s.fit_F_model);
    if (measured) j.field("table", s.table_file.string()).field("measured_points", measured->U.size());
    json_parameters(j, s, true);
    std::cout << j.end_object().str();
    return core::kOk;
  }
  std::cout << "dilatancy-model phase: " << pd.gamma.size() << " x " << pd.U.size()
            << " (gamma x U) grid in " << format_double(std::round(ms * 100) / 100) << " ms; "
            << dilated << " points dilated (U >= U_c)\n"
            << "  U_c(gamma) from " << format_double(pd.per_gamma.front().U_c) << " at gamma = "
            << format_double(pd.gamma.front()) << " to " << format_double(pd.per_gamma.back().U_c)
            << " at gamma = " << format_double(pd.gamma.back()) << "\n"
            << "  wrote " << s.out.string() << (s.plot ? " and " + png_beside(s.out).string() : "")
            << "\n";
  if (!s.fit_file.empty())
    std::cout << "  C1, C2, phi and F(x) (" << s.fit_F_model << ") from the fit " << s.fit_file.string()
              << "\n";
  if (measured)
    std::cout << "  " << measured->U.size() << " measured runs from " << s.table_file.string()
              << " drawn on it\n";
  std::cout << parameter_line(s, true) << "\n";
  return core::kOk;
}

int run_universal(Settings& s) {
  const std::vector<double> u = reduced::universal_u_values(s.universal.u_max, s.universal.n_u);
  if (!s.out.empty()) {
    reduced::write_universal(s.out, u, {s.command_line});
    draw(s, "universal.py", s.out);
  }
  if (s.json) {
    core::JsonWriter j;
    j.begin_object().key("points").begin_array();
    for (const double ui : u) {
      const auto r = reduced::universal_roots(ui);
      j.begin_object().field("u", ui).field("delta_plus_over_delta_c", r.values[2]);
      j.field("delta_minus_over_delta_c", r.values[1]).end_object();
    }
    j.end_array();
    if (!s.out.empty()) j.field("file", s.out.string());
    std::cout << j.end_object().str();
    return core::kOk;
  }
  std::printf("# universal curve: delta/delta_c against u = U/U_c (independent of all "
              "parameters)\n%16s %16s %16s %16s\n", "u", "delta+/delta_c", "delta-/delta_c",
              "1+sqrt(5(u-1)/3)");
  for (const double ui : u) {
    const auto r = reduced::universal_roots(ui);
    std::printf("%16.10g %16.10g %16.10g %16.10g\n", ui, r.values[2], r.values[1],
                reduced::near_fold_expansion(ui, false).plus);
  }
  return core::kOk;
}

int run_bench(Settings& s) {
  const reduced::GridConfig grid;  // the default 200 x 200 grid
  std::vector<double> ms;
  std::size_t sink = 0;
  for (std::int64_t r = 0; r < s.repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const reduced::PhaseDiagram pd = reduced::compute_phase_diagram(s.model, grid);
    const auto t1 = std::chrono::steady_clock::now();
    sink += pd.dilated[pd.dilated.size() / 2];
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  const double median = ms[ms.size() / 2], best = ms.front();
  const double points = static_cast<double>(grid.n_U * grid.n_gamma);
  if (s.json) {
    core::JsonWriter j;
    j.begin_object().key("cases").begin_array().begin_object();
    j.field("name", "phase_diagram_200x200_with_exponents").field("points", points);
    j.field("repeat", s.repeat).field("median_ms", median).field("min_ms", best);
    j.field("ns_per_point", median * 1e6 / points).field("target_ms", 50.0);
    j.field("meets_target", median < 50.0).end_object().end_array().end_object();
    std::cout << j.str();
  } else {
    std::printf("phase diagram 200x200 with local exponents, one core, %lld repeats:\n"
                "  median %.3f ms, min %.3f ms, %.1f ns per point   (target < 50 ms: %s)\n",
                static_cast<long long>(s.repeat), median, best, median * 1e6 / points,
                median < 50.0 ? "met" : "MISSED");
  }
  return sink == static_cast<std::size_t>(-1) ? 1 : core::kOk;
}

}  // namespace

int main(int argc, char** argv) {
  const core::ToolInfo tool{"dilatancy-model", kUsage, {"point", "scan", "phase", "universal", "bench"}};
  return core::run_tool(argc, argv, tool, [&](const std::string& command, core::CommandLine& cl) {
    Settings s = load_settings(command, cl);
    s.command_line = core::joined_command_line(argc, argv);
    if (command == "point") return run_point(s);
    if (command == "scan") return run_scan(s);
    if (command == "phase") return run_phase(s);
    if (command == "universal") return run_universal(s);
    return run_bench(s);
  });
}
