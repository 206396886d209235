#pragma once
/// The output file of one disk-simulation run, in the H5MD 1.1 layout (docs/output.md):
///
///   /h5md                      version = [1, 1]; author/name; creator/{name, version}
///   /parameters                the resolved scene: one attribute per key, `toml` = its text
///   /provenance                tool, schema, version, git hash, build type, command line, seed
///   /observables/NAME/{step,time,value}       one time series per observable
///   /observables/profiles/NAME/{y,value}      time-averaged profiles across y
///   /particles/grains/{position,velocity}/{step,time,value}  snapshots, value [frames][N][2]
///   /particles/grains/box      dimension = 2, boundary = [periodic, none], edges/{step,time,value}
///   /particles/grains/{species,radius}        per-grain constants, written once
///   /ramp/{U,direction,t_start,t_end,mean_delta,mean_delta_error,samples}  shear.ramp runs only
///
/// Lifecycle. The file lives as NAME.partial while the run is in progress, and finish() writes
/// `complete = 1` at the root and renames it to NAME, so a reader can never mistake a killed
/// run for a finished one. Samples and snapshots are buffered in memory and reach the disk only
/// in flush() (call it at each checkpoint; finish() calls it). The file is opened and closed
/// inside each flush, so a kill between flushes — nearly all of a run — cannot damage it; a
/// kill during a flush can, and then the resume refuses the file (ConfigError) rather than
/// continue from a wrong state.
///
/// Resume, bitwise:
///   run.flush();                                        // at a checkpoint, before writing it
///   for (const auto& [key, n] : run.flushed_lengths()) ckpt.integers["run_file/" + key] = n;
///   write_checkpoint(path, ckpt);
///   ...after a kill:
///   RunFile::Lengths keep;   // the "run_file/" entries of read_checkpoint(path).integers
///   RunFile run = RunFile::open_for_resume(RunFile::partial_path_for(out), keep, cmd);
/// open_for_resume() cuts every dataset back to the lengths recorded at the checkpoint, so the
/// datasets of a resumed run end bit for bit equal to those of an uninterrupted one (the HDF5
/// byte layout of the file may differ; its contents do not).
///
/// Nothing non-finite is ever written: append(), write_snapshot(), write_profile() and
/// set_summary() throw core::NumericalError naming the quantity, the time and the value.
#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dilatancy/core/fields.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::io {

/// The `schema` attribute of a run file's root; readers check it.
inline constexpr std::string_view kRunSchema = "dilatancy.run/1";

/// One table of the resolved scene, stored as attributes of /parameters/NAME (of /parameters
/// itself when `name` is empty).
struct ParameterSection {
  std::string name;        // e.g. "contact"
  core::FieldList fields;  // references into the live configuration, read at create()
};

/// What a run file records about the run before its first sample.
struct RunHeader {
  std::string tool = "dilatancy-sim";
  std::string author = "unknown";  // H5MD /h5md/author/name
  std::string command_line;
  std::int64_t seed = 0;
  std::string scene_toml;  // the resolved scene as TOML text (/parameters attribute `toml`)
  std::vector<ParameterSection> parameters;
};

/// Handle of one time series of a RunFile, returned by add_series().
struct SeriesId {
  std::size_t index = 0;
};

class RunFile {
 public:
  /// Samples per series ("observables/NAME") and snapshot frames ("particles/grains") on disk.
  using Lengths = std::map<std::string, std::int64_t>;

  /// Starts a run file for `final_path`: writes NAME.partial (a stale NAME or NAME.partial of
  /// an earlier run is removed first) with the header, parameters and provenance.
  static RunFile create(const std::filesystem::path& final_path, const RunHeader& header);

  /// Reopens the NAME.partial of a killed run and cuts every series and snapshot dataset back
  /// to `keep` (missing keys: 0). Refuses, with ConfigError naming the file, a file that is not
  /// a run file, is damaged, or holds fewer samples than `keep`. `command_line` is appended to
  /// /provenance `resume_command_lines`. Series and grains already in the file are known again:
  /// add_series() and set_grains() return/accept them as after create().
  static RunFile open_for_resume(const std::filesystem::path& partial_path, const Lengths& keep,
                                 std::string_view command_line = {});

  /// NAME.partial for NAME.
  [[nodiscard]] static std::filesystem::path partial_path_for(const std::filesystem::path& path);

  RunFile(RunFile&&) noexcept = default;
  RunFile& operator=(RunFile&&) noexcept = default;
  RunFile(const RunFile&) = delete;
  RunFile& operator=(const RunFile&) = delete;
  /// Writes nothing: the file stays NAME.partial with what the last flush() put there, exactly
  /// as after a kill (call flush() first to keep the samples since, e.g. for a failed run).
  ~RunFile() = default;

  /// Declares the series /observables/NAME; the same name again returns the same id (and must
  /// have the same unit). `unit` as in DatasetInfo, e.g. "sigma1", "m*g*sigma1".
  SeriesId add_series(std::string_view name, std::string_view unit, std::string_view description);

  /// One sample; amortised O(1), buffered until flush(). Throws NumericalError, naming the
  /// series, step, time and value, if time or value is not finite.
  void append(SeriesId series, std::int64_t step, double time, double value);

  /// The per-grain constants, before the first snapshot. On a resumed file they must agree
  /// with what is stored.
  void set_grains(std::span<const double> radius, std::span<const std::uint8_t> species);

  /// One snapshot frame. `position` and `velocity` are state::Coords layout (2N numbers,
  /// x block then y block) and are stored as value[frame][i] = (x_i, y_i). `box_edges` is
  /// (L_x, current top y) [σ1]. Buffered until flush().
  void write_snapshot(std::int64_t step, double time, std::span<const double> position,
                      std::span<const double> velocity, std::span<const double, 2> box_edges);

  /// A time-averaged profile at bin centres `y` [σ1], /observables/profiles/NAME/{y,value};
  /// written at the next flush(), replacing an earlier profile of the same name.
  void write_profile(std::string_view name, std::span<const double> y,
                     std::span<const double> values, std::string_view unit,
                     std::string_view description);

  /// One column of a result table (write_results).
  struct ResultColumn {
    std::string name;
    std::vector<double> values;
    std::string unit, description;
  };
  /// A table of results (e.g. the plateaus of shear.ramp) as /NAME/COLUMN datasets of equal
  /// length, at the next flush(), replacing an earlier table of the same name. Throws
  /// NumericalError for a non-finite value, naming the table, column and row.
  void write_results(std::string_view name, std::vector<ResultColumn> columns);

  /// A scalar result (e.g. mean_delta) as an attribute of /observables, at the next flush().
  void set_summary(std::string_view key, double value);

  /// Writes everything buffered, then closes the file so that it is consistent on disk.
  void flush();

  /// What flush() has put on disk, for the checkpoint (see the header comment).
  [[nodiscard]] const Lengths& flushed_lengths() const noexcept { return flushed_; }

  /// Flushes, marks the file complete and renames NAME.partial to NAME. Nothing may be
  /// written afterwards.
  void finish();

  [[nodiscard]] const std::filesystem::path& final_path() const noexcept { return final_; }
  [[nodiscard]] const std::filesystem::path& partial_path() const noexcept { return partial_; }

 private:
  struct Series {
    std::string name, unit, description;
    bool on_disk = false;
    std::vector<std::int64_t> step;
    std::vector<double> time, value;
  };
  struct Profile {
    std::string name, unit, description;
    std::vector<double> y, value;
  };

  RunFile(std::filesystem::path final_path, std::filesystem::path partial_path)
      : final_(std::move(final_path)), partial_(std::move(partial_path)) {}
  void require_open(std::string_view what) const;
  void flush_series(const H5Group& observables);
  void flush_snapshots(const H5Group& root);

  std::filesystem::path final_;
  std::filesystem::path partial_;
  bool finished_ = false;
  bool completing_ = false;  // finish(): the last flush writes complete = 1
  std::vector<Series> series_;
  std::map<std::string, std::size_t, std::less<>> series_index_;
  // Snapshots: per-grain constants, then the frames since the last flush.
  std::vector<double> radius_;
  std::vector<std::uint8_t> species_;
  bool grains_on_disk_ = false;
  std::vector<std::int64_t> frame_step_;
  std::vector<double> frame_time_, frame_position_, frame_velocity_, frame_edges_;
  std::vector<Profile> profiles_;
  std::vector<std::pair<std::string, std::vector<ResultColumn>>> results_;
  std::map<std::string, double> summaries_;
  Lengths flushed_;
};

/// Opens a run file for reading. Refuses, with ConfigError naming the file, anything that is
/// not a run file, and a run without `complete = 1` unless `allow_incomplete` (which also
/// falls back to NAME.partial when NAME does not exist).
[[nodiscard]] H5File open_run_for_reading(const std::filesystem::path& path,
                                          bool allow_incomplete = false);

}  // namespace dilatancy::io
