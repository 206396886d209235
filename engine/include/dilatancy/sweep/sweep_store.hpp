#pragma once
/// A sweep's directory: what it runs, what state every point is in, and the files it makes.
///
///   DIR/scene.toml          the shared scene, resolved (every key): the children's scene file
///   DIR/points.tsv          the points (row, name, U, gamma, law, seed, file), written once
///   DIR/manifest.tsv        points.tsv plus each point's state, rewritten on every change
///   DIR/state/NAME.state    what is recorded about one point (key=value lines)
///   DIR/locks/NAME.lock     held while the point runs (by the sweep process and its child)
///   DIR/locks/prepare-*.lock  held while a prepared packing is being made
///   DIR/runs/NAME.h5        the run file (NAME.h5.partial, NAME.h5.checkpoint while running)
///   DIR/logs/NAME.log       the stderr of every attempt, each opened by a "# attempt" line
///   DIR/logs/NAME.json      the last attempt's stdout (the run's --json summary)
///
/// Every file is replaced atomically (written beside, then renamed), and a point's state file
/// is only ever written by the process that holds the point's lock, so several processes can
/// work on one sweep and a kill at any moment leaves every file whole (docs/sweeps.md).
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "dilatancy/sweep/file_lock.hpp"
#include "dilatancy/sweep/sweep_plan.hpp"

namespace dilatancy::sweep {

/// pending: never run. running: its lock is held (by this or another process). done: its run
/// file is complete. failed: the last attempt stopped with an error (exit code and reason
/// recorded); retried only on request. interrupted: stopped by a signal, or its process died;
/// resumed from its checkpoint by the next sweep.
enum class PointState { pending, running, done, failed, interrupted };

[[nodiscard]] std::string_view state_name(PointState state) noexcept;

/// What is known about one point: its state file, reconciled with the files and the lock.
struct PointRecord {
  PointState state = PointState::pending;
  int attempts = 0;
  int exit_code = 0;             // of the last attempt; 128 + N when killed by signal N
  std::string reason;            // failed / interrupted: why, with the last line of its stderr
  double wall_seconds = 0.0;     // of the last attempt, as the sweep measured it
  std::string prepared;          // "made", "reused" or "" (unknown or no preparation)
  bool resumed = false;          // the last attempt continued from a checkpoint
  std::string host;              // who ran the last attempt: host, pid, MPI rank
  long long pid = 0;
  int rank = 0;
  std::string started, finished; // UTC, ISO 8601
};

class SweepStore {
 public:
  /// A view of DIR; nothing is created (see initialize).
  explicit SweepStore(std::filesystem::path dir);

  /// Creates the layout and writes scene.toml and points.tsv the first time; afterwards checks
  /// that they match `plan` (ConfigError: DIR holds another sweep). Safe when several
  /// processes initialize the same DIR at once.
  void initialize(const SweepPlan& plan) const;
  /// The check of initialize alone, writing nothing: ConfigError when DIR holds another sweep.
  void verify(const SweepPlan& plan) const;

  [[nodiscard]] const std::filesystem::path& dir() const noexcept { return dir_; }
  [[nodiscard]] std::filesystem::path scene_file() const { return dir_ / "scene.toml"; }
  [[nodiscard]] std::filesystem::path manifest_file() const { return dir_ / "manifest.tsv"; }
  [[nodiscard]] std::filesystem::path run_file(const SweepPoint& p) const;
  [[nodiscard]] std::filesystem::path checkpoint_file(const SweepPoint& p) const;
  [[nodiscard]] std::filesystem::path log_file(const SweepPoint& p) const;
  [[nodiscard]] std::filesystem::path summary_file(const SweepPoint& p) const;
  /// The prepared packing the point starts from (empty when the scene has no preparation).
  [[nodiscard]] std::filesystem::path prepared_file(const SweepPoint& p) const;

  /// The point's record: its state file, then what the files say — a complete run file is
  /// done; a held lock is running; a recorded "running" whose lock is free is interrupted
  /// (its process died). `own_lock`: the caller holds the point's lock, so it is not asked.
  [[nodiscard]] PointRecord read(const SweepPoint& p, bool own_lock = false) const;
  /// Replaces the point's state file atomically. Only the holder of the point's lock calls it.
  void write(const SweepPoint& p, const PointRecord& record) const;

  /// The point's lock, or nullopt when another process runs it.
  [[nodiscard]] std::optional<FileLock> claim(const SweepPoint& p) const;
  /// The lock of the point's prepared packing, or nullopt when another process makes it.
  [[nodiscard]] std::optional<FileLock> claim_preparation(const SweepPoint& p) const;
  /// True when another open file holds the preparation lock.
  [[nodiscard]] bool preparation_held(const SweepPoint& p) const;

  /// Rewrites manifest.tsv from every point's record (serialized by a lock, atomic).
  void write_manifest(const SweepPlan& plan) const;

 private:
  void check_definition(const SweepPlan& plan, bool write_missing) const;
  [[nodiscard]] std::filesystem::path state_file(const SweepPoint& p) const;
  [[nodiscard]] std::filesystem::path lock_file(const SweepPoint& p) const;
  [[nodiscard]] std::filesystem::path preparation_lock_file(const SweepPoint& p) const;
  std::filesystem::path dir_;
};

/// The text of points.tsv for a plan (also the first columns of manifest.tsv).
[[nodiscard]] std::string points_table(const SweepPlan& plan);

/// Writes `text` to `file` atomically: a temporary beside it (unique to this process), flushed
/// to disk, then renamed over the old file, so a reader sees the old or the new file, whole.
void write_file_atomically(const std::filesystem::path& file, std::string_view text);

}  // namespace dilatancy::sweep
