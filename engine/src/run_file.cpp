#include "dilatancy/io/run_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/io/checkpoint.hpp"

namespace dilatancy::io {

namespace {

constexpr std::string_view kTimeUnit = "sqrt(sigma1/g)";  // τ, the time unit of SPEC §1
constexpr std::string_view kPartialSuffix = ".partial";
// 4096 samples of 8 bytes: 32 KiB chunks, large enough for deflate, small enough that a
// flush rewrites little of a half-filled chunk.
constexpr std::uint64_t kSeriesChunk = 4096;
const std::string kGrains = "particles/grains";

std::string series_key(std::string_view name) { return "observables/" + std::string(name); }

void require_name(std::string_view what, std::string_view name) {
  if (name.empty() || name == "." || name == "profiles" || name.find('/') != std::string_view::npos)
    throw std::invalid_argument(std::string(what) + " name '" + std::string(name) +
                                "' must be non-empty, not 'profiles' and contain no '/'");
}

/// Creates group `name` with step/time/value datasets, value rows of shape `row_dims`.
void create_time_dependent(const H5Group& parent, std::string_view name,
                           std::vector<std::uint64_t> row_dims, std::uint64_t chunk_rows,
                           const DatasetInfo& value_info) {
  const H5Group g = parent.create_group(name);
  g.create_extendible("step", ElementType::i64, {}, chunk_rows, {"1", "integration step"});
  g.create_extendible("time", ElementType::f64, {}, chunk_rows, {kTimeUnit, "simulated time"});
  g.create_extendible("value", ElementType::f64, std::move(row_dims), chunk_rows, value_info);
}

/// Cuts group `name`'s step/time/value to `rows`, refusing a file that holds fewer.
void truncate_time_dependent(const H5Group& g, std::int64_t rows, const std::string& file) {
  for (const char* d : {"step", "time", "value"}) {
    const auto have = static_cast<std::int64_t>(g.dims(d).at(0));
    if (have < rows)
      throw core::ConfigError(file + ": '" + g.name() + "/" + d + "' holds " +
                              std::to_string(have) + " rows but the checkpoint recorded " +
                              std::to_string(rows) +
                              "; this run file does not belong to that checkpoint");
    g.resize_rows(d, static_cast<std::uint64_t>(rows));
  }
}

/// ConfigError unless `root` is a run file's root: its schema names the value found.
void require_run_schema(const H5Group& root, const std::string& file) {
  const std::string schema =
      root.has_attribute("schema") ? root.read_string_attribute("schema") : std::string();
  if (schema != kRunSchema)
    throw core::ConfigError(file + ": not a dilatancy run file (expected schema " +
                            std::string(kRunSchema) + ", found " +
                            (schema.empty() ? std::string("no schema attribute") : schema) + ")");
}

/// Removes a file being written unless keep() is called: the error path of a write.
class RemoveOnFailure {
 public:
  explicit RemoveOnFailure(std::filesystem::path file) : file_(std::move(file)) {}
  RemoveOnFailure(const RemoveOnFailure&) = delete;
  RemoveOnFailure& operator=(const RemoveOnFailure&) = delete;
  ~RemoveOnFailure() {
    std::error_code ec;
    if (!kept_) std::filesystem::remove(file_, ec);
  }
  void keep() noexcept { kept_ = true; }

 private:
  std::filesystem::path file_;
  bool kept_ = false;
};

/// Copies `from` over `to` with read() and write(), so that a full disk is reported as "No
/// space left on device": std::filesystem::copy_file reports a short sendfile() as
/// "Input/output error". IoError naming `to`, `what` and the system's reason.
void copy_contents(const std::filesystem::path& from, const std::filesystem::path& to,
                   std::string_view what) {
  const auto failed = [&](const std::filesystem::path& file) {
    return core::IoError(file.string() + ": " + std::string(what) + ": " + std::strerror(errno));
  };
  struct Descriptor {
    int fd;
    ~Descriptor() {
      if (fd >= 0) ::close(fd);
    }
  };
  const Descriptor in{::open(from.c_str(), O_RDONLY | O_CLOEXEC)};
  if (in.fd < 0) throw failed(from);
  Descriptor out{::open(to.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644)};
  if (out.fd < 0) throw failed(to);
  std::vector<char> buffer(1 << 20);
  for (;;) {
    const ssize_t got = ::read(in.fd, buffer.data(), buffer.size());
    if (got == 0) break;
    if (got < 0) {
      if (errno == EINTR) continue;
      throw failed(from);
    }
    for (ssize_t done = 0; done < got;) {
      const ssize_t put = ::write(out.fd, buffer.data() + done, static_cast<std::size_t>(got - done));
      if (put < 0) {
        if (errno == EINTR) continue;
        throw failed(to);
      }
      done += put;
    }
  }
  const int fd = out.fd;
  out.fd = -1;
  if (::close(fd) != 0) throw failed(to);
}

std::filesystem::path folder_of(const std::filesystem::path& file) {
  return file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
}

std::int64_t lookup(const RunFile::Lengths& keep, const std::string& key) {
  const auto it = keep.find(key);
  return it == keep.end() ? 0 : it->second;
}

}  // namespace

std::filesystem::path RunFile::partial_path_for(const std::filesystem::path& path) {
  return path.string() + std::string(kPartialSuffix);
}

RunFile RunFile::create(const std::filesystem::path& final_path, const RunHeader& header) {
  std::error_code ec;
  if (final_path.has_parent_path() && !std::filesystem::is_directory(final_path.parent_path(), ec))
    throw core::IoError(final_path.string() + ": folder " + final_path.parent_path().string() +
                        " does not exist");
  RunFile run(final_path, partial_path_for(final_path));
  // A finished file of an earlier run must not survive next to a new, unfinished one.
  std::filesystem::remove(run.final_, ec);
  std::filesystem::remove(run.partial_, ec);

  // A failed write (a full disk) leaves no half-written NAME.partial taking the space.
  RemoveOnFailure cleanup(run.partial_);
  H5File file = H5File::create(run.partial_);
  {
    const H5Group root = file.root();
    root.attribute("schema", kRunSchema);
    root.attribute("complete", std::int64_t{0});

    const H5Group h5md = root.create_group("h5md");
    const std::vector<std::int64_t> version{1, 1};
    h5md.attribute("version", std::span<const std::int64_t>(version));
    h5md.create_group("author").attribute("name", std::string_view(header.author));
    const H5Group creator = h5md.create_group("creator");
    creator.attribute("name", std::string_view("dilatancy"));
    creator.attribute("version", core::build_info::version);

    const H5Group parameters = root.create_group("parameters");
    parameters.attribute("toml", std::string_view(header.scene_toml));
    for (const auto& section : header.parameters) {
      if (section.name.empty()) parameters.attributes(section.fields);
      else parameters.create_group(section.name).attributes(section.fields);
    }

    const H5Group provenance = root.create_group("provenance");
    write_provenance(provenance, header.tool, kRunSchema, header.command_line);
    provenance.attribute("build_type", core::build_info::build_type);
    provenance.attribute("seed", header.seed);

    (void)root.create_group("observables");
    (void)root.create_group("particles");
  }
  file.close();
  cleanup.keep();
  return run;
}

RunFile RunFile::open_for_resume(const std::filesystem::path& partial_path, const Lengths& keep,
                                 std::string_view command_line) {
  const std::string p = partial_path.string();
  if (!p.ends_with(kPartialSuffix))
    throw core::ConfigError(p + ": a run is resumed from its NAME" + std::string(kPartialSuffix) +
                            " file");
  RunFile run(p.substr(0, p.size() - kPartialSuffix.size()), partial_path);
  // Cut back in a copy, as flush() writes (see there): a kill now leaves the partial intact.
  const std::filesystem::path staging = p + ".flush";
  std::error_code ec;
  std::filesystem::remove(staging, ec);  // a flush that was killed before its rename
  if (!std::filesystem::is_regular_file(partial_path, ec))
    throw core::ConfigError(p + ": no such file (nothing to resume)");
  // The partial itself is checked first, so that a refusal names it (not the staging copy).
  require_run_schema(H5File::open_read(partial_path).root(), p);
  RemoveOnFailure cleanup(staging);  // NAME.partial stays as it was
  copy_contents(partial_path, staging, "cannot stage the resume");
  H5File file = H5File::open_read_write(staging);
  file.name_in_messages(partial_path);  // refusals name the file the user knows, not the copy
  {
    const H5Group root = file.root();
    // A kill between finish()'s marker and its rename: the run continues, so it is not done.
    root.attribute("complete", std::int64_t{0});

    const H5Group observables = root.open_group("observables");
    for (const auto& name : observables.member_names()) {
      if (name == "profiles") continue;
      const H5Group g = observables.open_group(name);
      const std::string key = series_key(name);
      const std::int64_t rows = lookup(keep, key);
      truncate_time_dependent(g, rows, p);
      run.series_index_.emplace(name, run.series_.size());
      run.series_.push_back(Series{name, g.read_string_attribute("unit"),
                                   g.read_string_attribute("description"), true, {}, {}, {}});
      run.flushed_[key] = rows;
    }
    const H5Group particles = root.open_group("particles");
    if (particles.has("grains")) {
      const H5Group grains = particles.open_group("grains");
      run.radius_ = grains.read_doubles("radius");
      run.species_ = grains.read_bytes("species");
      run.grains_on_disk_ = true;
      const std::int64_t frames = lookup(keep, kGrains);
      truncate_time_dependent(grains.open_group("position"), frames, p);
      truncate_time_dependent(grains.open_group("velocity"), frames, p);
      truncate_time_dependent(grains.open_group("box").open_group("edges"), frames, p);
      run.flushed_[kGrains] = frames;
    }
    for (const auto& [key, rows] : keep)
      if (rows > 0 && !run.flushed_.contains(key))
        throw core::ConfigError(p + ": the checkpoint records " + std::to_string(rows) +
                                " rows of '" + key + "', which this run file does not have");

    const H5Group provenance = root.open_group("provenance");
    std::string resumes = provenance.has_attribute("resume_command_lines")
                              ? provenance.read_string_attribute("resume_command_lines")
                              : std::string();
    resumes += std::string(command_line) + "\n";
    provenance.attribute("resume_command_lines", std::string_view(resumes));
  }
  file.close();
  sync_to_disk(staging);
  std::filesystem::rename(staging, partial_path, ec);
  if (ec) throw core::IoError(p + ": cannot move the resumed file into place: " + ec.message());
  cleanup.keep();
  return run;
}

void RunFile::require_open(std::string_view what) const {
  if (finished_)
    throw std::logic_error(final_.string() + ": " + std::string(what) + " after finish()");
}

SeriesId RunFile::add_series(std::string_view name, std::string_view unit,
                             std::string_view description) {
  require_open("add_series");
  require_name("series", name);
  if (const auto it = series_index_.find(name); it != series_index_.end()) {
    if (series_[it->second].unit != unit)
      throw std::invalid_argument(partial_.string() + ": series '" + std::string(name) +
                                  "' exists with unit '" + series_[it->second].unit +
                                  "', not '" + std::string(unit) + "'");
    return SeriesId{it->second};
  }
  series_index_.emplace(std::string(name), series_.size());
  series_.push_back(Series{std::string(name), std::string(unit), std::string(description), false,
                           {}, {}, {}});
  return SeriesId{series_.size() - 1};
}

void RunFile::append(SeriesId series, std::int64_t step, double time, double value) {
  Series& s = series_.at(series.index);
  if (!std::isfinite(value) || !std::isfinite(time)) [[unlikely]]
    throw core::NumericalError("series '" + s.name + "' at step " + std::to_string(step) +
                               ", t = " + core::format_double(time) + ": value " +
                               core::format_double(value) +
                               " is not finite; it was not written to " + partial_.string());
  s.step.push_back(step);
  s.time.push_back(time);
  s.value.push_back(value);
}

void RunFile::set_grains(std::span<const double> radius, std::span<const std::uint8_t> species) {
  require_open("set_grains");
  if (radius.size() != species.size())
    throw std::invalid_argument("set_grains: " + std::to_string(radius.size()) + " radii but " +
                                std::to_string(species.size()) + " species");
  for (std::size_t i = 0; i < radius.size(); ++i)
    if (!std::isfinite(radius[i]))
      throw core::NumericalError("radius of grain " + std::to_string(i) + " is " +
                                 core::format_double(radius[i]) + "; not written");
  if (grains_on_disk_) {
    if (!std::equal(radius.begin(), radius.end(), radius_.begin(), radius_.end()) ||
        !std::equal(species.begin(), species.end(), species_.begin(), species_.end()))
      throw core::ConfigError(partial_.string() +
                              ": the grains of the resumed run differ from those in the file");
    return;
  }
  radius_.assign(radius.begin(), radius.end());
  species_.assign(species.begin(), species.end());
}

void RunFile::write_snapshot(std::int64_t step, double time, std::span<const double> position,
                             std::span<const double> velocity,
                             std::span<const double, 2> box_edges) {
  require_open("write_snapshot");
  const std::size_t n = radius_.size();
  if (n == 0 || position.size() != 2 * n || velocity.size() != 2 * n)
    throw std::invalid_argument("write_snapshot: expected 2 x " + std::to_string(n) +
                                " coordinates (call set_grains first), got " +
                                std::to_string(position.size()) + " and " +
                                std::to_string(velocity.size()));
  const auto check = [&](std::span<const double> values, std::string_view what) {
    for (std::size_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i])) [[unlikely]]
        throw core::NumericalError(
            "snapshot at step " + std::to_string(step) + ", t = " + core::format_double(time) +
            ": " + std::string(what) + (i < n ? " x" : " y") + " of grain " +
            std::to_string(i % n) + " is " + core::format_double(values[i]) +
            "; it was not written to " + partial_.string());
  };
  check(position, "position");
  check(velocity, "velocity");
  check(box_edges, "box edge");
  if (!std::isfinite(time))
    throw core::NumericalError("snapshot at step " + std::to_string(step) + ": time is " +
                               core::format_double(time));
  frame_step_.push_back(step);
  frame_time_.push_back(time);
  // state::Coords is [x block | y block]; H5MD wants [grain][dimension].
  for (std::size_t i = 0; i < n; ++i) {
    frame_position_.push_back(position[i]);
    frame_position_.push_back(position[n + i]);
    frame_velocity_.push_back(velocity[i]);
    frame_velocity_.push_back(velocity[n + i]);
  }
  frame_edges_.insert(frame_edges_.end(), box_edges.begin(), box_edges.end());
}

void RunFile::write_profile(std::string_view name, std::span<const double> y,
                            std::span<const double> values, std::string_view unit,
                            std::string_view description) {
  require_open("write_profile");
  require_name("profile", name);
  if (y.size() != values.size())
    throw std::invalid_argument("profile '" + std::string(name) + "': " +
                                std::to_string(y.size()) + " bins but " +
                                std::to_string(values.size()) + " values");
  for (std::size_t i = 0; i < y.size(); ++i)
    if (!std::isfinite(y[i]) || !std::isfinite(values[i]))
      throw core::NumericalError("profile '" + std::string(name) + "' at bin " +
                                 std::to_string(i) + " (y = " + core::format_double(y[i]) +
                                 "): value " + core::format_double(values[i]) +
                                 " is not finite; it was not written");
  std::erase_if(profiles_, [&](const Profile& p) { return p.name == name; });
  profiles_.push_back(Profile{std::string(name), std::string(unit), std::string(description),
                              {y.begin(), y.end()}, {values.begin(), values.end()}});
}

void RunFile::write_results(std::string_view name, std::vector<ResultColumn> columns) {
  require_open("write_results");
  static constexpr std::string_view kReserved[] = {"h5md", "parameters", "provenance", "observables",
                                                   "particles"};
  if (name.empty() || name.find('/') != std::string_view::npos ||
      std::find(std::begin(kReserved), std::end(kReserved), name) != std::end(kReserved))
    throw std::invalid_argument("result table '" + std::string(name) +
                                "': expected a new top-level name without '/'");
  for (const ResultColumn& c : columns) {
    if (c.values.size() != columns.front().values.size())
      throw std::invalid_argument("result table '" + std::string(name) + "': column " + c.name +
                                  " has another length than " + columns.front().name);
    for (std::size_t row = 0; row < c.values.size(); ++row)
      if (!std::isfinite(c.values[row]))
        throw core::NumericalError("result table '" + std::string(name) + "', column " + c.name +
                                   ", row " + std::to_string(row) + ": value " +
                                   core::format_double(c.values[row]) + " is not finite; it was not written");
  }
  std::erase_if(results_, [&](const auto& table) { return table.first == name; });
  results_.emplace_back(std::string(name), std::move(columns));
}

void RunFile::set_summary(std::string_view key, double value) {
  require_open("set_summary");
  if (!std::isfinite(value))
    throw core::NumericalError("summary '" + std::string(key) + "' is " +
                               core::format_double(value) + "; it was not written");
  summaries_[std::string(key)] = value;
}

void RunFile::flush_series(const H5Group& observables) {
  for (Series& s : series_) {
    if (!s.on_disk) {
      create_time_dependent(observables, s.name, {}, kSeriesChunk, {s.unit, s.description});
      const H5Group g = observables.open_group(s.name);
      g.attribute("unit", std::string_view(s.unit));
      g.attribute("description", std::string_view(s.description));
      s.on_disk = true;
      flushed_[series_key(s.name)] = 0;
    }
    if (s.step.empty()) continue;
    const H5Group g = observables.open_group(s.name);
    g.append_rows("step", std::span<const std::int64_t>(s.step));
    g.append_rows("time", std::span<const double>(s.time));
    g.append_rows("value", std::span<const double>(s.value));
    flushed_[series_key(s.name)] += static_cast<std::int64_t>(s.step.size());
    // clear() keeps the capacity: after the first flush, append() no longer allocates.
    s.step.clear();
    s.time.clear();
    s.value.clear();
  }
}

void RunFile::flush_snapshots(const H5Group& root) {
  if (radius_.empty()) return;
  const H5Group particles = root.open_group("particles");
  const std::uint64_t n = radius_.size();
  if (!grains_on_disk_) {
    const H5Group grains = particles.create_group("grains");
    grains.write("radius", std::span<const double>(radius_), {"sigma1", "radius R_i of grain i"});
    grains.write("species", std::span<const std::uint8_t>(species_),
                 {"1", "species of grain i: 0 for sigma1, 1 for sigma2"});
    const H5Group box = grains.create_group("box");
    box.attribute("dimension", std::int64_t{2});
    const std::vector<std::string> boundary{"periodic", "none"};
    box.attribute("boundary", std::span<const std::string>(boundary));
    // One frame a chunk: frames are read one at a time, and each compresses on its own.
    create_time_dependent(box, "edges", {2}, 64,
                          {"sigma1", "box edges (L_x, top of the box: piston or fixed wall)"});
    create_time_dependent(grains, "position", {n, 2}, 1,
                          {"sigma1", "grain centre (x, y); x is periodic, not unwrapped"});
    create_time_dependent(grains, "velocity", {n, 2}, 1,
                          {"sqrt(g*sigma1)", "grain velocity (v_x, v_y)"});
    grains_on_disk_ = true;
    flushed_[kGrains] = 0;
  }
  if (frame_step_.empty()) return;
  const H5Group grains = particles.open_group("grains");
  const auto append_frames = [&](const H5Group& g, const std::vector<double>& values) {
    g.append_rows("step", std::span<const std::int64_t>(frame_step_));
    g.append_rows("time", std::span<const double>(frame_time_));
    g.append_rows("value", std::span<const double>(values));
  };
  append_frames(grains.open_group("position"), frame_position_);
  append_frames(grains.open_group("velocity"), frame_velocity_);
  append_frames(grains.open_group("box").open_group("edges"), frame_edges_);
  flushed_[kGrains] += static_cast<std::int64_t>(frame_step_.size());
  frame_step_.clear();
  frame_time_.clear();
  frame_position_.clear();
  frame_velocity_.clear();
  frame_edges_.clear();
}

void RunFile::flush() {
  require_open("flush");
  // Copy-on-write: HDF5 is not crash-safe while a file is being modified, so a kill during a
  // flush could leave NAME.partial damaged. The flush writes into a copy and renames it over
  // NAME.partial only when it is complete on disk: at any moment NAME.partial is either the
  // state of the previous flush (which the previous checkpoint describes) or of this one.
  const std::filesystem::path staging = partial_.string() + ".flush";
  // A failed flush (a full disk) leaves NAME.partial and the checkpoint that describes it as
  // they were, and frees the space the copy took.
  RemoveOnFailure cleanup(staging);
  std::error_code ec;
  copy_contents(partial_, staging, "cannot stage the flush");
  H5File file = H5File::open_read_write(staging);
  {
    const H5Group root = file.root();
    const H5Group observables = root.open_group("observables");
    flush_series(observables);
    flush_snapshots(root);
    if (!profiles_.empty()) {
      const H5Group all =
          observables.has("profiles") ? observables.open_group("profiles")
                                      : observables.create_group("profiles");
      for (const Profile& p : profiles_) {
        if (all.has(p.name)) all.remove(p.name);
        const H5Group g = all.create_group(p.name);
        g.write("y", std::span<const double>(p.y), {"sigma1", "bin centre"});
        g.write("value", std::span<const double>(p.value), {p.unit, p.description});
      }
      profiles_.clear();
    }
    for (const auto& [name, columns] : results_) {
      if (root.has(name)) root.remove(name);
      const H5Group table = root.create_group(name);
      for (const ResultColumn& c : columns)
        table.write(c.name, std::span<const double>(c.values), {c.unit, c.description});
    }
    results_.clear();
    for (const auto& [key, value] : summaries_) observables.attribute(key, value);
    summaries_.clear();
    if (completing_) root.attribute("complete", std::int64_t{1});
  }
  file.close();
  sync_to_disk(staging);
  std::filesystem::rename(staging, partial_, ec);
  if (ec) throw core::IoError(partial_.string() + ": cannot move the flushed file into place: " + ec.message());
  cleanup.keep();
  sync_to_disk(folder_of(partial_));
}

void RunFile::finish() {
  // The marker is written by the last flush, into its copy: NAME.partial is never modified in
  // place (a kill between the two renames leaves a marked NAME.partial, which a resume unmarks).
  completing_ = true;
  flush();
  std::error_code ec;
  std::filesystem::rename(partial_, final_, ec);
  if (ec)
    throw core::IoError(final_.string() + ": cannot move the finished file into place: " +
                        ec.message());
  sync_to_disk(folder_of(final_));
  finished_ = true;
}

H5File open_run_for_reading(const std::filesystem::path& path, bool allow_incomplete) {
  const auto partial = RunFile::partial_path_for(path);
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  if (!exists && std::filesystem::exists(partial, ec)) {
    if (!allow_incomplete)
      throw core::ConfigError(path.string() + ": the run has not finished (only " +
                              partial.string() +
                              " exists: a run in progress or killed); read it only if you "
                              "accept an incomplete file");
    return open_run_for_reading(partial, true);
  }
  H5File file = H5File::open_read(path);
  {
    const H5Group root = file.root();
    require_run_schema(root, path.string());
    if (!allow_incomplete &&
        (!root.has_attribute("complete") || root.read_int64_attribute("complete") != 1))
      throw core::ConfigError(path.string() +
                              ": incomplete run file (no complete = 1: the run was killed or "
                              "is still running)");
  }
  return file;
}

}  // namespace dilatancy::io
