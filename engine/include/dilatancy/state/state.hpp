#pragma once
/// The integrated state and the constants beside it (STYLE P3).
///
/// Positions and velocities are struct-of-arrays inside one contiguous vector, so odeint's
/// default range algebra steps them unchanged:  q = [x_0 .. x_{n-1} | y_0 .. y_{n-1}].
/// Per-grain constants (radius, species, mass) live apart in `Grains`: they are not integrated.
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

namespace dilatancy::state {

/// 2n numbers, x block then y block: [x_0..x_{n-1} | y_0..y_{n-1}]  // [σ1] or [σ1/τ], τ = sqrt(σ1/g)
using Coords = std::vector<double>;

/// Views of the x and y blocks of one Coords; T is const for a const Coords.
template <class T>
struct Components {
  std::span<T> x, y;
};

/// Splits q (size ≥ 2n) into its x and y blocks. Const-correct: a const vector gives
/// Components<const double>, so a read-only caller cannot write through the view.
template <class Vec>
auto components(Vec& q, std::size_t n) {
  using T = std::remove_reference_t<decltype(q[0])>;
  return Components<T>{{q.data(), n}, {q.data() + n, n}};
}

/// Number of grains held by a position or velocity vector.
[[nodiscard]] inline std::size_t grain_count(const Coords& q) noexcept { return q.size() / 2; }

/// Per-grain constants (SPEC §1): radii R_i, species (0: σ1, 1: σ2) and the common mass
/// (mass does not scale with size).
struct Grains {
  std::vector<double> radius;         // [σ1] R_i
  std::vector<std::uint8_t> species;  // 0 or 1
  double mass = 1.0;                  // [m]

  [[nodiscard]] std::size_t size() const noexcept { return radius.size(); }
};

}  // namespace dilatancy::state
