#pragma once
/// Flat pair lists shared by the neighbour searches (all_pairs, VerletList): two index arrays
/// per pair class, no per-pair objects, so the force loop streams through contiguous memory.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace dilatancy::neighbor {

/// Pair k is (first[k], second[k]).
struct PairIndices {
  std::vector<std::uint32_t> first, second;

  [[nodiscard]] std::size_t size() const noexcept { return first.size(); }
  void clear() noexcept {
    first.clear();
    second.clear();
  }
  void push_back(std::uint32_t a, std::uint32_t b) {
    first.push_back(a);
    second.push_back(b);
  }
  /// Appends from's pairs [begin, end), in order.
  void append(const PairIndices& from, std::size_t begin, std::size_t end) {
    const auto b = static_cast<std::ptrdiff_t>(begin), e = static_cast<std::ptrdiff_t>(end);
    first.insert(first.end(), from.first.begin() + b, from.first.begin() + e);
    second.insert(second.end(), from.second.begin() + b, from.second.begin() + e);
  }
  void append(const PairIndices& from) { append(from, 0, from.size()); }
};

/// Every candidate pair of a scene, by class.
///   grains: grain i – grain j, each unordered pair once;
///   bottom: (grain i, disk w of the bottom row, centre (x_w, 0));
///   top:    (grain i, disk w of the piston row, centre (x_w + X, Y)).
struct NeighborPairs {
  PairIndices grains, bottom, top;
};

/// The one test every search uses, so the oracle and the lists agree bit for bit:
/// dx² + dy² < reach², with reach = R_i + R_j + skin.  // [σ1]
[[nodiscard]] inline bool within(double dx, double dy, double reach) noexcept {
  return dx * dx + dy * dy < reach * reach;
}

}  // namespace dilatancy::neighbor
