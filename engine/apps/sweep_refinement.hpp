#pragma once
/// The data side of `[sweep] refine` (docs/sweeps.md): U_c of every (law, γ') group from the
/// sweep folder's runs (dilatancy-fit collect's method, fit/uc_estimate.hpp) and the new U to
/// run next to it. The engine's sweep runs them; it does not link the fitting library itself.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "dilatancy/sweep/sweep_plan.hpp"

namespace dilatancy::app {

/// Per group with a U_c estimate: fit::suggest_refinement's values not yet run in the group.
/// A group is left out (pinned down) when its bracket [U_below, U_above] is already no wider
/// than 2 ε(U_c): a finer grid would only resolve the statistical error. `log` gets one line
/// per group.
[[nodiscard]] std::vector<sweep::RefinementRequest> refinement_near_uc(
    const std::filesystem::path& dir, const std::string& command_line,
    const std::function<void(const std::string&)>& log);

}  // namespace dilatancy::app
