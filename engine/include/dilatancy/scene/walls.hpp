#pragma once
/// Rough walls of glued disks (SPEC §1): the fixed bottom wall and the rigid piston are each a
/// row of disks whose centres lie on one horizontal line (y = 0 for the bottom, y = Y for the
/// piston) and which tile the period Lx exactly: neighbours touch, and so do the last disk and
/// the first across the periodic boundary.
#include <cstddef>
#include <random>
#include <vector>

namespace dilatancy::scene {

/// One row of wall disks. The row's line (its y) and, for the piston, its x offset X are not
/// stored here: disk w of the piston sits at (x[w] + X, Y).
struct WallRow {
  std::vector<double> x;       // [σ1] centres, ascending, in [0, Lx)
  std::vector<double> radius;  // [σ1] R_w

  [[nodiscard]] std::size_t size() const noexcept { return x.size(); }
};

/// Diameter range of the wall disks; SPEC §1 (the paper): uniform in [σ1, 2σ1].
struct WallRowConfig {
  double d_min = 1.0;  // [σ1]
  double d_max = 2.0;  // [σ1]
};

/// A row tiling [0, Lx) with diameters in [d_min, d_max], drawn from `rng`.
///
/// Algorithm. Diameters are drawn i.i.d. uniform in [d_min, d_max] (from the top 53 bits of
/// each 64-bit draw, so a seed gives the same row with any standard library) until their sum
/// S_n first reaches Lx. Of the counts m ∈ {n − 1, n} that can tile Lx at all
/// (m·d_min ≤ Lx ≤ m·d_max), the one whose sum S_m is closer to Lx is kept, and the mismatch
/// is spread over all m disks by an affine map that fixes one end of the range:
///   S_m > Lx:  d ← d_min + (d − d_min)·(Lx − m d_min)/(S_m − m d_min)   (shrink toward d_min)
///   S_m < Lx:  d ← d_max − (d_max − d)·(m d_max − Lx)/(m d_max − S_m)   (stretch toward d_max)
/// Both factors lie in [0, 1], so every diameter stays inside [d_min, d_max] and the sum becomes
/// Lx; the last disk then absorbs the rounding residue (~1e-15), so Σ d = Lx to round-off.
/// Why not the alternatives: a uniform rescale by Lx/S can push a disk past d_max or below d_min
/// (a 1.99 stretched by 2% is 2.03); fitting only the last disk leaves a remainder that can fall
/// outside the range (and, when d_max < 2 d_min, in gaps no tiling can fill) and gives one odd
/// disk at the seam. The affine spread moves every disk by about (d_max/2)/m at most (≈ 1% for
/// Lx = 60), keeps the order of sizes, and works whenever any tiling exists.
/// Centres: x_0 = d_0/2, x_k = Σ_{l<k} d_l + d_k/2, so the row starts with a disk touching x = 0
/// from the right and the last disk touches Lx (≡ 0) from the left.
///
/// Throws core::ConfigError naming the parameter (box.Lx, walls.d_min, walls.d_max) unless
/// 0 < d_min ≤ d_max < Lx, all finite, and some count m tiles Lx (m·d_min ≤ Lx ≤ m·d_max,
/// to a relative 1e-12 so that d_min = d_max with Lx a multiple of it is accepted).
[[nodiscard]] WallRow make_wall_row(double Lx, std::mt19937_64& rng, const WallRowConfig& config = {});

/// The largest R_w of a row (0 for an empty row): it sets the reach of grain–wall searches.
[[nodiscard]] double max_radius(const WallRow& row) noexcept;

}  // namespace dilatancy::scene
