#pragma once
/// How a team's cut follows its members' measured times (GranularSystem's force cut, issue 5).
///
/// A cut gives member t the share s_t of a modelled work (Σ s_t = 1). The model is wrong by a
/// few per cent, not the same way for every scene, and a member's core may run slower than
/// another's on a shared host: in docs/performance.md ("Session 11") the worker's block took
/// 5-20 % longer than the caller's. So at each new cut the shares move towards the ones that
/// would have equalised the members' times under the previous cut: member t did its work at
/// speed u_t = work_t / time_t, and times are equal when s_t ∝ u_t. The shares go half way
/// there (the speed belongs to the region as much as to the member, so a full step could
/// overshoot), with a floor, and sum to 1 again. The timings decide only who does what, never
/// a result's bits.
#include <algorithm>
#include <cstddef>
#include <span>

namespace dilatancy::parallel {

/// What one member did under the current cut.
struct MemberTiming {
  double modeled_work = 0.0;  // the modelled work of its share
  double busy_seconds = 0.0;  // wall time of its evaluations
  std::size_t evaluations = 0;
};

/// Evaluations a cut must have been timed over before the next cut follows the timings: one
/// evaluation's time is mostly the host's mood (docs/performance.md, "Session 12").
inline constexpr std::size_t kTimedEvaluations = 8;

/// No member below this fraction of an equal share: a member's one slow spell must not leave
/// it without work (and the team's chunks without work to take).
inline constexpr double kShareFloor = 0.25;

/// shares[t] ← max(floor, ½ shares[t] + ½ u_t / Σ u), then all divided by their sum. Returns
/// false, and leaves the shares as they are, when some member has fewer than kTimedEvaluations
/// evaluations, no time or no work (a fresh cut, or a member that did nothing to learn from),
/// or when the spans differ in length.
inline bool follow_timings(std::span<double> shares, std::span<const MemberTiming> members) noexcept {
  if (shares.size() != members.size() || shares.empty()) return false;
  double speed_sum = 0.0;
  for (const MemberTiming& m : members) {
    if (m.evaluations < kTimedEvaluations || !(m.busy_seconds > 0.0) || !(m.modeled_work > 0.0)) return false;
    speed_sum += m.modeled_work / m.busy_seconds;
  }
  const double floor = kShareFloor / static_cast<double>(members.size());
  double total = 0.0;
  for (std::size_t t = 0; t < members.size(); ++t) {
    const double speed = members[t].modeled_work / members[t].busy_seconds;
    shares[t] = std::max(floor, 0.5 * shares[t] + 0.5 * speed / speed_sum);
    total += shares[t];
  }
  for (double& s : shares) s /= total;
  return true;
}

}  // namespace dilatancy::parallel
