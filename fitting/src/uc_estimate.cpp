#include "dilatancy/fit/uc_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <utility>

#include "dilatancy/core/error.hpp"

namespace dilatancy::fit {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string short_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

void add_warning(UcEstimate& e, const std::string& text) {
  if (!e.warning.empty()) e.warning.append("; ");
  e.warning.append(text);
}

UcEstimate no_estimate(UcEstimate e, const std::string& why) {
  e.estimated = false;
  e.U_c = e.U_c_error = kNaN;
  add_warning(e, why);
  return e;
}

/// Rounds to three significant digits: a U someone will type into a sweep file.
double three_digits(double v) {
  if (!(v > 0.0)) return v;
  // Scale by an exact power of ten, so that the division gives the double nearest the decimal.
  const int digits = 2 - static_cast<int>(std::floor(std::log10(v)));
  const double scale = std::pow(10.0, std::abs(digits));
  return digits >= 0 ? std::round(v * scale) / scale : std::round(v / scale) * scale;
}

}  // namespace

UcEstimate estimate_uc(std::vector<DeltaAtU> points, double threshold, std::string_view axis) {
  const bool log_axis = axis == "logU";
  if (!log_axis && axis != "U")
    throw core::ConfigError("--uc-axis = " + std::string(axis) + ": expected \"U\" or \"logU\"");
  UcEstimate e;
  e.threshold = threshold;
  e.U_below = e.U_above = e.delta_below = e.delta_above = kNaN;
  e.delta_below_error = e.delta_above_error = kNaN;
  if (log_axis) {
    const auto non_positive = std::erase_if(points, [](const DeltaAtU& p) { return !(p.U > 0.0); });
    if (non_positive > 0)
      add_warning(e, std::to_string(non_positive) + " point(s) with U <= 0 left out of the ln U axis");
  }
  std::sort(points.begin(), points.end(),
            [](const DeltaAtU& a, const DeltaAtU& b) { return a.U < b.U; });
  e.points = static_cast<std::int64_t>(points.size());
  const std::string axis_text = log_axis ? "(ln U, <delta>)" : "(U, <delta>)";
  if (points.size() < 2) {
    e.method = "none";
    return no_estimate(e, std::to_string(points.size()) +
                              " distinct U: at least 2 are needed for U_c");
  }

  const std::size_t n = points.size();
  auto above = [&](std::size_t i) { return points[i].delta >= threshold; };
  std::vector<std::size_t> crossings, upward;
  for (std::size_t i = 0; i + 1 < n; ++i)
    if (above(i) != above(i + 1)) {
      crossings.push_back(i);
      if (!above(i)) upward.push_back(i);
    }
  std::size_t a = 0;
  if (!crossings.empty()) {
    // U_c is the speed below which there is no dilation: the last rise through the threshold.
    a = upward.empty() ? crossings.back() : upward.back();
    e.bracketed = true;
    e.method = "linear interpolation in " + axis_text + " between the bracketing U";
    if (crossings.size() > 1) {
      std::string list;
      for (const std::size_t i : crossings)
        list.append(list.empty() ? "" : ", ")
            .append(short_number(points[i].U))
            .append("-")
            .append(short_number(points[i + 1].U));
      add_warning(e, "<delta>(U) crosses the threshold " + std::to_string(crossings.size()) +
                         " times (U in " + list + "); the last " +
                         (upward.empty() ? "crossing" : "upward crossing") + " is used");
    }
    if (upward.empty())
      add_warning(e, "<delta> falls through the threshold as U grows: not the expected onset");
  } else {
    const bool all_below = !above(0);
    a = all_below ? n - 2 : 0;
    e.bracketed = false;
    e.method = std::string("linear extrapolation in ") + axis_text + " from the two " +
               (all_below ? "highest" : "lowest") + " U";
  }
  const DeltaAtU& pa = points[a];
  const DeltaAtU& pb = points[a + 1];
  e.U_below = pa.U;
  e.U_above = pb.U;
  e.delta_below = pa.delta;
  e.delta_above = pb.delta;
  e.delta_below_error = pa.error;
  e.delta_above_error = pb.error;

  const double ua = log_axis ? std::log(pa.U) : pa.U;
  const double ub = log_axis ? std::log(pb.U) : pb.U;
  const double dd = pb.delta - pa.delta;
  if (!e.bracketed && !(dd > 0.0))
    return no_estimate(e, "<delta> does not rise with U between U = " + short_number(pa.U) +
                              " and " + short_number(pb.U) + ": cannot extrapolate to the threshold");
  const double t = (threshold - pa.delta) / dd;
  const double uc = ua + t * (ub - ua);
  const double uc_error = std::fabs((ub - ua) / dd) *
                          std::sqrt((1.0 - t) * (1.0 - t) * pa.error * pa.error +
                                    t * t * pb.error * pb.error);
  e.U_c = log_axis ? std::exp(uc) : uc;
  e.U_c_error = log_axis ? e.U_c * uc_error : uc_error;
  if (!(e.U_c > 0.0))
    return no_estimate(e, "the line extrapolates to U_c = " + short_number(e.U_c) +
                              " <= 0: every run dilated; run at smaller U");
  if (!std::isfinite(e.U_c) || !std::isfinite(e.U_c_error))
    return no_estimate(e, "U_c is not finite (non-finite error bars?)");
  e.estimated = true;
  if (std::fabs(dd) < 2.0 * std::hypot(pa.error, pb.error))
    add_warning(e, "the two points differ by less than 2 error bars: the error of U_c is a "
                   "first-order estimate and too small; run longer or more seeds");
  if (!e.bracketed) {
    const double nearest = e.U_c > pb.U ? pb.U : pa.U;
    add_warning(e, "extrapolated by " + short_number(std::fabs(e.U_c - nearest)) +
                       " in U beyond the data (U = " + short_number(nearest) + ")");
  }
  return e;
}

std::vector<DeltaAtU> average_over_seeds(const std::vector<CollectedPoint>& group) {
  std::map<double, std::vector<const CollectedPoint*>> by_u;
  for (const auto& p : group)
    if (std::isfinite(p.mean_delta) && std::isfinite(p.mean_delta_error))
      by_u[p.U].push_back(&p);
  std::vector<DeltaAtU> out;
  for (const auto& [u, runs] : by_u) {
    const double n = static_cast<double>(runs.size());
    double sum = 0.0, sum_error2 = 0.0;
    for (const auto* r : runs) {
      sum += r->mean_delta;
      sum_error2 += r->mean_delta_error * r->mean_delta_error;
    }
    const double mean = sum / n;
    double error = std::sqrt(sum_error2) / n;
    if (runs.size() >= 2) {
      double scatter2 = 0.0;
      for (const auto* r : runs) scatter2 += (r->mean_delta - mean) * (r->mean_delta - mean);
      error = std::max(error, std::sqrt(scatter2 / (n - 1.0) / n));
    }
    out.push_back({u, mean, error});
  }
  return out;
}

std::vector<UcEstimate> estimate_uc(const std::vector<CollectedPoint>& points,
                                    const UcOptions& options) {
  std::map<std::pair<std::string, double>, std::vector<CollectedPoint>> groups;
  for (const auto& p : points) groups[{p.law, p.gamma}].push_back(p);
  std::vector<UcEstimate> out;
  for (const auto& [key, group] : groups) {
    const double threshold = options.uc_threshold.value_or(group.front().sigma);
    UcEstimate e = estimate_uc(average_over_seeds(group), threshold, options.uc_axis);
    e.law = key.first;
    e.gamma = key.second;
    const auto other_sigma = [&](const CollectedPoint& p) { return p.sigma != threshold; };
    if (!options.uc_threshold && std::any_of(group.begin(), group.end(), other_sigma))
      add_warning(e, "the runs differ in grains.sigma1; the threshold is the first one's (" +
                         short_number(threshold) + "); give --uc-threshold");
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<double> suggest_refinement(const UcEstimate& e) {
  if (!e.estimated) return {};
  std::vector<double> u;
  if (e.bracketed) {
    u = {0.5 * (e.U_below + e.U_c), e.U_c, 0.5 * (e.U_c + e.U_above)};
  } else {
    const double nearest = e.U_c > e.U_above ? e.U_above : e.U_below;
    const double w = std::max(2.0 * e.U_c_error, 0.2 * std::fabs(e.U_c - nearest));
    u = {e.U_c - w, e.U_c, e.U_c + w};
  }
  std::vector<double> out;
  for (const double v : u)
    if (v > 0.0) out.push_back(three_digits(v));
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace dilatancy::fit
