#include "sweep_refinement.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/fit/collect.hpp"
#include "dilatancy/fit/uc_estimate.hpp"

namespace dilatancy::app {

std::vector<sweep::RefinementRequest> refinement_near_uc(const std::filesystem::path& dir,
                                                         const std::string& command_line,
                                                         const std::function<void(const std::string&)>& log) {
  using core::format_double;
  const auto short_number = [](double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.4g", v);
    return std::string(text);
  };
  const fit::CollectResult collected = fit::collect(dir, {}, command_line);
  std::vector<sweep::RefinementRequest> requests;
  for (const fit::UcEstimate& e : collected.table.uc) {
    const std::string group = e.law + " gamma' = " + format_double(e.gamma);
    if (!e.estimated) {
      if (log) log("refinement: " + group + ": no U_c estimate (" + e.warning + "); not refined");
      continue;
    }
    const std::string estimate = "U_c = " + short_number(e.U_c) + " +- " + short_number(e.U_c_error) +
                                 (e.bracketed ? "" : " (extrapolated)");
    if (e.bracketed && std::fabs(e.U_above - e.U_below) <= 2.0 * e.U_c_error) {
      if (log) log("refinement: " + group + ": " + estimate + ", bracket [" + format_double(e.U_below) + ", " +
                   format_double(e.U_above) + "] within 2 errors: pinned down");
      continue;
    }
    sweep::RefinementRequest r{e.law, e.gamma, {}};
    for (const double U : fit::suggest_refinement(e)) {
      const bool run_already = std::any_of(collected.table.points.begin(), collected.table.points.end(),
                                           [&](const fit::CollectedPoint& p) {
                                             return p.law == e.law && p.gamma == e.gamma && p.U == U;
                                           });
      if (!run_already) r.U.push_back(U);
    }
    if (log) log("refinement: " + group + ": " + estimate + ", " + std::to_string(r.U.size()) + " new U");
    if (!r.U.empty()) requests.push_back(std::move(r));
  }
  return requests;
}

}  // namespace dilatancy::app
