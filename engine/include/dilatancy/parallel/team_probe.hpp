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
/// Times are medians over rounds, each of many repetitions.
#include <cstddef>
#include <string>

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
};

/// Measures the above on a team of `threads` (≥ 2) for a pass over `grains` grains.
[[nodiscard]] TeamProbe probe_team(std::size_t threads, std::size_t grains);

/// A table (text) or one JSON object of the probes.
[[nodiscard]] std::string team_probe_text(const TeamProbe& p);
[[nodiscard]] std::string team_probe_json(const TeamProbe& p);

}  // namespace dilatancy::parallel
