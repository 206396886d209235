#include "dilatancy/sweep/sweep_runner.hpp"

#include <fcntl.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <deque>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/dynamics/prepare.hpp"
#include "dilatancy/dynamics/run.hpp"

namespace dilatancy::sweep {

namespace {

using Clock = std::chrono::steady_clock;
using core::format_double;

/// How often the pool looks at its children and at the packings it waits for: short against a
/// run (seconds to hours), long enough to cost nothing.
constexpr auto kPollInterval = std::chrono::milliseconds(20);

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "unknown";
  return name;
}

std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool file_exists(const std::filesystem::path& file) {
  std::error_code ec;
  return !file.empty() && std::filesystem::exists(file, ec);
}

/// The last non-empty line of `file` from byte `offset` on (this attempt's stderr).
std::string last_line_from(const std::filesystem::path& file, std::size_t offset) {
  const std::string text = read_text(file);
  if (offset >= text.size()) return "";
  std::istringstream lines(text.substr(offset));
  std::string line, last;
  while (std::getline(lines, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos && line.rfind("# attempt", 0) != 0) last = line;
  return last;
}

/// `"key":true` or `"key":false` in the run's --json summary (core::JsonWriter writes no spaces).
std::optional<bool> json_bool(const std::string& text, std::string_view key) {
  const std::string needle = "\"" + std::string(key) + "\":";
  const auto at = text.find(needle);
  if (at == std::string::npos) return std::nullopt;
  return text.compare(at + needle.size(), 4, "true") == 0;
}

int open_or_throw(const std::filesystem::path& file, int flags) {
  const int fd = ::open(file.c_str(), flags | O_CLOEXEC, 0644);
  if (fd < 0) throw core::IoError(file.string() + ": cannot open: " + std::strerror(errno));
  return fd;
}

void write_all(int fd, std::string_view text) {
  while (!text.empty()) {
    const ssize_t n = ::write(fd, text.data(), text.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // a log line lost is not worth stopping the sweep for
    text.remove_prefix(static_cast<std::size_t>(n));
  }
}

std::string quoted_for_shell(const std::string& word) {
  std::string out = "'";
  for (const char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

/// Starts `/proc/self/exe args...` with stdout and stderr on the given descriptors and its own
/// duplicates of `keep` (locks it must hold while it lives). Only async-signal-safe calls
/// happen between fork and exec.
pid_t spawn(const std::vector<std::string>& args, int out_fd, int err_fd, const std::vector<int>& keep) {
  std::vector<char*> argv;
  static char self[] = "/proc/self/exe";
  argv.push_back(self);
  std::vector<std::string> storage(args);
  for (auto& a : storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  // The child: SIGTERM (checkpoint and exit) when the sweep process dies, even by SIGKILL.
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (::getppid() != parent) ::_exit(core::kInterrupted);  // it died before prctl
  const int null = ::open("/dev/null", O_RDONLY);
  if (null >= 0) ::dup2(null, STDIN_FILENO);
  if (null > STDERR_FILENO) ::close(null);
  ::dup2(out_fd, STDOUT_FILENO);
  ::dup2(err_fd, STDERR_FILENO);
  // dup() leaves the close-on-exec flag off: the lock's open file survives exec in the child.
  for (const int fd : keep) static_cast<void>(::dup(fd));
  ::execv(self, argv.data());
  static const char message[] = "dilatancy-sim sweep: cannot execute /proc/self/exe\n";
  static_cast<void>(::write(STDERR_FILENO, message, sizeof message - 1));
  ::_exit(127);
}

/// A point this process runs now.
struct Child {
  pid_t pid = -1;
  const SweepPoint* point = nullptr;
  PointRecord record;
  FileLock point_lock;
  std::optional<FileLock> preparation_lock;  // the group leader makes the packing
  Clock::time_point start;
  std::size_t log_offset = 0;
};

class Pool {
 public:
  Pool(const SweepPlan& plan, const SweepStore& store, const RunnerOptions& options)
      : plan_(plan), store_(store), options_(options), host_(host_name()) {}

  SweepReport run() {
    const auto start = Clock::now();
    dynamics::install_stop_handlers();
    SweepReport report = skeleton(plan_, options_);
    for (const auto& outcome : report.points)
      if (outcome.mine) queue_.push_back(outcome.point);
    store_.write_manifest(plan_);
    bool forwarded = false;
    for (;;) {
      reap();
      if (dynamics::stop_requested()) {
        if (!forwarded) {
          forwarded = true;
          log("stop requested: asking " + std::to_string(running_.size()) + " running point(s) to checkpoint");
          for (const Child& c : running_) ::kill(c.pid, SIGTERM);
        }
        if (running_.empty()) break;
      } else {
        while (static_cast<int>(running_.size()) < options_.jobs && start_next()) {
        }
        if (running_.empty() && queue_.empty()) break;
      }
      std::this_thread::sleep_for(kPollInterval);
    }
    store_.write_manifest(plan_);
    for (auto& outcome : report.points) {
      outcome.record = store_.read(*outcome.point);
      outcome.ran_here = ran_.contains(outcome.point->row);
      outcome.held_elsewhere = elsewhere_.contains(outcome.point->row);
    }
    report.interrupted = dynamics::stop_requested();
    report.wall_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return report;
  }

  static SweepReport skeleton(const SweepPlan& plan, const RunnerOptions& options) {
    SweepReport report;
    report.jobs = options.jobs;
    report.ranks = options.ranks;
    for (const auto& p : plan.points) {
      PointOutcome o;
      o.point = &p;
      o.mine = options.only_row ? p.row == *options.only_row
                                : static_cast<int>(p.row % static_cast<std::size_t>(options.ranks.size)) ==
                                      options.ranks.rank;
      report.points.push_back(std::move(o));
    }
    return report;
  }

 private:
  enum class Decision { started, skip, wait };

  void log(const std::string& line) const {
    if (options_.log) options_.log(line);
  }

  /// Starts the first queued point that can start; false when none can now.
  bool start_next() {
    for (auto it = queue_.begin(); it != queue_.end(); ++it) {
      if (try_start(**it) == Decision::wait) continue;
      queue_.erase(it);  // started, or nothing to do: either way the pool looks again
      return true;
    }
    return false;
  }

  Decision try_start(const SweepPoint& p) {
    const PointRecord glance = store_.read(p);
    if (glance.state == PointState::done) return Decision::skip;
    if (glance.state == PointState::failed && !options_.retry_failed) {
      log("row " + std::to_string(p.row) + " " + p.name + " failed before (" + glance.reason +
          "): not retried without --retry-failed");
      return Decision::skip;
    }
    if (glance.state == PointState::running) return held_elsewhere(p);

    // A packing is made by one child, and every other point of its group waits for the file.
    const std::filesystem::path prepared = store_.prepared_file(p);
    const bool needs_packing = !prepared.empty() && !file_exists(prepared);
    if (needs_packing && (leading_.contains(p.prepared_name) || store_.preparation_held(p))) return Decision::wait;

    std::optional<FileLock> lock = store_.claim(p);
    if (!lock) return held_elsewhere(p);
    PointRecord record = store_.read(p, /*own_lock=*/true);  // now nobody else can change it
    if (record.state == PointState::done) return Decision::skip;
    if (record.state == PointState::failed && !options_.retry_failed) return Decision::skip;
    std::optional<FileLock> preparation;
    if (needs_packing) {
      preparation = store_.claim_preparation(p);
      if (!preparation) return Decision::wait;     // another process just started making it
      if (file_exists(prepared)) preparation.reset();  // it was made in the meantime
    }
    launch(p, std::move(record), std::move(*lock), std::move(preparation));
    return Decision::started;
  }

  Decision held_elsewhere(const SweepPoint& p) {
    log("row " + std::to_string(p.row) + " " + p.name + " is being run by another process: left to it");
    elsewhere_.insert(p.row);
    return Decision::skip;
  }

  void launch(const SweepPoint& p, PointRecord record, FileLock lock, std::optional<FileLock> preparation) {
    const bool resuming = file_exists(store_.checkpoint_file(p));
    record.state = PointState::running;
    record.attempts += 1;
    record.exit_code = 0;
    record.reason.clear();
    record.wall_seconds = 0.0;
    record.prepared.clear();
    record.resumed = resuming;
    record.host = host_;
    record.pid = ::getpid();
    record.rank = options_.ranks.rank;
    record.started = utc_now();
    record.finished.clear();
    store_.write(p, record);

    const std::vector<std::string> args = child_arguments(store_, p, options_.force);
    std::string command = "/proc/self/exe";
    for (const auto& a : args) command += " " + quoted_for_shell(a);
    const int err_fd = open_or_throw(store_.log_file(p), O_WRONLY | O_CREAT | O_APPEND);
    write_all(err_fd, "# attempt " + std::to_string(record.attempts) + " at " + record.started + " on " + host_ +
                          ", sweep pid " + std::to_string(record.pid) + ", rank " + std::to_string(record.rank) +
                          (resuming ? ", resuming from its checkpoint" : "") + "\n# " + command + "\n");
    const off_t offset = ::lseek(err_fd, 0, SEEK_END);
    const int out_fd = open_or_throw(store_.summary_file(p), O_WRONLY | O_CREAT | O_TRUNC);
    std::vector<int> keep{lock.descriptor()};
    if (preparation) keep.push_back(preparation->descriptor());

    Child c{-1, &p, record, std::move(lock), std::move(preparation), Clock::now(),
            offset > 0 ? static_cast<std::size_t>(offset) : 0};
    c.pid = spawn(args, out_fd, err_fd, keep);
    const int spawn_error = errno;
    ::close(out_fd);
    ::close(err_fd);
    ran_.insert(p.row);
    if (c.pid < 0) {
      c.record.state = PointState::failed;
      c.record.reason = std::string("cannot start a child process: ") + std::strerror(spawn_error);
      store_.write(p, c.record);
      store_.write_manifest(plan_);
      return;
    }
    if (c.preparation_lock) leading_.insert(p.prepared_name);
    log("start row " + std::to_string(p.row) + " " + p.name + " (pid " + std::to_string(c.pid) +
        (resuming ? ", resuming from its checkpoint" : "") + (c.preparation_lock ? ", making its packing" : "") + ")");
    running_.push_back(std::move(c));
    store_.write_manifest(plan_);
  }

  void reap() {
    for (auto it = running_.begin(); it != running_.end();) {
      int status = 0;
      const pid_t r = ::waitpid(it->pid, &status, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) {
        ++it;
        continue;
      }
      finish(*it, r < 0 ? -1 : status);
      if (it->preparation_lock) leading_.erase(it->point->prepared_name);
      it = running_.erase(it);  // releases this process's hold on the locks
      store_.write_manifest(plan_);
    }
  }

  void finish(Child& c, int status) {
    const SweepPoint& p = *c.point;
    PointRecord& r = c.record;
    r.wall_seconds = std::chrono::duration<double>(Clock::now() - c.start).count();
    r.finished = utc_now();
    const std::string summary = read_text(store_.summary_file(p));
    if (const auto reused = json_bool(summary, "prepared_reused"); reused && !p.prepared_name.empty())
      r.prepared = *reused ? "reused" : "made";
    if (const auto resumed = json_bool(summary, "resumed")) r.resumed = *resumed;
    const std::string last = last_line_from(store_.log_file(p), c.log_offset);
    if (status >= 0 && WIFEXITED(status)) {
      r.exit_code = WEXITSTATUS(status);
      if (r.exit_code == core::kOk && file_exists(store_.run_file(p))) {
        r.state = PointState::done;
      } else if (r.exit_code == core::kInterrupted) {
        r.state = PointState::interrupted;
        r.reason = "stopped by a signal (exit 130): resumes from its checkpoint";
      } else {
        r.state = PointState::failed;
        r.reason = "exit " + std::to_string(r.exit_code) + ": " +
                   (r.exit_code == core::kOk ? "no run file written" : last.empty() ? "(no message)" : last);
      }
    } else if (status >= 0 && WIFSIGNALED(status)) {
      const int sig = WTERMSIG(status);
      r.exit_code = 128 + sig;
      // Asked to stop (by us, Slurm, a terminal) before its own handler was installed: nothing
      // lost that a resume cannot redo. Any other signal is the point's own failure.
      const bool asked = dynamics::stop_requested() || sig == SIGTERM || sig == SIGINT || sig == SIGHUP;
      r.state = asked ? PointState::interrupted : PointState::failed;
      r.reason = "killed by signal " + std::to_string(sig) + " (" + strsignal(sig) + ")" +
                 (asked ? "" : last.empty() ? std::string() : ": " + last);
    } else {
      r.state = PointState::failed;
      r.reason = "lost track of the child process";
    }
    store_.write(p, r);
    const int err_fd = open_or_throw(store_.log_file(p), O_WRONLY | O_CREAT | O_APPEND);
    write_all(err_fd, "# attempt " + std::to_string(r.attempts) + " ended at " + r.finished + ": " +
                          std::string(state_name(r.state)) + ", exit code " + std::to_string(r.exit_code) +
                          ", " + format_double(r.wall_seconds) + " s\n");
    ::close(err_fd);
    log(std::string(state_name(r.state)) + " row " + std::to_string(p.row) + " " + p.name + " after " +
        format_double(std::round(r.wall_seconds * 100) / 100) + " s" +
        (r.prepared.empty() ? "" : ", packing " + r.prepared) + (r.reason.empty() ? "" : ": " + r.reason));
  }

  const SweepPlan& plan_;
  const SweepStore& store_;
  const RunnerOptions& options_;
  const std::string host_;
  std::deque<const SweepPoint*> queue_;
  std::vector<Child> running_;
  std::set<std::string> leading_;       // packings a child of this process is making
  std::set<std::size_t> ran_, elsewhere_;
};

int integer_from_environment(const char* name) {
  const char* text = std::getenv(name);
  std::size_t used = 0;
  try {
    const int v = std::stoi(text, &used);
    if (used == std::strlen(text)) return v;
  } catch (const std::exception&) {
  }
  throw core::ConfigError(std::string(name) + " = " + text + " (environment): expected an integer");
}

}  // namespace

Ranks ranks_from_environment() {
  for (const auto& [rank, size] : {std::pair{"OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE"}, {"PMI_RANK", "PMI_SIZE"}}) {
    if (std::getenv(rank) == nullptr || std::getenv(size) == nullptr) continue;
    Ranks r{integer_from_environment(rank), integer_from_environment(size), rank};
    if (r.size < 1 || r.rank < 0 || r.rank >= r.size)
      throw core::ConfigError(std::string(rank) + " = " + std::to_string(r.rank) + ", " + size + " = " +
                              std::to_string(r.size) + " (environment): expected 0 <= rank < size");
    return r;
  }
  return {};
}

int available_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

std::size_t SweepReport::count(PointState state) const {
  std::size_t n = 0;
  for (const auto& p : points) n += p.record.state == state ? 1 : 0;
  return n;
}

bool SweepReport::mine_done() const {
  for (const auto& p : points)
    if (p.mine && p.record.state != PointState::done) return false;
  return true;
}

SweepReport run_sweep(const SweepPlan& plan, const SweepStore& store, const RunnerOptions& options) {
  return Pool(plan, store, options).run();
}

SweepReport inspect_sweep(const SweepPlan& plan, const SweepStore& store, const RunnerOptions& options) {
  SweepReport report = Pool::skeleton(plan, options);
  for (auto& o : report.points) o.record = store.read(*o.point);
  return report;
}

std::vector<std::string> child_arguments(const SweepStore& store, const SweepPoint& point, bool force) {
  std::vector<std::string> args{"run", store.scene_file().string(), "--out", store.run_file(point).string()};
  for (const auto& o : point.overrides) {
    args.emplace_back("--set");
    args.push_back(o);
  }
  // --resume is harmless on a fresh point (no checkpoint: it starts from the beginning).
  for (const char* flag : {"--resume", "--json", "--quiet"}) args.emplace_back(flag);
  if (force) args.emplace_back("--force");
  return args;
}

std::filesystem::path write_slurm_script(const SweepPlan& plan, const SweepStore& store,
                                         const std::filesystem::path& executable,
                                         const std::filesystem::path& sweep_file, bool retry_failed,
                                         bool force, const std::string& command_line) {
  const std::filesystem::path script = store.dir() / "sweep.slurm";
  const std::string n = std::to_string(plan.points.size());
  std::string text =
      "#!/bin/bash\n"
      "# A dilatancy sweep as a Slurm job array: one array task per manifest row (" + n + " points).\n"
      "# Written by: " + command_line + "\n"
      "# Submit with: sbatch " + script.string() + "   (sbatch options on its command line override these)\n"
      "# A resubmission skips done rows and resumes interrupted ones from their checkpoints.\n"
      "# --signal: Slurm sends SIGTERM 120 s before the time limit, so a task checkpoints in time.\n"
      "#SBATCH --job-name=dilatancy-sweep\n"
      "#SBATCH --array=0-" + std::to_string(plan.points.size() - 1) + "\n"
      "#SBATCH --ntasks=1\n"
      "#SBATCH --cpus-per-task=1\n"
      "#SBATCH --output=" + (store.dir() / "logs" / "slurm-%A_%a.out").string() + "\n"
      "#SBATCH --signal=B:TERM@120\n"
      "exec " + quoted_for_shell(executable.string()) + " sweep " + quoted_for_shell(sweep_file.string()) +
      " --dir " + quoted_for_shell(store.dir().string()) + " --point \"${SLURM_ARRAY_TASK_ID}\"" +
      // Arguments after the script name (`sbatch sweep.slurm --retry-failed`) are passed on.
      (retry_failed ? " --retry-failed" : "") + (force ? " --force" : "") + " \"$@\"\n";
  write_file_atomically(script, text);
  ::chmod(script.c_str(), 0755);
  return script;
}

std::string report_text(const SweepReport& report, const SweepStore& store) {
  std::string out = "sweep " + store.dir().string() + ": " + std::to_string(report.points.size()) + " points: " +
                    std::to_string(report.count(PointState::done)) + " done, " +
                    std::to_string(report.count(PointState::failed)) + " failed, " +
                    std::to_string(report.count(PointState::pending)) + " pending, " +
                    std::to_string(report.count(PointState::interrupted)) + " interrupted, " +
                    std::to_string(report.count(PointState::running)) + " running\n";
  std::size_t ran = 0;
  for (const auto& p : report.points) ran += p.ran_here ? 1 : 0;
  char line[512];
  std::snprintf(line, sizeof line, "this process: rank %d of %d%s, %d job(s), ran %zu point(s) in %.3g s%s\n",
                report.ranks.rank, report.ranks.size,
                report.ranks.source.empty() ? "" : (" (" + report.ranks.source + ")").c_str(), report.jobs, ran,
                report.wall_seconds, report.interrupted ? "; stopped by a signal" : "");
  out += line;
  out += "  row  state        attempts   wall_s  packing  name                            reason\n";
  for (const auto& p : report.points) {
    std::snprintf(line, sizeof line, "%5zu  %-11s  %8d  %7.3g  %-7s  %-30s  %s%s\n", p.point->row,
                  std::string(state_name(p.record.state)).c_str(), p.record.attempts, p.record.wall_seconds,
                  p.record.prepared.empty() ? "-" : p.record.prepared.c_str(), p.point->name.c_str(),
                  p.record.reason.c_str(), p.held_elsewhere ? " (run by another process)" : "");
    out += line;
  }
  return out;
}

std::string report_json(const SweepReport& report, const SweepStore& store) {
  core::JsonWriter j;
  j.begin_object().field("dir", store.dir().string()).field("manifest", store.manifest_file().string());
  j.field("points_total", report.points.size());
  for (const PointState s : {PointState::done, PointState::failed, PointState::pending, PointState::interrupted,
                             PointState::running})
    j.field(state_name(s), report.count(s));
  j.field("wall_seconds", report.wall_seconds).field("stopped_by_signal", report.interrupted);
  j.field("rank", report.ranks.rank).field("ranks", report.ranks.size).field("jobs", report.jobs);
  j.key("points").begin_array();
  for (const auto& p : report.points) {
    const auto& r = p.record;
    j.begin_object().field("row", p.point->row).field("name", p.point->name);
    j.field("U", p.point->U).field("gamma", p.point->gamma).field("law", p.point->law).field("seed", p.point->seed);
    j.field("state", state_name(r.state)).field("attempts", r.attempts).field("exit_code", r.exit_code);
    j.field("wall_seconds", r.wall_seconds).field("prepared", r.prepared).field("resumed", r.resumed);
    j.field("mine", p.mine).field("ran_here", p.ran_here).field("held_elsewhere", p.held_elsewhere);
    j.field("file", store.run_file(*p.point).string()).field("log", store.log_file(*p.point).string());
    j.field("reason", r.reason).end_object();
  }
  j.end_array();
  return j.end_object().str();
}

}  // namespace dilatancy::sweep
