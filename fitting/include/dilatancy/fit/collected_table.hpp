#pragma once
/// The collected table of a sweep: one row per run (one (U, γ', law, seed) point), the input
/// of U_c(γ) and of the NLopt fits (issue 7). `dilatancy-fit collect DIR` writes it as HDF5
/// (group /points, one 1-D dataset per column, plus attributes) and as CSV with the same
/// columns; `read_collected_table` is the one reader every consumer uses (docs/reduction.md §7).
///
/// HDF5 layout (schema "dilatancy.collected/1"):
///   /            attributes: schema, tool_version, created_by (command line), sweep_dir, and
///                the common provenance (tool, dilatancy_version, git_hash, command_line)
///   /points      datasets, all of length rows(): the numeric columns below (float64; `seed`,
///                `N` and `warning_count` int64), `law`, `file` and `reduction_options` as
///                variable-length UTF-8 strings; every dataset has `unit` and `description`
///                attributes. NaN marks a value the run does not define (e.g. φ without
///                profiles); it is documented per column and printed as null / "nan".
///   /uc          U_c(γ') per distinct (law, γ') (issue 6), datasets of length uc.size():
///                gamma, law (string), U_c, U_c_error, method (string), bracketed (int64: 1 when
///                ⟨δ⟩ = threshold was bracketed by data, 0 when extrapolated), estimated (int64),
///                threshold, U_below, U_above, delta_below, delta_above, delta_below_error,
///                delta_above_error, points (int64), warning (string)
///
/// The CSV file holds /points only: a header row of the column names, then one row per point;
/// doubles in their shortest round-trip form (so the CSV is bit for bit the HDF5), "nan" for
/// undefined, strings quoted as RFC 4180 when they hold a comma, a quote or a line break.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace dilatancy::core {
class JsonWriter;
}

namespace dilatancy::fit {

inline constexpr std::string_view kCollectedSchema = "dilatancy.collected/1";

/// One run's results, copied from its /reduction and its scene attributes (/parameters).
struct CollectedPoint {
  double U = 0.0;                  // shear.U [σ1/time]
  double gamma = 0.0;              // contact γ' [1/time] (as the reduction resolved it)
  std::string law;                 // contact.law: "hooke" or "hertz"
  std::int64_t seed = 0;           // run.seed
  double mean_delta = 0.0;         // ⟨δ⟩ [σ1]
  double mean_delta_error = 0.0;   // its standard error [σ1]
  double n_effective = 0.0;        // effective samples behind ⟨δ⟩
  double f_mean = 0.0;             // ⟨f⟩ [1/time]
  double f_mean_error = 0.0;       // |⟨f⟩(f_max) − ⟨f⟩(f_max/2)|, a systematic bound [1/time]
  double F = 0.0;                  // ⟨f⟩/γ'
  double x = 0.0;                  // sqrt(g/σ)/γ'
  double phi = 0.0;                // φ of the dilated layer (NaN when the run has no profiles)
  double rest_height = 0.0;        // L_y(0) [σ1]
  double sigma = 1.0;              // σ of the theory: grains.sigma1 [σ1]
  double g = 1.0;                  // gravity.g
  double P = 0.0;                  // piston.P, the load pressure [m g/σ1]
  std::string file;                // the run file, relative to the sweep directory
  // Added by the collect helper (issue 6), after the lead's columns:
  double P0 = 0.0;                       // prepare.P0, the compression target [m g/σ1]
  std::int64_t N = 0;                    // grains.N
  double Lx = 0.0;                       // box.Lx [σ1]
  double f_peak = 0.0;                   // peak of S(f) [1/time]
  double f_max = 0.0;                    // upper end of ⟨f⟩'s integral [1/time]
  double layer_thickness = 0.0;          // dilated-layer thickness h [σ1] (NaN: no profiles)
  double transient_end = 0.0;            // start of the steady part [time]
  double steady_duration = 0.0;          // length of the steady part [time]
  std::int64_t warning_count = 0;        // warnings of the reduction (see the run's /reduction)
  std::string reduction_options;         // /reduction `options`, "key=value ..."
};

/// U_c(γ') of one (law, γ') group (docs/reduction.md §8). When `estimated` is false (fewer than
/// two distinct U, or no usable crossing) U_c and U_c_error are NaN and `warning` says why.
struct UcEstimate {
  double gamma = 0.0;
  double U_c = 0.0, U_c_error = 0.0;
  std::string method;   // e.g. "linear interpolation of <delta>(U) at sigma1"
  bool bracketed = false;
  // Added by the collect helper (issue 6):
  std::string law;
  bool estimated = false;
  double threshold = 1.0;                      // the ⟨δ⟩ level that defines U_c [σ1]
  double U_below = 0.0, U_above = 0.0;         // the two U the line goes through
  double delta_below = 0.0, delta_above = 0.0;  // ⟨δ⟩ there (seed-averaged) [σ1]
  double delta_below_error = 0.0, delta_above_error = 0.0;
  std::int64_t points = 0;                     // distinct U values of the group
  std::string warning;                         // empty, or why the estimate is doubtful/absent
};

struct CollectedTable {
  std::vector<CollectedPoint> points;
  std::vector<UcEstimate> uc;
  std::string tool_version, created_by, sweep_dir;
};

/// Writes `table` to `h5_path` (atomically: a temporary, then rename) and, when `csv_path`
/// is not empty, the same points as CSV with a header row (also atomically).
void write_collected_table(const CollectedTable& table, const std::filesystem::path& h5_path,
                           const std::filesystem::path& csv_path);

/// Reads a table written by write_collected_table. ConfigError naming the file and the
/// dataset for a file that is not such a table (wrong schema, missing or short column).
[[nodiscard]] CollectedTable read_collected_table(const std::filesystem::path& h5_path);

/// The names of the /points columns, in CSV order.
[[nodiscard]] std::vector<std::string_view> collected_column_names();

/// Every column of a point / of a U_c estimate as fields of the JSON object being written,
/// named as the datasets (NaN as null, bracketed and estimated as booleans).
void write_json_fields(core::JsonWriter& json, const CollectedPoint& point);
void write_json_fields(core::JsonWriter& json, const UcEstimate& estimate);

}  // namespace dilatancy::fit
