#include "dilatancy/fit/collect.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <tuple>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/fit/reduction.hpp"
#include "dilatancy/io/h5_file.hpp"
#include "dilatancy/io/run_file.hpp"

namespace dilatancy::fit {

namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool ends_with(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// What a file under the sweep directory is, from its name and its root `schema`.
enum class Kind { ignored, skipped, run };
struct Probe {
  Kind kind = Kind::ignored;
  std::string reason;
};

Probe probe(const fs::path& path) {
  const std::string name = path.filename().string();
  // The writers' temporaries: a flush copy of a running run, a reduction being written, a
  // checkpoint being replaced. Each is a copy of something else and never a result.
  for (const std::string_view temporary : {".flush", ".reducing", ".tmp"})
    if (ends_with(name, temporary)) return {};
  const bool partial = ends_with(name, ".partial");
  const bool looks_like_run = ends_with(name, ".h5") || ends_with(name, ".h5.partial");
  std::string schema;
  try {
    const io::H5File file = io::H5File::open_read(path);
    const io::H5Group root = file.root();
    if (root.has_attribute("schema")) schema = root.read_string_attribute("schema");
  } catch (const core::ConfigError& e) {
    // Not HDF5 (a manifest, a log, a picture), or an HDF5 file being written right now.
    if (looks_like_run) return {Kind::skipped, std::string("cannot be read: ") + e.what()};
    return {};
  }
  if (schema == io::kRunSchema) {
    if (!partial) return {Kind::run, {}};
    fs::path checkpoint = path;
    checkpoint.replace_extension(".checkpoint");  // NAME.h5.partial -> NAME.h5.checkpoint
    std::error_code ec;
    return {Kind::skipped, "incomplete: a run in progress or killed (" +
                               (fs::exists(checkpoint, ec)
                                    ? checkpoint.filename().string() + " is there to resume from)"
                                    : std::string("no checkpoint: a rerun starts it again)"))};
  }
  if (schema.starts_with("dilatancy.run/"))
    return {Kind::skipped, "run file of schema '" + schema + "', this tool reads '" +
                               std::string(io::kRunSchema) + "'"};
  return {};  // a checkpoint, a prepared state, a collected table, a phase diagram, ...
}

double number(const io::H5Group& parameters, std::string_view section, std::string_view key,
              double fallback) {
  if (!parameters.has(section)) return fallback;
  const io::H5Group g = parameters.open_group(section);
  return g.has_attribute(key) ? g.read_double_attribute(key) : fallback;
}

std::int64_t integer(const io::H5Group& parameters, std::string_view section,
                     std::string_view key, std::int64_t fallback) {
  if (!parameters.has(section)) return fallback;
  const io::H5Group g = parameters.open_group(section);
  return g.has_attribute(key) ? g.read_int64_attribute(key) : fallback;
}

std::string text(const io::H5Group& parameters, std::string_view section, std::string_view key,
                 std::string fallback) {
  if (!parameters.has(section)) return fallback;
  const io::H5Group g = parameters.open_group(section);
  return g.has_attribute(key) ? g.read_string_attribute(key) : fallback;
}

/// The scene's side of a row, from /parameters (docs/output.md) and /observables.
void read_scene(const io::H5File& file, CollectedPoint& p) {
  const io::H5Group root = file.root();
  const io::H5Group parameters = root.open_group("parameters");
  p.law = text(parameters, "contact", "law", "hooke");
  p.seed = integer(parameters, "run", "seed", 0);
  p.N = integer(parameters, "grains", "N", 0);
  p.Lx = number(parameters, "box", "Lx", kNaN);
  p.P = number(parameters, "piston", "P", kNaN);
  p.P0 = number(parameters, "prepare", "P0", kNaN);
  p.rest_height = kNaN;
  if (root.has("observables")) {
    const io::H5Group obs = root.open_group("observables");
    if (obs.has_attribute("rest_height")) p.rest_height = obs.read_double_attribute("rest_height");
  }
}

/// The reduction's side of a row. γ', σ, g and U come from the reduction too, so that F and x
/// are always consistent with the γ' in the same row.
void fill_results(const ReductionSummary& s, CollectedPoint& p) {
  p.U = s.at("U");
  p.gamma = s.at("gamma");
  p.sigma = s.at("sigma");
  p.g = s.at("g");
  p.mean_delta = s.at("mean_delta");
  p.mean_delta_error = s.at("mean_delta_error");
  p.n_effective = s.at("n_effective");
  p.f_mean = s.at("f_mean");
  p.f_mean_error = std::fabs(s.at("f_mean") - s.at("f_mean_at_half_fmax"));
  p.F = s.at("F");
  p.x = s.at("x");
  p.phi = s.at("dilated_layer_phi");
  p.f_peak = s.at("f_peak");
  p.f_max = s.at("f_max");
  p.layer_thickness = s.at("dilated_layer_thickness");
  p.transient_end = s.at("transient_end");
  p.steady_duration = s.at("steady_duration");
  p.warning_count = static_cast<std::int64_t>(s.warnings.size());
  p.reduction_options = s.options;
}

std::string short_number(double v) {
  char t[32];
  std::snprintf(t, sizeof t, "%.4g", v);
  return t;
}

void check_sweep(CollectResult& r) {
  const auto& points = r.table.points;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    const auto& a = points[i];
    const auto& b = points[i + 1];
    if (a.law == b.law && a.gamma == b.gamma && a.U == b.U && a.seed == b.seed)
      r.warnings.push_back("two runs of the same point (law " + a.law + ", gamma " +
                           short_number(a.gamma) + ", U " + short_number(a.U) + ", seed " +
                           std::to_string(a.seed) + "): " + a.file + " and " + b.file +
                           "; both are rows and both enter U_c");
  }
  std::map<std::pair<std::string, double>, const CollectedPoint*> first;
  std::map<std::pair<std::string, double>, std::string> mixed;
  for (const auto& p : points) {
    const auto key = std::make_pair(p.law, p.gamma);
    const auto [it, fresh] = first.emplace(key, &p);
    if (fresh) continue;
    const CollectedPoint& q = *it->second;
    auto differs = [&](std::string_view what, bool d) {
      if (d && mixed[key].find(what) == std::string::npos)
        mixed[key].append(mixed[key].empty() ? "" : ", ").append(what);
    };
    differs("N", p.N != q.N);
    differs("Lx", p.Lx != q.Lx);
    differs("P", p.P != q.P);
    differs("P0", p.P0 != q.P0);
    differs("g", p.g != q.g);
    differs("sigma", p.sigma != q.sigma);
  }
  for (const auto& [key, what] : mixed)
    if (!what.empty())
      r.warnings.push_back("the runs of law " + key.first + ", gamma " + short_number(key.second) +
                           " differ in " + what + ": their <delta>(U) and U_c mix scenes");
  const std::string defaults = options_text(ReductionOptions{});
  const auto other = std::count_if(points.begin(), points.end(), [&](const CollectedPoint& p) {
    return p.reduction_options != defaults;
  });
  if (other > 0)
    r.warnings.push_back(std::to_string(other) +
                         " run(s) hold a /reduction made with non-default options (column "
                         "reduction_options); their rows use those results");
}

}  // namespace

CollectResult collect(const fs::path& dir, const UcOptions& uc, std::string_view command_line) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw core::ConfigError(dir.string() + ": not a folder (expected the sweep directory, "
                            "e.g. the --dir of dilatancy-sim sweep)");
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied);
       it != fs::recursive_directory_iterator(); ++it) {
    if (it->is_directory(ec) && it->path().filename() == "prepared") {
      it.disable_recursion_pending();  // the cached packings, not runs
      continue;
    }
    if (it->is_regular_file(ec)) files.push_back(it->path());
  }
  std::sort(files.begin(), files.end());

  CollectResult result;
  const ReductionOptions defaults;
  for (const auto& path : files) {
    const std::string relative = path.lexically_relative(dir).generic_string();
    const Probe kind = probe(path);
    if (kind.kind == Kind::ignored) {
      ++result.ignored;
      continue;
    }
    if (kind.kind == Kind::skipped) {
      result.skipped.push_back({relative, kind.reason});
      continue;
    }
    CollectedPoint point;
    point.file = relative;
    std::optional<ReductionSummary> summary;
    RunData run;
    try {
      const io::H5File file = io::open_run_for_reading(path);
      if (file.root().has("ramp")) {
        result.skipped.push_back({relative, "a shear.ramp run: U changes during it, so it is not one point "
                                            "of a U grid (its plateaus are in /ramp, docs/hysteresis.md)"});
        continue;
      }
      read_scene(file, point);
      summary = read_summary(file);
      if (!summary) run = read_run(file);
    } catch (const core::ConfigError& e) {
      result.skipped.push_back({relative, e.what()});
      continue;
    }
    if (summary) {
      ++result.stored;
    } else {
      try {
        const Reduction r = reduce(run, defaults);
        summary = summarize(run, r, defaults);
        try {
          write_reduction(path, run, r, defaults, command_line);
        } catch (const core::IoError& e) {
          // A sweep someone else owns may be read-only: the row is still good.
          result.warnings.push_back(relative + ": reduced, but /reduction could not be written "
                                    "into it (" + e.what() + "); the next collect reduces it again");
        }
        ++result.reduced;
      } catch (const core::ConfigError& e) {
        result.skipped.push_back({relative, std::string("the reduction refused it: ") + e.what()});
        continue;
      } catch (const core::NumericalError& e) {
        result.skipped.push_back({relative, std::string("the reduction failed: ") + e.what()});
        continue;
      }
    }
    fill_results(*summary, point);
    result.table.points.push_back(std::move(point));
  }

  auto& points = result.table.points;
  std::sort(points.begin(), points.end(), [](const CollectedPoint& a, const CollectedPoint& b) {
    return std::tie(a.law, a.gamma, a.U, a.seed, a.file) < std::tie(b.law, b.gamma, b.U, b.seed, b.file);
  });
  check_sweep(result);
  result.table.uc = estimate_uc(points, uc);
  result.table.tool_version =
      std::string(core::build_info::version) + " (" + std::string(core::build_info::git_hash) + ")";
  result.table.created_by = std::string(command_line);
  result.table.sweep_dir = fs::absolute(dir).lexically_normal().generic_string();
  while (result.table.sweep_dir.size() > 1 && result.table.sweep_dir.back() == '/')
    result.table.sweep_dir.pop_back();
  return result;
}

}  // namespace dilatancy::fit
