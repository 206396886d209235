#pragma once
/// Plain-data configuration described once (STYLE P6). A configuration struct provides
///   template <class F> void describe(Cfg&, F&& field)
/// which calls field(key, member, description, bound) for every member. The same description
/// feeds the TOML reader, the command-line flags, --help and the HDF5 attributes, so a key can
/// never be known to one of them and not the others.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

namespace dilatancy::core {

/// The allowed values of a numeric parameter: an interval, open or closed at each end, always
/// finite (NaN and ±inf are never valid). `allowed` is the text the error message shows.
struct Bound {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = true;
  bool hi_open = true;
  std::string_view allowed = "a finite number";

  [[nodiscard]] bool admits(double v) const noexcept {
    if (!std::isfinite(v)) return false;
    if (lo_open ? !(v > lo) : !(v >= lo)) return false;
    if (hi_open ? !(v < hi) : !(v <= hi)) return false;
    return true;
  }
};

namespace bounds {
inline constexpr double inf = std::numeric_limits<double>::infinity();
inline constexpr Bound finite{};
inline constexpr Bound positive{0.0, inf, true, true, "a finite number > 0"};
inline constexpr Bound non_negative{0.0, inf, false, true, "a finite number >= 0"};
inline constexpr Bound unit_interval_open_closed{0.0, 1.0, true, false, "a number in (0, 1]"};
inline constexpr Bound at_least_two{2.0, inf, false, true, "an integer >= 2"};
inline constexpr Bound at_least_one{1.0, inf, false, true, "an integer >= 1"};
}  // namespace bounds

/// Levenshtein distance, for "did you mean" suggestions on misspelt keys and flags.
std::size_t edit_distance(std::string_view a, std::string_view b);

}  // namespace dilatancy::core
