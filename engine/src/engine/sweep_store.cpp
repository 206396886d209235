#include "dilatancy/sweep/sweep_store.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::sweep {

namespace {

using core::format_double;

std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// One line, no tabs: reasons and host names go into TSV cells and key=value lines.
std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  return text;
}

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "unknown";
  return name;
}

PointState parse_state(std::string_view text) {
  for (const PointState s : {PointState::pending, PointState::running, PointState::done, PointState::failed,
                             PointState::interrupted})
    if (state_name(s) == text) return s;
  return PointState::pending;
}

}  // namespace

std::string_view state_name(PointState state) noexcept {
  switch (state) {
    case PointState::pending: return "pending";
    case PointState::running: return "running";
    case PointState::done: return "done";
    case PointState::failed: return "failed";
    case PointState::interrupted: return "interrupted";
  }
  return "pending";
}

void write_file_atomically(const std::filesystem::path& file, std::string_view text) {
  // Unique per process, so two processes replacing the same file never share a temporary.
  const std::filesystem::path temporary =
      file.string() + ".tmp-" + host_name() + "-" + std::to_string(::getpid());
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw core::IoError(temporary.string() + ": cannot write: " + std::strerror(errno));
  std::size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = errno;
      ::close(fd);
      ::unlink(temporary.c_str());
      throw core::IoError(temporary.string() + ": cannot write: " + std::strerror(error));
    }
    written += static_cast<std::size_t>(n);
  }
  // On disk before the rename, so a machine crash cannot leave an empty file under the name.
  ::fsync(fd);
  ::close(fd);
  if (::rename(temporary.c_str(), file.c_str()) != 0) {
    const int error = errno;
    ::unlink(temporary.c_str());
    throw core::IoError(file.string() + ": cannot move the new file into place: " + std::strerror(error));
  }
}

std::string points_table(const SweepPlan& plan) {
  std::string out = "row\tname\tU\tgamma\tlaw\tseed\tfile\n";
  for (const auto& p : plan.points)
    out += std::to_string(p.row) + "\t" + p.name + "\t" + format_double(p.U) + "\t" + format_double(p.gamma) +
           "\t" + p.law + "\t" + std::to_string(p.seed) + "\truns/" + p.name + ".h5\n";
  return out;
}

SweepStore::SweepStore(std::filesystem::path dir) : dir_(std::move(dir)) {}

std::filesystem::path SweepStore::run_file(const SweepPoint& p) const { return dir_ / "runs" / (p.name + ".h5"); }
std::filesystem::path SweepStore::checkpoint_file(const SweepPoint& p) const {
  return dir_ / "runs" / (p.name + ".h5.checkpoint");
}
std::filesystem::path SweepStore::log_file(const SweepPoint& p) const { return dir_ / "logs" / (p.name + ".log"); }
std::filesystem::path SweepStore::summary_file(const SweepPoint& p) const {
  return dir_ / "logs" / (p.name + ".json");
}
std::filesystem::path SweepStore::state_file(const SweepPoint& p) const { return dir_ / "state" / (p.name + ".state"); }
std::filesystem::path SweepStore::lock_file(const SweepPoint& p) const { return dir_ / "locks" / (p.name + ".lock"); }
std::filesystem::path SweepStore::preparation_lock_file(const SweepPoint& p) const {
  return dir_ / "locks" / (std::filesystem::path(p.prepared_name).stem().string() + ".lock");
}

std::filesystem::path SweepStore::prepared_file(const SweepPoint& p) const {
  if (p.prepared_name.empty()) return {};
  // The engine keeps it in prepare.cache_dir, or else in prepared/ beside the run file.
  const std::filesystem::path folder = p.prepared_folder.empty() ? dir_ / "runs" / "prepared" : p.prepared_folder;
  return folder / p.prepared_name;
}

void SweepStore::initialize(const SweepPlan& plan) const {
  for (const char* sub : {"state", "locks", "runs", "logs"}) {
    std::error_code ec;
    std::filesystem::create_directories(dir_ / sub, ec);
    if (!std::filesystem::is_directory(dir_ / sub, ec))
      throw core::IoError((dir_ / sub).string() + ": cannot create the sweep folder");
  }
  // One process at a time decides whether this is a new sweep or the same one again.
  const FileLock lock = FileLock::acquire(dir_ / "locks" / "sweep.lock");
  check_definition(plan, true);
}

void SweepStore::verify(const SweepPlan& plan) const { check_definition(plan, false); }

void SweepStore::check_definition(const SweepPlan& plan, bool write_missing) const {
  const std::pair<std::filesystem::path, std::string> definition[] = {
      {scene_file(), "# the shared scene of a dilatancy sweep, resolved; each point adds its --set "
                     "overrides (points.tsv)\n" + plan.scene_toml},
      {dir_ / "points.tsv", points_table(plan)}};
  for (const auto& [file, text] : definition) {
    std::error_code ec;
    if (!std::filesystem::exists(file, ec)) {
      if (write_missing) write_file_atomically(file, text);
    } else if (read_text(file) != text) {
      throw core::ConfigError(file.string() + ": " + dir_.string() + " holds another sweep (its " +
                              (file.filename() == "points.tsv" ? "points differ from those of "
                                                               : "shared scene differs from that of ") +
                              plan.file.string() + "); use a new --dir, or the sweep file that made it");
    }
  }
}

PointRecord SweepStore::read(const SweepPoint& p, bool own_lock) const {
  PointRecord r;
  std::error_code ec;
  if (std::filesystem::exists(state_file(p), ec)) {
    std::istringstream lines(read_text(state_file(p)));
    std::string line;
    while (std::getline(lines, line)) {
      const auto eq = line.find('=');
      if (eq == std::string::npos) continue;
      const std::string key = line.substr(0, eq), value = line.substr(eq + 1);
      try {
        if (key == "state") r.state = parse_state(value);
        else if (key == "attempts") r.attempts = std::stoi(value);
        else if (key == "exit_code") r.exit_code = std::stoi(value);
        else if (key == "reason") r.reason = value;
        else if (key == "wall_seconds") r.wall_seconds = std::stod(value);
        else if (key == "prepared") r.prepared = value;
        else if (key == "resumed") r.resumed = value == "true";
        else if (key == "host") r.host = value;
        else if (key == "pid") r.pid = std::stoll(value);
        else if (key == "rank") r.rank = std::stoi(value);
        else if (key == "started") r.started = value;
        else if (key == "finished") r.finished = value;
      } catch (const std::exception&) {
        // A number we cannot read is shown as 0; the state itself is reconciled below.
      }
    }
  }
  // The files and the lock have the last word over what was recorded.
  const bool complete = std::filesystem::exists(run_file(p), ec);
  if (complete) {
    r.state = PointState::done;
  } else if (!own_lock && FileLock::is_held(lock_file(p))) {
    r.state = PointState::running;
  } else if (r.state == PointState::running) {
    r.state = PointState::interrupted;
    r.reason = "its sweep process (" + r.host + ", pid " + std::to_string(r.pid) +
               ") stopped without recording an end";
  } else if (r.state == PointState::done) {
    r.state = PointState::pending;  // the run file was removed: run it again
    r.reason = "run file removed";
  } else if (r.state == PointState::pending && std::filesystem::exists(checkpoint_file(p), ec)) {
    r.state = PointState::interrupted;
  }
  return r;
}

void SweepStore::write(const SweepPoint& p, const PointRecord& r) const {
  std::ostringstream s;
  s << "state=" << state_name(r.state) << "\nattempts=" << r.attempts << "\nexit_code=" << r.exit_code
    << "\nreason=" << one_line(r.reason) << "\nwall_seconds=" << format_double(r.wall_seconds)
    << "\nprepared=" << r.prepared << "\nresumed=" << (r.resumed ? "true" : "false")
    << "\nhost=" << one_line(r.host) << "\npid=" << r.pid << "\nrank=" << r.rank << "\nstarted=" << r.started
    << "\nfinished=" << r.finished << "\n";
  write_file_atomically(state_file(p), s.str());
}

std::optional<FileLock> SweepStore::claim(const SweepPoint& p) const { return FileLock::try_acquire(lock_file(p)); }

std::optional<FileLock> SweepStore::claim_preparation(const SweepPoint& p) const {
  return FileLock::try_acquire(preparation_lock_file(p));
}

bool SweepStore::preparation_held(const SweepPoint& p) const {
  return FileLock::is_held(preparation_lock_file(p));
}

void SweepStore::write_manifest(const SweepPlan& plan) const {
  // Serialized: whoever writes last has read every state written before it took the lock.
  const FileLock lock = FileLock::acquire(dir_ / "locks" / "manifest.lock");
  std::string out =
      "row\tname\tU\tgamma\tlaw\tseed\tstate\tattempts\texit_code\twall_seconds\tprepared\tresumed\trank\thost\tpid"
      "\tfile\treason\n";
  for (const auto& p : plan.points) {
    const PointRecord r = read(p);
    out += std::to_string(p.row) + "\t" + p.name + "\t" + format_double(p.U) + "\t" + format_double(p.gamma) + "\t" +
           p.law + "\t" + std::to_string(p.seed) + "\t" + std::string(state_name(r.state)) + "\t" +
           std::to_string(r.attempts) + "\t" + std::to_string(r.exit_code) + "\t" + format_double(r.wall_seconds) +
           "\t" + r.prepared + "\t" + (r.resumed ? "true" : "false") + "\t" + std::to_string(r.rank) + "\t" +
           one_line(r.host) + "\t" + std::to_string(r.pid) + "\truns/" + p.name + ".h5\t" + one_line(r.reason) + "\n";
  }
  write_file_atomically(manifest_file(), out);
}

}  // namespace dilatancy::sweep
