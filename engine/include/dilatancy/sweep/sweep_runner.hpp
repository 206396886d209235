#pragma once
/// Running a sweep's points (issue 6): each point is a child process of this binary,
///   /proc/self/exe run DIR/scene.toml --out DIR/runs/NAME.h5 --set ... --resume --json --quiet
/// so a crash of one point cannot take the sweep down; its stderr goes to DIR/logs/NAME.log.
///
/// - Pool: at most `jobs` children at once (default: the cores this process may use).
/// - Ranks: under mpirun (OMPI_COMM_WORLD_RANK/SIZE, or PMI_RANK/PMI_SIZE) rank r of n takes
///   the rows r, r + n, r + 2n, … with a pool of 1 by default; no MPI library is linked.
/// - One row: `--point K` (Slurm job arrays: K = SLURM_ARRAY_TASK_ID).
/// - A point starts only when its prepared packing exists, or when this process can take the
///   packing's lock and so makes it (the group leader): a packing is made once, by one child,
///   and every other U of its (γ', law, seed) reuses it, across processes too.
/// - Done points are skipped, interrupted ones resumed from their checkpoints, failed ones
///   retried only with retry_failed. SIGINT/SIGTERM are forwarded to the children, which
///   checkpoint and exit 130: their points are recorded interrupted, not failed. A child gets
///   SIGTERM also when the sweep process dies (PR_SET_PDEATHSIG), so nothing runs on unowned.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "dilatancy/sweep/sweep_plan.hpp"
#include "dilatancy/sweep/sweep_store.hpp"

namespace dilatancy::sweep {

/// This process's place among the processes that share the sweep.
struct Ranks {
  int rank = 0;
  int size = 1;
  std::string source;  // the environment variable it came from ("" = not under MPI)
};
/// From OMPI_COMM_WORLD_RANK/SIZE, else PMI_RANK/PMI_SIZE, else rank 0 of 1. ConfigError for
/// a value that is not an integer or a rank outside [0, size).
[[nodiscard]] Ranks ranks_from_environment();

/// The cores this process may run on (its CPU affinity: Slurm and taskset restrict it).
[[nodiscard]] int available_cores();

struct RunnerOptions {
  int jobs = 1;                         // children at once
  bool retry_failed = false;
  bool force = false;  // pass --force to every child: run points the stability check refuses
  std::optional<std::size_t> only_row;  // --point K: exactly this row
  Ranks ranks;
  std::function<void(const std::string&)> log;  // one line per event (start, end); may be empty
};

struct PointOutcome {
  const SweepPoint* point = nullptr;
  PointRecord record;
  bool mine = false;         // assigned to this process (its rows, or the --point row)
  bool ran_here = false;     // attempted by this process in this call
  bool held_elsewhere = false;  // another process ran it while this one wanted to
};

struct SweepReport {
  std::vector<PointOutcome> points;  // every point of the sweep, in row order
  double wall_seconds = 0.0;         // of this call
  bool interrupted = false;          // a signal stopped it
  int jobs = 1;
  Ranks ranks;
  [[nodiscard]] std::size_t count(PointState state) const;
  /// Every point assigned to this process is done.
  [[nodiscard]] bool mine_done() const;
};

/// Runs this process's share of the sweep (store.initialize must have been called).
[[nodiscard]] SweepReport run_sweep(const SweepPlan& plan, const SweepStore& store, const RunnerOptions& options);

/// The report of a sweep without running anything (--dry-run, or after --slurm).
[[nodiscard]] SweepReport inspect_sweep(const SweepPlan& plan, const SweepStore& store, const RunnerOptions& options);

/// The child's command line for a point, after the executable (`force`: with --force).
[[nodiscard]] std::vector<std::string> child_arguments(const SweepStore& store, const SweepPoint& point,
                                                       bool force = false);

/// DIR/sweep.slurm: a job array, one task per row, each `sweep FILE --dir DIR --point K`.
/// Returns its path. `executable` and `sweep_file` should be absolute.
std::filesystem::path write_slurm_script(const SweepPlan& plan, const SweepStore& store,
                                         const std::filesystem::path& executable,
                                         const std::filesystem::path& sweep_file, bool retry_failed,
                                         bool force, const std::string& command_line);

/// The summary as text (a table of points) and as one JSON object.
[[nodiscard]] std::string report_text(const SweepReport& report, const SweepStore& store);
[[nodiscard]] std::string report_json(const SweepReport& report, const SweepStore& store);

}  // namespace dilatancy::sweep
