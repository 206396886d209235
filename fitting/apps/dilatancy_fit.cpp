// dilatancy-fit: data reduction of run files (issue 6) and the NLopt fits of the theory (issue 7).
//   reduce RUN.h5 [options]      steady <delta> +- error, S(f), <f>, F, x, the dilated layer
//   collect DIR [options]        one table of a sweep's runs and U_c(gamma') (collect_command.cpp)
//   fit TABLE.h5 [options]       F(x), C1, C2 with bootstrap intervals (fit_command.cpp)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/command_line.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/fields.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/core/tool_main.hpp"
#include "dilatancy/fit/reduction.hpp"
#include "dilatancy/io/plot.hpp"
#include "dilatancy/io/run_file.hpp"
#include "collect_command.hpp"
#include "fit_command.hpp"

namespace {

using namespace dilatancy;

constexpr const char* kUsage = R"(usage: dilatancy-fit reduce RUN.h5 [options]
       dilatancy-fit collect DIR [options]     (below)
       dilatancy-fit fit TABLE.h5 [options]    (below)

Reduces one run file of dilatancy-sim (SPEC §3, docs/reduction.md) and writes the results into
it as the group /reduction:
  steady state   end of the transient by MSER-5 (or --transient T); <delta> over t >= T with a
                 block-averaging error bar, cross-checked by tau_int (Sokal window); N_eff
  spectrum       one-sided Welch PSD of delta(t) - <delta> (Hann, --welch-segments 8,
                 --welch-overlap 0.5); f_peak; <f> over (0, f_max] and at f_max/2, f_max/4
  scaling        F = <f>/gamma, x = sqrt(g/sigma)/gamma, gamma = the run's contact gamma'
  dilated layer  the flowing layer v_x(y) >= --layer-threshold * U under the piston: its
                 thickness, its mean phi, the bulk phi below it
A file that already holds /reduction made with the same options is not recomputed: the stored
results are printed. Different options are refused unless --force, which recomputes and
replaces /reduction.

options:
  --transient T        end of the transient [time] (default: MSER-5)
  --rel-error 0.05     warn when error/|<delta>| is larger ("run too short")
  --min-effective 20   warn when the steady part is worth fewer effective samples
  --f-max F            upper end of <f>'s integral [1/time] (default: Nyquist)
  --welch-segments 8  --welch-overlap 0.5  --layer-threshold 0.1
  --force              recompute and replace an existing /reduction
  --allow-incomplete   reduce a run without complete = 1 (or NAME.partial); nothing is written
  --plot               draw RUN.reduction.png: delta(t), S(f) with <f>, the profiles

  --json               print one JSON object instead of the text

collect DIR [options]   one table of every complete run under a sweep directory (recursively;
                 DIR/prepared/, *.partial, checkpoints and other files are not rows): a run
                 without /reduction is reduced once (default options) and the results written
                 into it, one with /reduction is only read; then U_c(gamma') per (law, gamma'):
                 <delta>(U) crossing sigma1, interpolated (or extrapolated, flagged) linearly
  --out TABLE.h5       the table (default DIR/collected.h5)
  --csv TABLE.csv      the same points as CSV (default DIR/collected.csv)
  --uc-threshold D     <delta> level of U_c [sigma1] (default: the runs' grains.sigma1)
  --uc-axis U|logU     interpolate in U (default) or in ln U
  --suggest-refinement print U values near each U_c to run next
  --plot               draw DIR/delta_vs_U.png and DIR/delta_vs_gamma.png
  --json               print one JSON object (every row, U_c, skipped files)

fit TABLE.h5 [options]  NLopt fits of the theory to a collected table (docs/fitting.md): F(x) =
                 <f>/gamma in four models (c0 + c1 x^(2/3) - c2 x^beta, the same with alpha
                 free, c x^beta, c1 x^alpha - c2 x^beta; signs free) with AIC/BIC; C1, C2 of
                 the balance model's delta+ against <delta> >= --delta-threshold; bootstrap
                 intervals (68%, 95%) and correlations over runs. Writes FIT.h5 and FIT.md
  --out FIT.h5         the fits (default: fit.h5 beside the table); FIT.md beside it
  --bootstrap 200      bootstrap draws        --seed 1          their seed
  --delta-threshold 3  <delta> [sigma1] above which runs enter the C1, C2 fit
  --phi P              phi of the model (default: the runs' measured dilated-layer phi)
  --models all         the F(x) models to fit (or names, comma-separated)
  --F-model best_aic   the F(x) used with C1, C2 (or a model's name)
  --bootstrap-mode runs  resample runs, conditions (all seeds of a (U, gamma')) or two_stage
  --law hooke|hertz    the runs to fit when the table holds both
  --F-error-floor 0.01 --delta-error-floor 0.01   relative floors of the errors
  --global-algorithm mlsl_lds|direct_l  --global-evaluations 3000  --local-evaluations 5000
  --exponent-min 0.01 --exponent-max 3 --coefficient-max 1000 --C-min 1e-8 --C-max 1e8
  --plot               draw FIT.F.png, FIT.collapse.png, FIT.Uc.png, FIT.delta.png
  --json               print one JSON object

exit codes: 0 ok, 2 bad input (file, flag, incomplete run), 3 numerical, 4 I/O
)";

struct Settings {
  fit::ReductionOptions options;
  std::filesystem::path run;
  bool json = false, force = false, allow_incomplete = false, plot = false;
  std::string command_line;
};

Settings load_settings(core::CommandLine& cl) {
  Settings s;
  s.json = cl.take_switch("--json");
  s.force = cl.take_switch("--force");
  s.allow_incomplete = cl.take_switch("--allow-incomplete");
  s.plot = cl.take_switch("--plot");
  std::vector<std::string> known{"--json", "--force", "--allow-incomplete", "--plot", "--help"};
  const core::FieldList fields = core::fields_of(s.options);
  cl.apply(fields);
  for (const auto& f : fields) {
    known.push_back("--" + std::string(f.key));
    known.push_back(core::flag_for_key(f.key));
  }
  const std::vector<std::string> files = cl.take_positionals();
  cl.require_all_consumed(known);
  if (files.size() != 1)
    throw core::ConfigError("reduce takes one run file; got " + std::to_string(files.size()) +
                            " (usage: dilatancy-fit reduce RUN.h5 [options])");
  s.run = files.front();
  if (s.plot && s.allow_incomplete)
    throw core::ConfigError("--plot with --allow-incomplete: the picture is drawn from /reduction, "
                            "which is not written into an incomplete run");
  return s;
}

/// Four significant digits: the text output is for reading; --json has every bit.
std::string num(double v) {
  if (!std::isfinite(v)) return "undefined";
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

std::filesystem::path picture_for(const std::filesystem::path& run) {
  std::filesystem::path png = run;
  return png.replace_extension(".reduction.png");
}

void print_text(const Settings& s, const fit::ReductionSummary& r, const std::string& status,
                const std::optional<std::filesystem::path>& picture) {
  auto v = [&r](std::string_view k) { return num(r.at(k)); };
  std::cout << "dilatancy-fit reduce " << s.run.string() << ": " << status << "\n"
            << "  steady state   t >= " << v("transient_end") << " (" << r.transient_method << "), "
            << v("steady_samples") << " samples over " << v("steady_duration") << " time\n"
            << "  <delta>        " << v("mean_delta") << " +- " << v("mean_delta_error")
            << " sigma1   (block averaging: " << v("blocks") << " blocks of " << v("block_length")
            << " time; from tau_int: +- " << v("mean_delta_error_tau") << ")\n"
            << "                 tau_int = " << v("tau_int") << " +- " << v("tau_int_error")
            << " time (Sokal window " << v("sokal_window") << "), N_eff = " << v("n_effective")
            << "\n"
            << "  spectrum       Welch: " << v("welch_segment_count") << " Hann segments of "
            << v("welch_segment_length") << " samples, resolution " << v("f_resolution")
            << ", Nyquist " << v("f_nyquist") << "\n"
            << "                 f_peak = " << v("f_peak") << "   <f> = " << v("f_mean")
            << " (f_max = " << v("f_max") << "),  " << v("f_mean_at_half_fmax") << " at f_max/2,  "
            << v("f_mean_at_quarter_fmax") << " at f_max/4\n"
            << "  scaling        gamma = " << v("gamma") << "   F = <f>/gamma = " << v("F")
            << "   x = sqrt(g/sigma)/gamma = " << v("x") << "\n"
            << "  dilated layer  v_x >= threshold U: y in [" << v("dilated_layer_bottom") << ", "
            << v("dilated_layer_top") << "], thickness " << v("dilated_layer_thickness")
            << " sigma1, phi = " << v("dilated_layer_phi") << " (bulk below: " << v("bulk_phi")
            << "), T = " << v("dilated_layer_temperature") << "\n";
  if (r.warnings.empty()) std::cout << "  warnings: none\n";
  else {
    std::cout << "  warnings:\n";
    for (const auto& w : r.warnings) std::cout << "    - " << w << "\n";
  }
  std::cout << "  options: " << r.options << "\n";
  if (picture) std::cout << "  picture: " << picture->string() << "\n";
}

void print_json(const fit::ReductionSummary& r, const std::filesystem::path& file, bool stored,
                bool written, bool replaced, const std::optional<std::filesystem::path>& picture) {
  core::JsonWriter j;
  j.begin_object();
  for (const auto& s : r.scalars) j.field(s.name, s.value);
  j.field("transient_method", r.transient_method);
  j.key("warnings").begin_array();
  for (const auto& w : r.warnings) j.value(w);
  j.end_array();
  j.field("options", r.options).field("tool_version", r.tool_version);
  j.field("file", file.string()).field("stored", stored).field("written", written);
  j.field("replaced", replaced);
  if (picture) j.field("picture", picture->string());
  std::cout << j.end_object().str();
}

int run_reduce(Settings& s) {
  std::filesystem::path path;
  bool complete = false;
  std::optional<fit::ReductionSummary> stored;
  fit::RunData run;
  {
    const io::H5File file = io::open_run_for_reading(s.run, s.allow_incomplete);
    path = file.path();
    const io::H5Group root = file.root();
    complete = root.has_attribute("complete") && root.read_int64_attribute("complete") == 1;
    stored = fit::read_summary(file);
    const std::string wanted = fit::options_text(s.options);
    if (stored && !s.force && stored->options != wanted)
      throw core::ConfigError(path.string() + " already holds /reduction made with options '" +
                              stored->options + "'; these are '" + wanted +
                              "': pass --force to replace it");
    if (!stored || s.force) run = fit::read_run(file);
  }
  fit::ReductionSummary summary;
  bool from_file = false, written = false;
  std::string status;
  if (stored && !s.force) {
    summary = *stored;
    from_file = true;
    status = "already reduced with these options by dilatancy-fit " + summary.tool_version +
             "; printing the stored /reduction (--force recomputes)";
  } else {
    const fit::Reduction r = fit::reduce(run, s.options);
    summary = fit::summarize(run, r, s.options);
    if (complete) {
      fit::write_reduction(path, run, r, s.options, s.command_line);
      written = true;
      status = stored ? "reduced; replaced the earlier /reduction (--force)"
                      : "reduced; results written to /reduction";
    } else {
      summary.warnings.push_back("incomplete run (--allow-incomplete): the results are not "
                                 "written into the file, which may still be growing");
      status = "reduced an incomplete run; nothing written";
    }
  }
  std::optional<std::filesystem::path> picture;
  if (s.plot) {
    picture = picture_for(path);
    io::run_plot_script("fitting/plots/reduction.py", {path.string(), picture->string()});
  }
  if (s.json) print_json(summary, path, from_file, written, written && stored.has_value(), picture);
  else print_text(s, summary, status, picture);
  return core::kOk;
}

}  // namespace

int main(int argc, char** argv) {
  const core::ToolInfo tool{"dilatancy-fit", kUsage, {"reduce", "collect", "fit"}};
  return core::run_tool(argc, argv, tool, [&](const std::string& command, core::CommandLine& cl) {
    if (command == "fit") return fit_app::run_fit(cl, core::joined_command_line(argc, argv));
    if (command == "collect")
      return fit_app::run_collect(cl, core::joined_command_line(argc, argv));
    Settings s = load_settings(cl);
    s.command_line = core::joined_command_line(argc, argv);
    return run_reduce(s);
  });
}
