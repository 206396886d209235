#pragma once
/// The median of a sample: the middle value, or the mean of the two middle ones for an even
/// count; 0 for an empty sample. The bench's figures over their rounds (bench, bench --team).
#include <algorithm>
#include <cstddef>
#include <vector>

namespace dilatancy::core {

[[nodiscard]] inline double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const std::size_t half = values.size() / 2;
  return values.size() % 2 == 1 ? values[half] : 0.5 * (values[half - 1] + values[half]);
}

}  // namespace dilatancy::core
