#pragma once
/// `dilatancy-sim bench`: the speed of the sheared paper scene (a bench, not a test). Each case is the built-in scene with a few overrides (N, Lx, law), started from its
/// prepared packing (kept in a cache folder and reused), warmed up, then timed for a fixed
/// number of steps with the observables sampled at the scene's cadence exactly as `run`
/// samples them, but without the HDF5 output. The step is split into force evaluation,
/// neighbour-list checks and rebuilds, integration (the rest of the stepper's step and the
/// energy account) and observables; "other" is the loop itself, so the parts add up to the
/// timed wall time.
///
/// Thread counts (`--threads 1,2`, `--repeat R`): after its warm-up a case times R rounds of
/// `steps` steps per thread count, alternating the counts within a round (in reverse order
/// every other round), all on the one trajectory. As the step gives the same bits with any
/// count (granular_system.hpp), every chunk continues the same run, and the ratio of the counts'
/// medians is measured side by side under the same load.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace dilatancy::dynamics {

/// One case: the default scene with grains.N, box.Lx and contact.law replaced.
///
/// A tiled case (tiles > 1, the scaling cases) is the (N, Lx) case warmed up and then copied
/// `tiles` times side by side along x, walls included, into a box tiles·Lx wide: the same
/// packing in the same developed shear state, tiles·N grains, without preparing them (a
/// preparation of 10⁶ grains would take hours). The piston's mass and load grow with its
/// length, so each column sees the same piston. Its own warm-up is kTiledWarmup steps; its
/// peak resident memory is measured (BenchResult::memory_*).
struct BenchCaseSpec {
  std::string name;          // e.g. "n4000_hooke"
  std::int64_t N = 4000;
  double Lx = 60.0;          // [σ1]; N/Lx fixed, so every case has the same column height
  std::string law = "hooke";
  std::int64_t steps = 0;    // default timed steps (a few seconds on one core)
  std::int64_t tiles = 1;    // > 1: copies of the warmed-up (N, Lx) case along x
};

/// Steps a tiled case runs after tiling, before it is timed (list builds settle).
inline constexpr std::int64_t kTiledWarmup = 100;

/// The default cases, in order: the first is the sheared N = 4000 Hookean scene at U = 14,
/// γ' = 10, the reference case.
[[nodiscard]] std::vector<BenchCaseSpec> default_bench_cases();
/// The scaling cases, run only when named (--case): the N = 4000 case tiled to 16,000,
/// 64,000, 256,000 and 10⁶ grains (n16000_tiled … n1000000_tiled), each timed for about
/// 2.4·10⁸ grain-steps, as n4000_hooke and n1000_hooke are.
[[nodiscard]] std::vector<BenchCaseSpec> scale_bench_cases();

struct BenchOptions {
  std::int64_t steps = 0;        // timed steps per case; 0: each case's default
  /// Timed grain-steps per case when steps is 0: steps = grain_steps / N (0: the defaults).
  std::int64_t grain_steps = 0;
  std::int64_t warmup = 20000;   // untimed steps before (t = 2, as scripts/bench-lammps)
  std::filesystem::path cache;   // prepared packings (empty: build/bench-cache)
  std::vector<std::string> only; // case names to run (empty: all)
  std::vector<std::string> overrides;  // extra --set table.key=value for every case
  /// Thread counts to time, alternating (empty: the scene's integrator.threads, default 1).
  std::vector<std::int64_t> threads;
  std::int64_t repeat = 1;       // rounds of timed chunks per case (≥ 1)
  /// Progress lines (preparation, warm-up), to stderr by the caller; may be empty.
  std::function<void(const std::string&)> log;
};

/// Wall time of the timed steps, split so that the parts add up to `total` [s].
struct BenchBreakdown {
  double total = 0.0;
  double forces = 0.0;            // GranularSystem::operator()
  double neighbor_check = 0.0;    // is_stale_for_next_step, every step
  double neighbor_rebuild = 0.0;  // wrap + cell list + Verlet lists, when stale
  double integration = 0.0;       // the stepper's vector updates + the energy account
  double observables = 0.0;       // finite check, energies, profiles at every sample
  double other = 0.0;             // total − the above: loop, clock reads
};

struct BenchResult {
  std::string name;
  std::int64_t N = 0;
  double Lx = 0.0;
  std::string law;
  int threads = 1;
  std::int64_t sort_every = 0;   // integrator.sort_every in effect (0: grains not renumbered)
  std::int64_t round = 0;        // 0 … repeat − 1: which round of timed chunks
  std::int64_t warmup = 0, steps = 0, samples = 0;
  std::int64_t rebuilds = 0;     // neighbour-list rebuilds during the timed steps
  double contacts_per_grain = 0.0;  // 2 × contacts / N at the last sample
  double listed_pairs_per_grain = 0.0;  // Verlet-list pairs (grain + wall) / N, same time
  double steps_per_second = 0.0;
  double ns_per_grain_step = 0.0;
  double cpu_use = 0.0;          // process CPU time / wall time of the timed steps (< 1: descheduled)
  BenchBreakdown time;
  std::filesystem::path prepared_file;
  bool prepared_reused = false;
  double prepare_seconds = 0.0;  // preparation (or reading it back)
  double warmup_seconds = 0.0;
  std::int64_t tiles = 1;
  /// Tiled cases only (0 otherwise): resident memory of the process just before tiling
  /// (VmRSS), and its peak from there to the end of the case's timed steps (VmHWM, reset
  /// before tiling) [bytes]; (peak − baseline)/N is what the case's grains cost.
  std::int64_t memory_baseline_bytes = 0, memory_peak_bytes = 0;
  double bytes_per_grain = 0.0;
};

/// Resident memory of this process [bytes], from /proc/self/status: now (VmRSS) and the peak
/// since the last reset_peak_memory() (VmHWM); without /proc, peak is getrusage's ru_maxrss
/// (the process's peak) and current −1.
struct ResidentMemory {
  std::int64_t current = -1, peak = -1;
};
[[nodiscard]] ResidentMemory resident_memory();
/// Sets the peak (VmHWM) to the current resident size (Linux ≥ 4.0); false if it could not.
bool reset_peak_memory();

/// Runs the cases in order: one result per case, round and thread count, in the order timed.
/// Throws core::ConfigError for an unknown case name or bad option.
[[nodiscard]] std::vector<BenchResult> run_bench(const BenchOptions& options);

/// One case at one thread count over the rounds: the median steps/s and its ratio to the
/// median of the first thread count timed (the same case), with each round's ratio.
struct BenchSpeedup {
  std::string name;
  int threads = 1;
  double median_steps_per_second = 0.0;
  double ratio = 1.0;                 // median / median of the first thread count
  std::vector<double> round_ratios;   // steps/s / steps/s of the first count, round by round
  /// The median of round_ratios: each is two timings next to each other, so on a host whose
  /// cores change speed by spells it measures the code better than `ratio` does
  /// (docs/performance.md, "Session 12").
  double median_round_ratio = 1.0;
};
[[nodiscard]] std::vector<BenchSpeedup> bench_speedups(const std::vector<BenchResult>& results);

/// `--json`: {"version", "cases": [{"name", "N", "law", "threads", "steps_per_second",
/// "ns_per_grain_step", "cpu_use", "Lx", "steps", "warmup", "seconds", "samples", "rebuilds",
/// "contacts_per_grain", "listed_pairs_per_grain", "fractions": {"forces", "neighbor_check",
/// "neighbor_rebuild", "integration", "observables", "other"}, "prepared_file",
/// "prepared_reused", "round", "tiles", "memory_baseline_bytes", "memory_peak_bytes",
/// "bytes_per_grain"}, …], "speedups": [{"name", "threads", "median_steps_per_second",
/// "ratio", "round_ratios", "median_round_ratio"}, …]}, the fractions of the timed wall time summing to 1.
[[nodiscard]] std::string bench_json(const std::vector<BenchResult>& results);
/// The same as a table, one line per case, with the breakdown in percent.
[[nodiscard]] std::string bench_table(const std::vector<BenchResult>& results);

}  // namespace dilatancy::dynamics
