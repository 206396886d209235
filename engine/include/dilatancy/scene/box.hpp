#pragma once
/// The simulation box: periodic in x with period Lx, bounded in y by the walls (SPEC §1).
///
/// Written as jax-md's pair of boundary functions (space.periodic): `dx` is the displacement
/// (minimum image) and `shift` moves a point and wraps it back into the cell. Only x is
/// periodic, so only x has these functions; y displacements are plain differences.
#include <cmath>

namespace dilatancy::scene {

struct Box {
  double Lx;  // [σ1] period in x (SPEC §1: 60)

  /// Minimum-image displacement: the d' ≡ x_i − x_j (mod Lx) with |d'| ≤ Lx/2.
  /// Positions need not be wrapped: any finite difference works, a few Lx or a million.
  /// For |x_i − x_j| ≤ Lx/2 the result is the plain difference, bit for bit; beyond it is the
  /// IEEE remainder of the difference by Lx, which is exact, so the only rounding is the one in
  /// x_i − x_j itself. A tie |d| = Lx/2 is returned unchanged (both images are equally near).
  /// For Lx/2 < |d| < 3Lx/2 the remainder is d ∓ Lx, and that subtraction is exact (Sterbenz:
  /// Lx/2 ≤ |d| ≤ 2Lx), so it is computed without libm, as a select: the grain pairs (positions wrapped at each list rebuild) never leave that
  /// range, only the piston's (X = U·t is never wrapped) reach the libm call.
  [[nodiscard]] double dx(double x_i, double x_j) const noexcept { return image(x_i - x_j); }

  /// The minimum image of a difference d already taken: dx(x_i, x_j) is image(x_i − x_j), for
  /// a loop that subtracts x and y together, two lanes at once.
  [[nodiscard]] double image(double d) const noexcept {
    // One test on the likely path; NaN fails it and the next, and takes remainder's NaN.
    if (is_own_image(d)) [[likely]]
      return d;
    const double size = std::abs(d);
    if (size < 1.5 * Lx) return near_image(d, size);
    return std::remainder(d, Lx);
  }
  /// image(d) is d itself: |d| ≤ Lx/2 (false for NaN).
  [[nodiscard]] bool is_own_image(double d) const noexcept { return std::abs(d) <= 0.5 * Lx; }

 private:
  /// remainder(d, Lx) for Lx/2 < |d| < 3Lx/2: sign(d)·(|d| − Lx), both operations exact, which also
  /// gives remainder's zero its sign (that of d) at |d| = Lx.
  [[nodiscard]] double near_image(double d, double size) const noexcept {
    return (size - Lx) * std::copysign(1.0, d);
  }

 public:
  /// x mapped into [0, Lx) for every finite x. fmod is exact; adding Lx to a tiny negative
  /// remainder can round to Lx itself, which is the point 0 on the circle. NaN stays NaN.
  [[nodiscard]] double wrap(double x) const noexcept {
    if (x >= 0.0 && x < Lx) return x;
    double w = std::fmod(x, Lx);
    if (w < 0.0) w += Lx;
    return w >= Lx ? 0.0 : w;
  }

  /// jax-md's shift: x moved by d, wrapped into [0, Lx).
  [[nodiscard]] double shift(double x, double d) const noexcept { return wrap(x + d); }
};

}  // namespace dilatancy::scene
