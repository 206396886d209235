#include "dilatancy/fit/reduction.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/fields.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::fit {

namespace {

using core::format_double;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Three significant digits: what a warning needs.
std::string short_number(double v) {
  if (!std::isfinite(v)) return format_double(v);
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

std::string where(const io::H5File& f, std::string_view object) {
  std::string s = f.path().string();
  s.append(": ").append(object);
  return s;
}

/// Keeps the samples up to the first change of the sampling interval. The engine adds a sample
/// at the run's last step, which may come sooner than `sample_dt` after the one before: that one
/// is dropped. Any other change is refused, since Welch's method and the correlation times
/// assume uniform sampling.
std::size_t uniform_length(const std::vector<double>& t, const io::H5File& f, std::string_view name) {
  const std::size_t n = t.size();
  if (n < 3) return n;
  const double dt = t[1] - t[0];
  if (!(dt > 0.0))
    throw core::ConfigError(where(f, name) + ": time does not increase at its first samples");
  for (std::size_t i = 2; i < n; ++i) {
    const double d = t[i] - t[i - 1];
    if (std::fabs(d - dt) <= 1e-6 * dt) continue;
    if (i == n - 1 && d > 0.0 && d < dt) return n - 1;
    throw core::ConfigError(where(f, name) + ": the sampling interval changes at sample " +
                            std::to_string(i) + " (t = " + format_double(t[i]) + ": " +
                            format_double(d) + " instead of " + format_double(dt) + ")");
  }
  return n;
}

/// ConfigError naming the file and the dataset at the first non-finite value: the engine
/// never writes one, so the file was damaged, and a reduction of it would write NaN.
void require_finite(const std::vector<double>& values, const io::H5File& f, std::string_view dataset) {
  for (std::size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]))
      throw core::ConfigError(where(f, dataset) + " holds " + format_double(values[i]) + " at sample " +
                              std::to_string(i) + ": expected finite numbers (damaged file?)");
}

/// A scene parameter the reduction computes with: finite and within `bound`.
double checked(double value, const io::H5File& f, std::string_view what, const core::Bound& bound) {
  if (!bound.admits(value))
    throw core::ConfigError(where(f, what) + " = " + format_double(value) + ": expected " +
                            std::string(bound.allowed) + " (damaged file?)");
  return value;
}

double attribute_or(const io::H5Group& g, std::string_view name, double fallback) {
  return g.has_attribute(name) ? g.read_double_attribute(name) : fallback;
}

double section_attribute(const io::H5Group& parameters, std::string_view section,
                         std::string_view key, double fallback) {
  if (!parameters.has(section)) return fallback;
  return attribute_or(parameters.open_group(section), key, fallback);
}

/// γ' of the run: /parameters/contact `gamma` when the scene gave it, else the value in the
/// TOML text's derived-numbers line "# derived (SPEC §6-7), gamma' = …", which the engine
/// writes whichever way the damping was given (γ', restitution or damping ratio).
double read_gamma(const io::H5File& f, const io::H5Group& parameters, std::string& source) {
  if (parameters.has("contact")) {
    const io::H5Group contact = parameters.open_group("contact");
    if (contact.has_attribute("gamma")) {
      source = "/parameters/contact gamma";
      return contact.read_double_attribute("gamma");
    }
  }
  if (parameters.has_attribute("toml")) {
    const std::string text = parameters.read_string_attribute("toml");
    const std::string marker = "gamma' = ";
    const std::size_t line = text.find("# derived");
    const std::size_t at = line == std::string::npos ? line : text.find(marker, line);
    if (at != std::string::npos) {
      const char* first = text.data() + at + marker.size();
      const char* last = text.data() + text.size();
      double v = 0.0;
      const auto [end, ec] = std::from_chars(first, last, v);
      if (ec == std::errc() && end != first && std::isfinite(v)) {
        source = "/parameters toml, derived line";
        return v;
      }
    }
  }
  throw core::ConfigError(where(f, "/parameters") +
                          ": no contact.gamma attribute and no \"# derived ..., gamma' = \" "
                          "line in the toml attribute; cannot compute F = <f>/gamma");
}

std::vector<double> read_profile(const io::H5Group& profiles, std::string_view name) {
  return profiles.open_group(name).read_doubles("value");
}

}  // namespace

RunData read_run(const io::H5File& file) {
  RunData r;
  r.file = file.path();
  const io::H5Group root = file.root();
  if (!root.has("observables") || !root.open_group("observables").has("delta"))
    throw core::ConfigError(where(file, "/observables/delta") +
                            " is missing: a run without a piston has no dilation to reduce");
  const io::H5Group obs = root.open_group("observables");
  {
    const io::H5Group delta = obs.open_group("delta");
    r.time = delta.read_doubles("time");
    r.delta = delta.read_doubles("value");
    require_finite(r.time, file, "/observables/delta/time");
    require_finite(r.delta, file, "/observables/delta/value");
    if (r.time.size() != r.delta.size())
      throw core::ConfigError(where(file, "/observables/delta") + ": time and value differ in length");
    const std::size_t n = uniform_length(r.time, file, "/observables/delta");
    r.time.resize(n);
    r.delta.resize(n);
    if (n < 2)
      throw core::ConfigError(where(file, "/observables/delta") + ": " + std::to_string(n) +
                              " samples; nothing to reduce");
    r.sample_dt = (r.time.back() - r.time.front()) / static_cast<double>(n - 1);
  }
  if (obs.has("piston_y")) {
    const io::H5Group py = obs.open_group("piston_y");
    r.piston_time = py.read_doubles("time");
    r.piston_y = py.read_doubles("value");
    require_finite(r.piston_time, file, "/observables/piston_y/time");
    require_finite(r.piston_y, file, "/observables/piston_y/value");
    const std::size_t n = std::min(r.piston_time.size(), r.piston_y.size());
    r.piston_time.resize(n);
    r.piston_y.resize(n);
  }
  if (obs.has("profiles")) {
    const io::H5Group p = obs.open_group("profiles");
    if (p.has("vx") && p.has("area_fraction") && p.has("granular_temperature")) {
      r.y = p.open_group("vx").read_doubles("y");
      r.vx = read_profile(p, "vx");
      r.phi = read_profile(p, "area_fraction");
      r.temperature = read_profile(p, "granular_temperature");
      for (const auto& [name, values] : {std::pair{"vx/y", &r.y}, {"vx/value", &r.vx},
                                         {"area_fraction/value", &r.phi},
                                         {"granular_temperature/value", &r.temperature}}) {
        const std::string dataset = "/observables/profiles/" + std::string(name);
        require_finite(*values, file, dataset);
        if (values->size() != r.y.size())
          throw core::ConfigError(where(file, dataset) + " has " + std::to_string(values->size()) +
                                  " bins, /observables/profiles/vx/y " + std::to_string(r.y.size()) +
                                  ": expected one value per bin (damaged file?)");
      }
    }
  }
  r.rest_height = attribute_or(obs, "rest_height", kNaN);
  if (obs.has_attribute("rest_height"))
    checked(r.rest_height, file, "/observables rest_height", core::bounds::finite);
  const io::H5Group parameters = root.open_group("parameters");
  namespace bounds = core::bounds;
  r.gamma = checked(read_gamma(file, parameters, r.gamma_source), file, "/parameters/contact gamma",
                    bounds::non_negative);
  r.sigma = checked(section_attribute(parameters, "grains", "sigma1", 1.0), file, "/parameters/grains sigma1",
                    bounds::positive);
  r.g = checked(section_attribute(parameters, "gravity", "g", 1.0), file, "/parameters/gravity g",
                bounds::non_negative);
  r.U = checked(section_attribute(parameters, "shear", "U", 0.0), file, "/parameters/shear U",
                bounds::non_negative);
  r.ramp = root.has("ramp");
  r.wall_band = 0.5 * checked(section_attribute(parameters, "walls", "d_max", 2.0), file,
                              "/parameters/walls d_max", bounds::positive);
  // The engine records the effective start (run.profile_start may be left to its default,
  // half the duration); older files only have the scene key.
  r.profile_start = checked(attribute_or(obs, "profile_start",
                                         section_attribute(parameters, "run", "profile_start", 0.0)),
                            file, "/observables profile_start", bounds::finite);
  return r;
}

Reduction reduce(const RunData& run, const ReductionOptions& o) {
  Reduction r;
  const std::vector<double>& t = run.time;
  const std::vector<double>& delta = run.delta;
  auto warn = [&r](std::string text) { r.warnings.push_back(std::move(text)); };
  if (run.ramp)
    warn("a shear.ramp run: U changes during it, so the steady state, spectrum and profiles below mix "
         "its plateaus; each plateau's <delta> is in /ramp (docs/hysteresis.md)");

  // --- steady state -----------------------------------------------------------------------
  r.mser = mser(delta, 5);
  std::size_t start = r.mser.truncation;
  if (o.transient) {
    r.transient_method = "given";
    const auto it = std::lower_bound(t.begin(), t.end(), *o.transient);
    start = static_cast<std::size_t>(it - t.begin());
    if (start + 16 > t.size())
      throw core::ConfigError("--transient = " + format_double(*o.transient) +
                              ": expected a time at least 16 samples before the end of the run (t = " +
                              format_double(t.back()) + ")");
  } else {
    r.transient_method = "MSER-5";
    if (r.mser.at_limit)
      warn("MSER-5 puts the end of the transient at its half-way limit (t = " +
           short_number(t[start]) +
           "): the run may not have reached a steady state; run longer or give --transient");
  }
  r.steady = steady_mean(delta, start);
  r.transient_end = t[start];
  r.steady_duration = static_cast<double>(r.steady.samples) * run.sample_dt;
  const SteadyMean& s = r.steady;
  const double dt = run.sample_dt;

  if (s.n_effective < o.min_effective)
    warn("run too short: the steady part is worth " + short_number(s.n_effective) +
         " effective samples (< " + short_number(o.min_effective) +
         ", --min-effective); the error bar is itself uncertain by ~" +
         short_number(100.0 / std::sqrt(2.0 * std::max(s.n_effective, 1.0))) + "%");
  const double rel = s.mean != 0.0 ? s.error / std::fabs(s.mean) : kNaN;
  if (!(rel <= o.rel_error)) {
    const double factor = std::isfinite(rel) ? (rel / o.rel_error) * (rel / o.rel_error) : kNaN;
    warn("run too short for --rel-error " + short_number(o.rel_error) + ": <delta> = " +
         short_number(s.mean) + " +- " + short_number(s.error) + " (" + short_number(100.0 * rel) +
         "%); the steady part (" + short_number(r.steady_duration) + " time) would have to be ~" +
         short_number(factor) + "x as long");
  }
  if (!s.blocks.plateau)
    warn("block averaging found no plateau (blocks too short for tau_int ~ " +
         short_number(s.autocorrelation.tau_int * dt) + " time): the error bar is a lower bound");
  if (!s.autocorrelation.window_found)
    warn("Sokal's window W >= 5 tau_int was not reached within half the steady part: tau_int "
         "is a lower bound");
  const double tau_error = s.autocorrelation.error_of_mean;
  if (s.error > 0.0 && tau_error > 0.0 &&
      (tau_error / s.error > 1.5 || s.error / tau_error > 1.5))
    warn("the two error estimates of <delta> disagree by more than 1.5x: block averaging " +
         short_number(s.error) + ", 2 tau_int " + short_number(tau_error) +
         " (a drift or a too-short run)");

  // --- spectrum ---------------------------------------------------------------------------
  std::vector<double> fluctuation(delta.begin() + static_cast<std::ptrdiff_t>(start), delta.end());
  for (double& v : fluctuation) v -= s.mean;
  r.psd = welch_psd(fluctuation, dt,
                    WelchOptions{static_cast<std::size_t>(o.welch_segments), o.welch_overlap});
  const double nyquist = r.psd.nyquist();
  r.f_max = o.f_max.value_or(nyquist);
  if (r.f_max > nyquist * (1.0 + 1e-12) || r.f_max < 4.0 * r.psd.resolution())
    throw core::ConfigError("--f-max = " + format_double(r.f_max) + ": expected a number in [" +
                            format_double(4.0 * r.psd.resolution()) + ", " + format_double(nyquist) +
                            "] (4 spectral bins up to the Nyquist frequency of the sampling)");
  r.f_mean = mean_frequency(r.psd, r.f_max);
  r.f_mean_half = mean_frequency(r.psd, 0.5 * r.f_max);
  r.f_mean_quarter = mean_frequency(r.psd, 0.25 * r.f_max);
  r.f_peak = peak_frequency(r.psd);
  if (r.f_peak < 1.5 * r.psd.resolution())
    warn("the spectrum peaks at its lowest bins (f_peak = " + short_number(r.f_peak) +
         ", resolution " + short_number(r.psd.resolution()) +
         "): the Welch segments are too short to resolve the slowest motion");
  if (std::fabs(r.f_mean_half - r.f_mean) > 0.2 * std::fabs(r.f_mean))
    warn("<f> depends on f_max: " + short_number(r.f_mean) + " at f_max = " + short_number(r.f_max) +
         ", " + short_number(r.f_mean_half) + " at f_max/2");
  if (run.gamma > 0.0) {
    r.F = r.f_mean / run.gamma;
    r.x = std::sqrt(run.g / run.sigma) / run.gamma;
  } else {
    r.F = r.x = kNaN;
    warn("gamma' = 0: F = <f>/gamma and x = sqrt(g/sigma)/gamma are undefined");
  }

  // --- profiles ---------------------------------------------------------------------------
  r.has_profiles = !run.y.empty();
  r.layer.phi = r.layer.phi_bulk = r.layer.temperature = kNaN;
  if (!r.has_profiles) {
    warn("the run has no /observables/profiles: no dilated layer");
    return r;
  }
  if (run.profile_start < r.transient_end)
    warn("the profiles are averaged from t = " + short_number(run.profile_start) +
         " (run.profile_start), before the end of the transient (t = " +
         short_number(r.transient_end) + "): rerun with run.profile_start >= " +
         short_number(r.transient_end) + " for steady profiles");
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < run.piston_time.size(); ++i)
    if (run.piston_time[i] >= run.profile_start) {
      sum += run.piston_y[i];
      ++count;
    }
  r.layer_top = count > 0 ? sum / static_cast<double>(count) : run.rest_height + s.mean;
  if (!(run.U > 0.0)) {
    warn("shear.U = " + format_double(run.U) + ": no flowing layer to measure");
    return r;
  }
  r.layer = dilated_layer(ProfileView{run.y, run.vx, run.phi, run.temperature},
                          LayerGeometry{run.U, r.layer_top, run.wall_band, o.layer_threshold});
  if (!r.layer.found)
    warn("no flowing layer: v_x < " + short_number(o.layer_threshold) +
         " U right under the piston (thickness 0)");
  else if (r.layer.whole_packing)
    warn("v_x >= " + short_number(o.layer_threshold) +
         " U down to the floor: the whole packing flows, the layer is the whole height");
  if (r.layer.found && !std::isfinite(r.layer.phi))
    warn("the dilated layer is thinner than a profile bin: its phi is undefined (more "
         "run.profile_bins)");
  return r;
}

namespace {

/// Every scalar result: its name (attribute of /reduction, key of --json), unit, meaning.
struct ScalarSpec {
  std::string_view name, unit, description;
};
constexpr ScalarSpec kScalars[] = {
    {"mean_delta", "sigma1", "<delta> over the steady part"},
    {"mean_delta_error", "sigma1", "error of <delta>: block averaging at the Lee-Needs-Towler plateau"},
    {"mean_delta_error_tau", "sigma1", "error of <delta> from tau_int: sqrt(C(0) 2 tau_int / n)"},
    {"n_effective", "1", "effective independent samples: s^2 / error^2 (at most n)"},
    {"transient_end", "time", "time of the first steady sample (MSER-5 or given)"},
    {"steady_duration", "time", "length of the steady part"},
    {"steady_samples", "1", "samples in the steady part"},
    {"tau_int", "time", "integrated autocorrelation time of delta, Sokal window (c = 5)"},
    {"tau_int_error", "time", "Madras-Sokal error of tau_int"},
    {"sokal_window", "time", "Sokal's window W"},
    {"block_length", "time", "length of the blocks at the chosen blocking level"},
    {"blocks", "1", "number of blocks at the chosen blocking level"},
    {"f_peak", "1/time", "frequency of the largest S(f), f > 0"},
    {"f_mean", "1/time", "<f> = int f S df / int S df over (0, f_max]"},
    {"f_max", "1/time", "upper end of <f>'s integral"},
    {"f_mean_at_half_fmax", "1/time", "<f> over (0, f_max/2]"},
    {"f_mean_at_quarter_fmax", "1/time", "<f> over (0, f_max/4]"},
    {"f_nyquist", "1/time", "Nyquist frequency of the sampling"},
    {"f_resolution", "1/time", "spectral resolution 1/(M dt)"},
    {"welch_segment_length", "1", "Welch segment length M [samples]"},
    {"welch_segment_count", "1", "Welch segments used"},
    {"gamma", "1/time", "gamma' of the run"},
    {"sigma", "sigma1", "sigma of x: grains.sigma1"},
    {"g", "g", "gravity.g"},
    {"U", "sigma1/time", "shear.U"},
    {"F", "1", "F = <f>/gamma (paper Eq. 5)"},
    {"x", "1", "x = sqrt(g/sigma)/gamma"},
    {"dilated_layer_thickness", "sigma1", "h = Y - y_b of the flowing layer v_x >= threshold U"},
    {"dilated_layer_bottom", "sigma1", "y_b, where v_x falls below threshold U"},
    {"dilated_layer_top", "sigma1", "Y, mean piston line over the profiles' window"},
    {"dilated_layer_phi", "1", "mean area fraction over [y_b, Y - d_max/2]"},
    {"bulk_phi", "1", "mean area fraction over [d_max/2, y_b)"},
    {"dilated_layer_temperature", "m g sigma1", "mean granular temperature over the layer"},
};

std::string join_lines(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) {
    if (!s.empty()) s.push_back('\n');
    s.append(l);
  }
  return s;
}

std::string tool_version() {
  std::string v(core::build_info::version);
  v.append(" (").append(core::build_info::git_hash).append(")");
  return v;
}

/// fsync of a file or folder; a failure means the data may not be on disk.
void sync_path(const std::filesystem::path& p, int flags) {
  const int fd = ::open(p.c_str(), flags);
  if (fd < 0) throw core::IoError(p.string() + ": cannot open to sync");
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw core::IoError(p.string() + ": fsync failed");
}

}  // namespace

double ReductionSummary::at(std::string_view name) const {
  for (const auto& s : scalars)
    if (s.name == name) return s.value;
  return kNaN;
}

std::string options_text(ReductionOptions options) {
  std::string s;
  for (const auto& f : core::fields_of(options)) {
    if (!s.empty()) s.push_back(' ');
    s.append(f.key).append("=").append(core::field_value_text(f));
  }
  return s;
}

ReductionSummary summarize(const RunData& run, const Reduction& r, const ReductionOptions& o) {
  const SteadyMean& s = r.steady;
  const double dt = run.sample_dt;
  const BlockLevel& level = s.blocks.levels[s.blocks.level];
  const double values[] = {s.mean,
                           s.error,
                           s.autocorrelation.error_of_mean,
                           s.n_effective,
                           r.transient_end,
                           r.steady_duration,
                           static_cast<double>(s.samples),
                           s.autocorrelation.tau_int * dt,
                           s.autocorrelation.tau_error * dt,
                           static_cast<double>(s.autocorrelation.window) * dt,
                           static_cast<double>(level.block_size) * dt,
                           static_cast<double>(level.blocks),
                           r.f_peak,
                           r.f_mean,
                           r.f_max,
                           r.f_mean_half,
                           r.f_mean_quarter,
                           r.psd.nyquist(),
                           r.psd.resolution(),
                           static_cast<double>(r.psd.segment_length),
                           static_cast<double>(r.psd.segment_count),
                           run.gamma,
                           run.sigma,
                           run.g,
                           run.U,
                           r.F,
                           r.x,
                           r.layer.thickness,
                           r.layer.found ? r.layer.bottom : kNaN,
                           r.has_profiles ? r.layer_top : kNaN,
                           r.layer.phi,
                           r.layer.phi_bulk,
                           r.layer.temperature};
  static_assert(std::size(values) == std::size(kScalars));
  ReductionSummary out;
  for (std::size_t i = 0; i < std::size(kScalars); ++i)
    out.scalars.push_back({std::string(kScalars[i].name), values[i], std::string(kScalars[i].unit),
                           std::string(kScalars[i].description)});
  out.warnings = r.warnings;
  out.transient_method = r.transient_method;
  out.options = options_text(o);
  out.tool_version = tool_version();
  return out;
}

void write_reduction(const std::filesystem::path& path, const RunData& run, const Reduction& r,
                     const ReductionOptions& o, std::string_view command_line) {
  const ReductionSummary summary = summarize(run, r, o);
  std::filesystem::path temporary = path;
  temporary += ".reducing";
  std::error_code ec;
  std::filesystem::copy_file(path, temporary, std::filesystem::copy_options::overwrite_existing, ec);
  if (ec)
    throw core::IoError(path.string() + ": cannot copy the run file to " + temporary.string() +
                        " for writing: " + ec.message());
  try {
    io::H5File file = io::H5File::open_read_write(temporary);
    const io::H5Group root = file.root();
    if (root.has("reduction")) root.remove("reduction");
    const io::H5Group g = root.create_group("reduction");
    g.attribute("schema", kReductionSchema);
    g.attribute("tool", "dilatancy-fit reduce");
    g.attribute("dilatancy_version", core::build_info::version);
    g.attribute("git_hash", core::build_info::git_hash);
    g.attribute("tool_version", summary.tool_version);
    g.attribute("command_line", command_line);
    g.attribute("options", summary.options);
    g.attribute("transient_method", summary.transient_method);
    g.attribute("gamma_source", run.gamma_source);
    g.attribute("mser_batch", static_cast<std::int64_t>(r.mser.batch));
    g.attribute("sokal_c", 5.0);
    g.attribute("welch_window", "hann (periodic)");
    g.attribute("welch_overlap", o.welch_overlap);
    g.attribute("welch_step", static_cast<std::int64_t>(r.psd.step));
    g.attribute("layer_threshold", o.layer_threshold);
    g.attribute("layer_wall_band", run.wall_band);
    g.attribute("warnings", join_lines(summary.warnings));
    g.attribute("warning_count", static_cast<std::int64_t>(summary.warnings.size()));
    std::string units;
    for (const auto& s : summary.scalars) {
      g.attribute(s.name, s.value);
      units.append(s.name).append(": ").append(s.unit).append("\n");
    }
    g.attribute("scalar_units", units);

    const io::H5Group spectrum = g.create_group("spectrum");
    spectrum.write("frequency", r.psd.frequency, {"1/time", "f_k = k / (M dt), k = 0 .. M/2"});
    spectrum.write("density", r.psd.density,
                   {"sigma1^2*time", "one-sided Welch PSD of delta(t) - <delta>, Hann window"});
    const io::H5Group blocking = g.create_group("blocking");
    std::vector<std::int64_t> sizes;
    std::vector<double> errors, error_errors;
    for (const auto& l : r.steady.blocks.levels) {
      sizes.push_back(static_cast<std::int64_t>(l.block_size));
      errors.push_back(l.error);
      error_errors.push_back(l.error_of_error);
    }
    blocking.write("block_size", sizes, {"1", "samples per block at each blocking level"});
    blocking.write("error", errors, {"sigma1", "error of <delta> estimated with these blocks"});
    blocking.write("error_of_error", error_errors, {"sigma1", "scatter of that estimate"});
    blocking.attribute("chosen_level", static_cast<std::int64_t>(r.steady.blocks.level));
    blocking.attribute("plateau", static_cast<std::int64_t>(r.steady.blocks.plateau));
    const io::H5Group m = g.create_group("mser");
    std::vector<double> cut(r.mser.statistic.size());
    for (std::size_t d = 0; d < cut.size(); ++d) cut[d] = run.time[d * r.mser.batch];
    m.write("truncation_time", cut, {"time", "time of the first kept sample for truncation d"});
    m.write("statistic", r.mser.statistic,
            {"sigma1^2", "MSER-5(d) = sum_{j>=d} (Z_j - Zbar_d)^2 / (n_b - d)^2"});
    m.attribute("at_limit", static_cast<std::int64_t>(r.mser.at_limit));
    file.close();
    sync_path(temporary, O_RDONLY);
    std::filesystem::rename(temporary, path, ec);
    if (ec) throw core::IoError(path.string() + ": cannot move the reduced file into place: " + ec.message());
    const std::filesystem::path folder = path.has_parent_path() ? path.parent_path() : ".";
    sync_path(folder, O_RDONLY | O_DIRECTORY);
  } catch (...) {
    std::filesystem::remove(temporary, ec);
    throw;
  }
}

std::optional<ReductionSummary> read_summary(const io::H5File& file) {
  const io::H5Group root = file.root();
  if (!root.has("reduction")) return std::nullopt;
  const io::H5Group g = root.open_group("reduction");
  if (!g.has_attribute("schema") || g.read_string_attribute("schema") != kReductionSchema)
    throw core::ConfigError(where(file, "/reduction") + " is not a " + std::string(kReductionSchema) +
                            " group; remove it or pass --force");
  ReductionSummary s;
  for (const auto& spec : kScalars)
    s.scalars.push_back({std::string(spec.name), attribute_or(g, spec.name, kNaN),
                         std::string(spec.unit), std::string(spec.description)});
  const std::string warnings = g.read_string_attribute("warnings");
  for (std::size_t at = 0; at < warnings.size();) {
    const std::size_t end = std::min(warnings.find('\n', at), warnings.size());
    s.warnings.push_back(warnings.substr(at, end - at));
    at = end + 1;
  }
  s.transient_method = g.read_string_attribute("transient_method");
  s.options = g.read_string_attribute("options");
  s.tool_version = g.read_string_attribute("tool_version");
  return s;
}

}  // namespace dilatancy::fit
