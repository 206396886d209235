#pragma once
/// Data reduction of one run file (SPEC §3; docs/reduction.md): the steady-state ⟨δ⟩ with its
/// error bar, the spectrum S(f) of δ(t) − ⟨δ⟩ with ⟨f⟩, F = ⟨f⟩/γ and x = sqrt(g/σ)/γ, and the
/// dilated layer from the profiles. The results go back into the run file as /reduction, so
/// that nothing is computed twice:
///
///   const RunData run = read_run(io::open_run_for_reading(path));
///   const Reduction r = reduce(run, options);
///   write_reduction(path, r, options, command_line);       // atomically, see below
///   ...later, without recomputing:
///   const ReductionSummary s = read_summary(path);
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dilatancy/core/parameter.hpp"
#include "dilatancy/fit/dilated_layer.hpp"
#include "dilatancy/fit/spectrum.hpp"
#include "dilatancy/fit/steady_state.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::fit {

/// The `schema` attribute of /reduction; readers check it.
inline constexpr std::string_view kReductionSchema = "dilatancy.reduction/1";

/// The reduction's own parameters (flags of `dilatancy-fit reduce`, attributes of /reduction).
struct ReductionOptions {
  std::optional<double> transient;  // T: the steady part is t ≥ T [time]; unset: MSER-5
  double rel_error = 0.05;          // warn when error/|⟨δ⟩| exceeds this
  double min_effective = 20.0;      // warn when fewer effective samples than this
  std::optional<double> f_max;      // upper end of ⟨f⟩'s integral [1/time]; unset: Nyquist
  std::int64_t welch_segments = 8;  // K segments of the steady part
  double welch_overlap = 0.5;       // their overlap
  double layer_threshold = 0.1;     // θ of the flowing layer, v_x ≥ θ U
};
template <class Field>
void describe(ReductionOptions& o, Field&& field) {
  field("transient", o.transient, "end of the transient T [time] (default: MSER-5)",
        core::bounds::non_negative);
  field("rel_error", o.rel_error, "relative error of <delta> above which the run is too short",
        core::bounds::positive);
  field("min_effective", o.min_effective,
        "effective samples below which the run is too short", core::bounds::positive);
  field("f_max", o.f_max, "upper frequency of <f> (default: Nyquist) [1/time]",
        core::bounds::positive);
  field("welch_segments", o.welch_segments, "Welch segments of the steady part",
        core::Bound{1.0, 1e4, false, false, "an integer in [1, 10000]"});
  field("welch_overlap", o.welch_overlap, "overlap of the Welch segments",
        core::Bound{0.0, 0.9, false, false, "a number in [0, 0.9]"});
  field("layer_threshold", o.layer_threshold, "flowing layer: v_x >= threshold * U",
        core::Bound{0.0, 1.0, true, true, "a number in (0, 1)"});
}

/// What the reduction needs from a run file.
struct RunData {
  std::filesystem::path file;
  std::vector<double> time, delta;           // /observables/delta [time], [σ1]
  std::vector<double> piston_time, piston_y; // /observables/piston_y
  std::vector<double> y, vx, phi, temperature;  // /observables/profiles (empty when absent)
  double sample_dt = 0.0;      // [time]
  double gamma = 0.0;          // γ' [1/time]
  std::string gamma_source;    // where γ' was read
  double sigma = 1.0;          // grains.sigma1 [σ1]
  double g = 1.0;              // gravity.g
  double U = 0.0;              // shear.U [σ1/time]
  bool ramp = false;           // a shear.ramp run: U changes during it (/ramp has the plateaus)
  double wall_band = 1.0;      // walls.d_max / 2 [σ1]
  double profile_start = 0.0;  // run.profile_start [time]
  double rest_height = 0.0;    // L_y(0) [σ1]
};

/// Reads a run file opened by io::open_run_for_reading. ConfigError naming the file and the
/// missing object when the run has no δ(t) (no piston) or γ' cannot be found; a sample
/// interval that changes inside δ(t) is refused too (a trailing shorter interval, the engine's
/// sample at the last step, is dropped).
[[nodiscard]] RunData read_run(const io::H5File& file);

struct Reduction {
  // Steady state.
  std::string transient_method;  // "MSER-5" or "given"
  double transient_end = 0.0;    // [time]: time of the first steady sample
  MserResult mser;               // also computed when T is given, for the picture
  SteadyMean steady;
  double steady_duration = 0.0;  // [time]
  // Spectrum of δ(t) − ⟨δ⟩ over the steady part.
  PowerSpectrum psd;
  double f_peak = 0.0, f_mean = 0.0, f_max = 0.0;
  double f_mean_half = 0.0, f_mean_quarter = 0.0;  // ⟨f⟩ with f_max/2 and f_max/4
  double F = 0.0, x = 0.0;                         // ⟨f⟩/γ, sqrt(g/σ)/γ
  // Profiles.
  bool has_profiles = false;
  double layer_top = 0.0;  // Y over t ≥ run.profile_start [σ1]
  DilatedLayer layer;
  std::vector<std::string> warnings;
};

/// The whole reduction of a run. ConfigError for options the run cannot honour (T past the
/// end, f_max above Nyquist, too few samples).
[[nodiscard]] Reduction reduce(const RunData& run, const ReductionOptions& options);

/// One scalar result: an attribute of /reduction, a key of the --json object.
struct Scalar {
  std::string name;
  double value = 0.0;
  std::string unit;
  std::string description;
};

/// The reduction's results as they are stored and printed.
struct ReductionSummary {
  std::vector<Scalar> scalars;        // in print order
  std::vector<std::string> warnings;
  std::string transient_method;
  std::string options;                // canonical "key=value ..." of the ReductionOptions
  std::string tool_version;           // "0.1.0 (githash)" of the tool that wrote it
  [[nodiscard]] double at(std::string_view name) const;  // NaN when absent
};

[[nodiscard]] ReductionSummary summarize(const RunData& run, const Reduction& r,
                                         const ReductionOptions& options);

/// "key=value ..." of every option (unset optionals: "key="), as stored in /reduction `options`.
[[nodiscard]] std::string options_text(ReductionOptions options);

/// Writes /reduction into the run file `path`, replacing an earlier one. The file is copied,
/// the copy written and fsynced, then renamed over `path`: a kill at any moment leaves the run
/// file either as it was or with the complete new /reduction, never damaged.
void write_reduction(const std::filesystem::path& path, const RunData& run, const Reduction& r,
                     const ReductionOptions& options, std::string_view command_line);

/// The stored /reduction of a run file, or nothing when it has none. ConfigError when the
/// group is there but not a /reduction this tool understands.
[[nodiscard]] std::optional<ReductionSummary> read_summary(const io::H5File& file);

}  // namespace dilatancy::fit
