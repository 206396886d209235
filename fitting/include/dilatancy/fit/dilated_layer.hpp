#pragma once
/// The dilated layer of a sheared packing, from its time-averaged profiles (SPEC §3, the φ the
/// theory of SPEC §4 needs; docs/reduction.md says why this definition):
///
///   the layer is the flowing region under the piston, where ⟨v_x⟩(y) ≥ θ U
///   (θ = `threshold`, default 0.1), contiguous with the piston.
///
/// Its bottom y_b is where v_x(y) first falls below θU going down from the piston (linear
/// interpolation between bin centres), its top the mean piston line Y over the averaging
/// window of the profiles; the thickness is h = Y − y_b. The layer's φ is the mean area
/// fraction over the bins with centres in [y_b, Y − r_w], r_w = half the largest wall-disk
/// diameter: within r_w of Y the piston's own disks, which φ(y) does not count, take up
/// space, so φ there says nothing about the grains' packing. φ_bulk is the same mean over
/// [r_w, y_b), the compact region above the floor's disks.
#include <span>

namespace dilatancy::fit {

/// Profiles at common bin centres y [σ1], as /observables/profiles/NAME/{y,value} hold them.
struct ProfileView {
  std::span<const double> y;            // bin centres, ascending, equal widths
  std::span<const double> vx;           // ⟨v_x⟩ [σ1/time], 0 in empty bins
  std::span<const double> phi;          // area fraction
  std::span<const double> temperature;  // granular temperature [m g σ1], 0 in empty bins
};

struct LayerGeometry {
  double U = 0.0;          // piston x velocity [σ1/time]
  double top = 0.0;        // Y, mean piston line over the profiles' window [σ1]
  double wall_band = 1.0;  // r_w = walls.d_max / 2 [σ1]
  double threshold = 0.1;  // θ
};

struct DilatedLayer {
  bool found = false;          // false: v_x < θU right under the piston (no flowing layer)
  bool whole_packing = false;  // v_x ≥ θU down to the floor: y_b = 0
  double bottom = 0.0;         // y_b [σ1]
  double thickness = 0.0;      // h = Y − y_b [σ1]
  double phi = 0.0;            // mean φ over [y_b, Y − r_w] (NaN if no bin lies there)
  double phi_bulk = 0.0;       // mean φ over [r_w, y_b)     (NaN if no bin lies there)
  double temperature = 0.0;    // mean granular temperature over the layer's φ bins
};

/// ConfigError if the profiles differ in length, hold fewer than 2 bins, or U ≤ 0.
[[nodiscard]] DilatedLayer dilated_layer(const ProfileView& profiles, const LayerGeometry& g);

}  // namespace dilatancy::fit
