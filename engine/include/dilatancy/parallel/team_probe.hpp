#pragma once
/// What handing work between cores costs on this machine (`dilatancy-sim bench --team`): the
/// floor under the two-thread speed-up of a step, which makes a handful of team runs of a few
/// microseconds each (docs/performance.md, "Session 9").
///
///   - a cache line's round trip between two threads (one writes, the other answers);
///   - a ThreadTeam run whose chunks do nothing: the hand-off alone;
///   - a kick-drift pass (v += ½ a dt; q += v dt over x and y) over `grains` grains, each
///     member on arrays of its own (no line shared, page-aligned): on one thread, both halves
///     one after the other, and on the team, one half each;
///   - the same pass on the team in the engine's layout: q, v, a each one [x | y] array, a
///     member's grains one block of x and of y, cut at a multiple of 64 grains. What it costs
///     beyond the private arrays is what the layout costs (lines and prefetches that cross
///     between the members' blocks, docs/performance.md, "Session 10").
///   - each core's speed over time: every thread of the team at once runs the pass on arrays
///     of its own in slices of a few microseconds for about a second, each slice timed. A
///     shared host may run a vCPU at full speed or far slower by spells of its own (here two
///     modes 1.75x apart, spells of 0.1 ms to seconds: docs/performance.md, "Session 12"); a
///     team's step then waits for the slower member whenever the two are in different modes,
///     which no cut of the work made ahead can follow.
/// Times are medians over rounds, each of many repetitions.
#include <cstddef>
#include <string>
#include <vector>

namespace dilatancy::parallel {

struct TeamProbe {
  std::size_t threads = 2;
  std::size_t grains = 0;           // of the pass, all members together
  double line_round_trip_ns = 0.0;  // one write seen and answered by the other thread
  double line_round_trip_min_ns = 0.0, line_round_trip_max_ns = 0.0;  // over the rounds
  double empty_run_us = 0.0;        // ThreadTeam::run with chunks that do nothing
  double pass_one_thread_us = 0.0;  // the pass over all grains on the calling thread
  double pass_team_us = 0.0;        // the same grains, one block a member, on the team
  double pass_team_shared_us = 0.0; // the same on the team, in the engine's [x | y] arrays

  /// One thread's slices of the spell probe: the 10th, 50th and 90th percentile of a slice's
  /// time [µs], and the share of slices slower than kSlowSlice × its 10th percentile.
  struct CoreSpeed {
    double p10_us = 0.0, p50_us = 0.0, p90_us = 0.0, slow_share = 0.0;
  };
  /// A slice this much slower than the thread's fast (10th-percentile) slice is in a slow
  /// spell: the modes measured here are 1.75x apart, a mode's own scatter ±10 %.
  static constexpr double kSlowSlice = 1.3;
  /// Bins of the spell probe's time line, over which a thread's median slice says its mode.
  static constexpr double kSpellBinSeconds = 0.01;
  double spell_probe_seconds = 0.0;
  std::vector<CoreSpeed> cores;     // per thread
  double bins_all_fast = 0.0;       // share of the bins with every thread fast
  double bins_mixed = 0.0;          // … with some fast and some slow: a team waits then
};

/// Measures the above on a team of `threads` (≥ 2) for a pass over `grains` grains.
[[nodiscard]] TeamProbe probe_team(std::size_t threads, std::size_t grains);

/// The spell probe alone, into p.cores, p.bins_*, p.spell_probe_seconds: `threads` threads at
/// once (1 … ThreadTeam::kMaxSize), each timing slices of kick-drift passes over 4000 grains
/// of its own for `seconds`; per thread its slices' percentiles and slow share, and over the
/// bins of the common time line the shares with every thread fast and with some fast and
/// some slow (bins where a thread made no slice are left out).
void probe_core_speeds(TeamProbe& p, std::size_t threads, double seconds);

/// A table (text) or one JSON object of the probes.
[[nodiscard]] std::string team_probe_text(const TeamProbe& p);
[[nodiscard]] std::string team_probe_json(const TeamProbe& p);

}  // namespace dilatancy::parallel
