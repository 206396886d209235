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
  [[nodiscard]] double dx(double x_i, double x_j) const noexcept {
    // Both bounds before the first branch: a loop over pairs then computes them once, not
    // once a pair on the likely path.
    const double half = 0.5 * Lx, far = 1.5 * Lx;
    const double d = x_i - x_j;
    const double size = std::abs(d);
    if (size < far) [[likely]]
      return near_image(d, size, half);
    return std::remainder(d, Lx);
  }

 private:
  /// remainder(d, Lx) for |d| < 3Lx/2: sign(d)·(|d| − Lx), both operations exact, which also
  /// gives remainder's zero its sign (that of d) at |d| = Lx.
  [[nodiscard]] double near_image(double d, double size, double half) const noexcept {
    return size > half ? (size - Lx) * std::copysign(1.0, d) : d;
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
