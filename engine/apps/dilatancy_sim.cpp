// dilatancy-sim: the full disk simulation of SPEC §1–3.
//   run [SCENE.toml] --out RUN.h5 [--set table.key=value ...] [--resume] [--json] [--progress]
//   describe [SCENE.toml] [--set ...]      the resolved scene and its derived numbers
//   bench [--json] [--steps S] [--warmup W] [--cache DIR] [--case NAME ...] [--threads T,...]   speed
//   bench --team [--grains G] [--threads T] [--json]   the cost of hand-offs between cores
//   sweep SWEEP.toml --dir DIR [--jobs J] [--retry-failed] [--point K] [--slurm] [--dry-run]
//   damping-study [--json] [--quick] [--out DIR]   IMEX vs sub-stepping for zeta >> 1
//   precision [SCENE.toml] --out DIR [--json] [--quick]   error against run time (SPEC §6)
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/command_line.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/core/tool_main.hpp"
#include "dilatancy/dynamics/bench.hpp"
#include "dilatancy/parallel/team_probe.hpp"
#include "dilatancy/dynamics/damping_study.hpp"
#include "dilatancy/dynamics/run.hpp"
#include "dilatancy/dynamics/stability.hpp"
#include "dilatancy/io/run_file.hpp"
#include "dilatancy/sweep/file_lock.hpp"
#include "dilatancy/sweep/sweep_command.hpp"
#include "sweep_refinement.hpp"
#include "precision_command.hpp"

namespace {

using namespace dilatancy;

constexpr const char* kUsage = R"(usage: dilatancy-sim COMMAND [SCENE.toml] [options]

The sheared, compressed 2D layer of disks of SPEC §1-3 (Das, Hentschel, Procaccia).

commands:
  run [SCENE.toml] --out RUN.h5   prepare (or reuse the prepared state), shear, write RUN.h5
        --set table.key=value     override any scene key, e.g. --set shear.U=14 (repeatable)
        --resume                  continue a killed run from RUN.h5.checkpoint
        --json                    print the closing summary as one JSON object
        --progress / --quiet      progress line on stderr (default: only on a terminal)
        --force                   run a scene the stability check refuses
  describe [SCENE.toml] [--set ...]   print the resolved scene and its derived numbers
  check [SCENE.toml] [--set ...] [--json] [--force]
        the stability check (SPEC §6): per pair class k, m_eff, zeta, e, t_c, dt/dt_crit with
        the coordination, expected overlaps; the piston's omega_p*dt; the sub-steps and piston
        integrator chosen. Exit 2 when it refuses the scene (0 with --force)
  sweep SWEEP.toml --dir DIR      a grid of runs (U x gamma' x law x seed), one run file per
                                  point, resumable; states in DIR/manifest.tsv (docs/sweeps.md)
        --jobs J                  children at once (default: the cores; 1 per MPI rank)
        --retry-failed            run failed points again (otherwise pending/interrupted only)
        --force                   pass --force to every point's run (scenes the stability check refuses)
        --point K | --point slurm run manifest row K only (slurm: $SLURM_ARRAY_TASK_ID)
        --slurm                   write DIR/sweep.slurm, a job array of one task per row
        --dry-run                 list the points, their states and commands; write nothing
        --json / --quiet          the summary as one JSON object / no progress on stderr
        under mpirun (OMPI_COMM_WORLD_RANK/SIZE, PMI_RANK/SIZE) rank r of n runs rows r, r+n, ...
  bench [--json] [--steps S] [--warmup W] [--cache DIR] [--case NAME] [--set ...]
        [--threads T1,T2,...] [--repeat R] [--grain-steps G]
        steps/s and ns per grain-step of the sheared scene, with the breakdown (cases
        n4000_hooke n4000_hertz n1000_hooke n16000_hooke; prepared packings are kept in DIR,
        default build/bench-cache; see docs/performance.md). --threads: time each count
        (default 1), alternating, R rounds on one trajectory, with the ratios to the first.
        Scaling cases, run when named: n16000_tiled n64000_tiled n256000_tiled
        n1000000_tiled (the N = 4000 case tiled along x; with their peak memory).
        --grain-steps: time G/N steps per case instead of each case's default
  bench --team [--grains G] [--threads T] [--json]
        what handing work between cores costs here: a cache line's round trip, an empty
        team run of T threads (default 2), a kick-drift pass over G grains (default 4000)
        on one thread and on the team (docs/performance.md, "Session 9"), and each core's
        speed over a second, all at once: how often one runs slow while another runs fast
        (docs/performance.md, "Session 12")
  damping-study [--json] [--quick] [--out DIR] [--set ...]
        damping-dominated scenes (gamma' = 2e4, 1e5): ARKODE IMEX (damping implicit, GMRES)
        against the half-step Verlet sub-stepped, error against cost; writes
        DIR/damping_study.{md,h5,png} (default DIR build/damping-study; docs/numerics.md)
  precision [SCENE.toml] --out DIR [--json] [--quick] [--set ...] [--no-plot] [--quiet]
        work-precision study (SPEC §6): restitution, short-horizon trajectory and long-run
        errors of half_step_verlet, velocity_verlet, runge_kutta4, dopri5, mclachlan and the
        SUNDIALS piston against wall time; observed orders; the <delta> error bar against the
        averaging window. Writes DIR/precision.{h5,md,png}; --quick: the CI-sized study
        (docs/numerics.md, "Error against run time")

Without SCENE.toml the built-in default is used: the paper's scene (N = 4000, Lx = 60, U = 14,
gamma' = 10, Hookean). Scene tables: [grains] [box] [walls] [piston] [gravity] [shear]
[contact] [integrator] [prepare] [run]; see examples/ and docs/output.md.
)";

struct Options {
  std::filesystem::path scene_file;
  std::vector<std::string> overrides;
  std::filesystem::path out;
  bool resume = false, json = false, progress = false, force = false;
};

Options parse(const std::string& command, core::CommandLine& cl) {
  Options o;
  o.json = cl.take_switch("--json");
  o.resume = cl.take_switch("--resume");
  o.force = cl.take_switch("--force");
  const bool loud = cl.take_switch("--progress");
  const bool quiet = cl.take_switch("--quiet");
  o.progress = loud || (!quiet && isatty(STDERR_FILENO) != 0);
  o.overrides = cl.take_all("--set");
  if (auto out = cl.take_option("--out")) o.out = *out;
  const auto positionals = cl.take_positionals();
  if (positionals.size() > 1)
    throw core::ConfigError("'" + positionals[1] + "': expected one scene file, got " +
                            std::to_string(positionals.size()));
  if (!positionals.empty()) o.scene_file = positionals[0];
  cl.require_all_consumed({"--json", "--resume", "--progress", "--quiet", "--set", "--out", "--force", "--help"});
  if (command == "run" && o.out.empty())
    throw core::ConfigError("run: --out RUN.h5 is required (the file the run writes)");
  if (command == "run") core::require_output_file(o.out, "--out");
  return o;
}

/// The one writer of RUN.h5 and its .partial and .checkpoint: the lock RUN.h5.lock, taken
/// before any computing. Refuses (ConfigError, exit 2) a second process, naming the first, and
/// (IoError) a folder that cannot be written — the lock file is the run's first write.
/// Removes its file when the run ends, however it ends short of a kill.
class RunOutputLock {
 public:
  explicit RunOutputLock(const std::filesystem::path& out) : file_(out.string() + ".lock") {
    const std::filesystem::path folder = out.has_parent_path() ? out.parent_path() : ".";
    std::error_code ec;
    if (!std::filesystem::is_directory(folder, ec))
      throw core::IoError(out.string() + ": folder " + folder.string() + " does not exist");
    if (::access(folder.c_str(), W_OK) != 0)
      throw core::IoError(out.string() + ": cannot write in folder " + folder.string() + ": " +
                          std::strerror(errno) + "; nothing was computed");
    lock_ = sweep::FileLock::try_acquire(file_);
    if (!lock_) {
      const long pid = sweep::FileLock::recorded_holder(file_);
      const std::string who = pid > 0 ? "process " + std::to_string(pid) : std::string("another process");
      throw core::ConfigError(out.string() + " is being written by " + who +
                              "; wait for it to end or stop it (SIGTERM writes a checkpoint), then "
                              "run again with --resume (lock " + file_.string() + ")");
    }
    lock_->record_holder();
  }
  RunOutputLock(const RunOutputLock&) = delete;
  RunOutputLock& operator=(const RunOutputLock&) = delete;
  ~RunOutputLock() {
    if (lock_) lock_->remove_file();
  }

 private:
  std::filesystem::path file_;
  std::optional<sweep::FileLock> lock_;
};

/// True when `out` is a complete run file (complete = 1), the one proof a run is done.
bool is_complete_run(const std::filesystem::path& out) {
  try {
    (void)io::open_run_for_reading(out);
    return true;
  } catch (const core::ConfigError&) {
    return false;
  }
}

int run(const Options& o, const std::string& command_line) {
  scene::SceneConfig scene = scene::load_scene(o.scene_file, o.overrides);
  const RunOutputLock lock(o.out);
  std::error_code ec;
  if (o.resume && std::filesystem::exists(o.out, ec) && is_complete_run(o.out)) {
    // A kill after the finished file's rename and before the checkpoint's removal leaves both;
    // the complete file has the last word (as for a sweep's points).
    std::filesystem::remove(o.out.string() + ".checkpoint", ec);
    std::cout << o.out.string() << " is complete: nothing to resume\n";
    return core::kOk;
  }
  dynamics::install_stop_handlers();
  dynamics::RunOptions options;
  options.out = o.out;
  options.resume = o.resume;
  options.force = o.force;
  options.progress = o.progress;
  options.command_line = command_line;
  if (!o.json) std::cout << "# dilatancy-sim " << core::build_info::version << ": resolved scene\n"
                         << dynamics::describe_scene(scene) << std::flush;
  const dynamics::RunSummary s = [&] {
    try {
      return dynamics::run_scene(scene, options);
    } catch (const core::IoError& e) {
      // A full disk or a vanished folder: say what is left to continue from.
      const std::filesystem::path checkpoint = o.out.string() + ".checkpoint";
      if (!std::filesystem::exists(checkpoint, ec)) throw;
      throw core::IoError(std::string(e.what()) + "; the last checkpoint " + checkpoint.string() +
                          " is intact: make room (or move the folder) and run again with --resume");
    }
  }();
  if (o.json) {
    core::JsonWriter j;
    j.begin_object().field("file", s.file.string()).field("complete", !s.interrupted);
    j.field("grains", s.grains).field("has_piston", s.has_piston);
    if (s.has_piston) {
      j.field("rest_height", s.rest_height);
      j.field("mean_delta", s.mean_delta).field("mean_delta_error", s.mean_delta_error);
    } else {
      j.key("rest_height").null().key("mean_delta").null().key("mean_delta_error").null();
    }
    j.field("averaged_samples", s.averaged_samples).field("final_time", s.final_time);
    j.field("steps", s.steps).field("wall_seconds", s.wall_seconds);
    j.field("steps_per_second", s.steps_per_second);
    j.field("ns_per_grain_step", s.grains > 0 && s.steps_per_second > 0
                                     ? 1e9 / (s.steps_per_second * static_cast<double>(s.grains))
                                     : 0.0);
    j.field("energy_residual", s.energy_residual).field("dissipated", s.dissipated).field("work_in", s.work_in);
    j.field("substeps", s.substeps).field("piston_integrator", s.piston_integrator);
    j.field("stability_warnings", s.stability_warnings);
    j.field("prepared_file", s.prepared_file.string()).field("prepared_reused", s.prepared_reused);
    j.field("prepare_seconds", s.prepare_seconds).field("resumed", s.resumed);
    if (!s.ramp.empty()) {
      j.key("ramp").begin_array();
      for (const auto& p : s.ramp)
        j.begin_object().field("U", p.U).field("direction", p.direction).field("t_start", p.t_start)
            .field("t_end", p.t_end).field("mean_delta", p.mean_delta)
            .field("mean_delta_error", p.mean_delta_error).field("samples", p.samples).end_object();
      j.end_array().key("hysteresis").begin_array();
      for (const auto& h : dynamics::hysteresis_pairs(s.ramp))
        j.begin_object().field("U", h.U).field("up_plateau", static_cast<std::int64_t>(h.up))
            .field("down_plateau", static_cast<std::int64_t>(h.down)).field("difference", h.difference)
            .field("error", h.error).end_object();
      j.end_array();
    }
    std::cout << j.end_object().str();
  } else {
    std::printf("%s %s: N = %lld, Ly(0) = %.6g, t = %.6g (%lld steps, %.3g steps/s)\n",
                s.interrupted ? "interrupted (checkpoint written; continue with --resume)" : "done",
                s.file.string().c_str(), static_cast<long long>(s.grains), s.rest_height, s.final_time,
                static_cast<long long>(s.steps), s.steps_per_second);
    if (s.has_piston)
      std::printf("<delta> = %.6g +- %.2g sigma1 (second half, %lld samples, 10-block error)\n", s.mean_delta,
                  s.mean_delta_error, static_cast<long long>(s.averaged_samples));
    else
      std::printf("no piston in this scene: no dilation to report\n");
    if (!s.ramp.empty()) {
      std::printf("shear.ramp: <delta> over each plateau's second half (10-block errors)\n");
      std::printf("  %8s  %5s  %9s  %9s  %12s  %10s  %7s\n", "U", "dir", "t_start", "t_end", "<delta>",
                  "error", "samples");
      for (const auto& p : s.ramp)
        std::printf("  %8.4g  %5s  %9.4g  %9.4g  %12.6g  %10.2g  %7lld\n", p.U,
                    p.direction > 0 ? "up" : (p.direction < 0 ? "down" : "start"), p.t_start, p.t_end,
                    p.mean_delta, p.mean_delta_error, static_cast<long long>(p.samples));
      for (const auto& h : dynamics::hysteresis_pairs(s.ramp))
        std::printf("  U = %.4g: down - up = %.4g +- %.2g sigma1 (%.1f sigma)\n", h.U, h.difference, h.error,
                    h.error > 0 ? h.difference / h.error : 0.0);
    }
    std::printf("energy residual %.3g against %.3g dissipated; prepared state %s%s\n", s.energy_residual,
                s.dissipated, s.prepared_file.empty() ? "(none)" : s.prepared_file.string().c_str(),
                s.prepared_reused ? " (reused)" : "");
  }
  return s.interrupted ? core::kInterrupted : core::kOk;
}

// --- check ---------------------------------------------------------------------------------
/// The stability report of a scene; exit 2 when it refuses the scene (unless --force).
int check(const Options& o) {
  scene::SceneConfig scene = scene::load_scene(o.scene_file, o.overrides);
  const dynamics::StabilityReport report = dynamics::check_stability(scene);
  if (o.json) {
    core::JsonWriter j;
    j.begin_object().field("scene", o.scene_file.empty() ? std::string("(built-in default)") : o.scene_file.string());
    dynamics::stability_json(j, report);
    j.field("refused", report.refused()).field("forced", report.refused() && o.force);
    std::cout << j.end_object().str();
  } else {
    std::cout << "# dilatancy-sim check " << (o.scene_file.empty() ? "(built-in default scene)" : o.scene_file.string())
              << " (SPEC §6; figures explained in docs/numerics.md, \"Stability check\")\n"
              << dynamics::stability_text(report) << std::flush;
  }
  if (report.refused() && !o.force) return core::kBadInput;
  return core::kOk;
}

// --- bench ---------------------------------------------------------------------------------
int bench(core::CommandLine& cl) {
  dynamics::BenchOptions b;
  const bool json = cl.take_switch("--json");
  auto integer = [&](const char* flag, std::int64_t fallback) {
    const auto text = cl.take_option(flag);
    if (!text) return fallback;
    try {
      std::size_t used = 0;
      const long long v = std::stoll(*text, &used);
      if (used == text->size() && v >= 0) return static_cast<std::int64_t>(v);
    } catch (const std::exception&) {
    }
    throw core::ConfigError(std::string(flag) + " " + *text + ": expected an integer >= 0");
  };
  b.steps = integer("--steps", 0);
  b.grain_steps = integer("--grain-steps", 0);
  b.warmup = integer("--warmup", b.warmup);
  b.repeat = integer("--repeat", b.repeat);
  // --threads 1,2 or --threads 1 --threads 2: the counts timed side by side.
  for (const std::string& list : cl.take_all("--threads")) {
    std::size_t start = 0;
    while (start <= list.size()) {
      const std::size_t comma = std::min(list.find(',', start), list.size());
      const std::string item = list.substr(start, comma - start);
      std::size_t used = 0;
      long long count = 0;
      try {
        count = std::stoll(item, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (item.empty() || used != item.size())
        throw core::ConfigError("--threads " + list + ": expected integers, comma-separated (e.g. 1,2)");
      b.threads.push_back(count);
      start = comma + 1;
    }
  }
  if (cl.take_switch("--team")) {
    const std::int64_t grains = integer("--grains", 4000);
    cl.require_all_consumed({"--json", "--team", "--grains", "--threads", "--help"});
    if (b.threads.size() > 1)
      throw core::ConfigError("bench --team --threads: expected one thread count, got " + std::to_string(b.threads.size()));
    const std::int64_t threads = b.threads.empty() ? 2 : b.threads.front();
    const parallel::TeamProbe probe =
        parallel::probe_team(static_cast<std::size_t>(std::max<std::int64_t>(0, threads)), static_cast<std::size_t>(grains));
    std::cout << (json ? parallel::team_probe_json(probe) : parallel::team_probe_text(probe)) << std::flush;
    return core::kOk;
  }
  if (auto cache = cl.take_option("--cache")) b.cache = *cache;
  b.only = cl.take_all("--case");
  b.overrides = cl.take_all("--set");
  cl.require_all_consumed(
      {"--json", "--steps", "--grain-steps", "--warmup", "--repeat", "--threads", "--cache", "--case", "--set", "--help"});
  b.log = [](const std::string& line) { std::cerr << "bench: " << line << std::endl; };
  const std::vector<dynamics::BenchResult> results = dynamics::run_bench(b);
  std::cout << (json ? dynamics::bench_json(results) : dynamics::bench_table(results)) << std::flush;
  return core::kOk;
}

// --- damping-study -------------------------------------------------------------------------
int damping_study(core::CommandLine& cl, const std::string& command_line) {
  dynamics::DampingStudyOptions o;
  const bool json = cl.take_switch("--json");
  o.quick = cl.take_switch("--quick");
  if (auto out = cl.take_option("--out")) o.out = *out;
  o.overrides = cl.take_all("--set");
  cl.require_all_consumed({"--json", "--quick", "--out", "--set", "--help"});
  if (o.out.empty()) o.out = "build/damping-study";
  o.log = [](const std::string& line) { std::cerr << "damping-study: " << line << std::endl; };
  const dynamics::DampingStudyResult result = dynamics::run_damping_study(o);
  const std::string plot_error = dynamics::write_damping_study(result, o.out, command_line);
  if (!plot_error.empty()) std::cerr << "damping-study: no plot: " << plot_error << std::endl;
  std::cout << (json ? dynamics::damping_study_json(result) : dynamics::damping_study_table(result)) << std::flush;
  return core::kOk;
}

}  // namespace

int main(int argc, char** argv) {
  const core::ToolInfo tool{"dilatancy-sim", kUsage, {"run", "describe", "check", "bench", "sweep", "damping-study", "precision"}};
  return core::run_tool(argc, argv, tool, [&](const std::string& command, core::CommandLine& cl) {
    if (command == "bench") return bench(cl);
    if (command == "damping-study") return damping_study(cl, core::joined_command_line(argc, argv));
    if (command == "sweep") {
      const std::string command_line = core::joined_command_line(argc, argv);
      const bool quiet = std::find(argv, argv + argc, std::string_view("--quiet")) != argv + argc;
      return sweep::sweep_command(cl, command_line, [&](const std::filesystem::path& dir) {
        return app::refinement_near_uc(dir, command_line, [quiet](const std::string& line) {
          if (!quiet) std::cerr << "sweep: " << line << std::endl;
        });
      });
    }
    if (command == "precision") return app::precision_command(cl, core::joined_command_line(argc, argv));
    const Options o = parse(command, cl);
    if (command == "check") return check(o);
    if (command == "describe") {
      scene::SceneConfig scene = scene::load_scene(o.scene_file, o.overrides);
      std::cout << dynamics::describe_scene(scene);
      return static_cast<int>(core::kOk);
    }
    return run(o, core::joined_command_line(argc, argv));
  });
}
