#pragma once
/// Time-averaged profiles across y (SPEC §3): v_x(y), area fraction φ(y) and granular
/// temperature T(y), on `bins` equal bins over [0, y_top].
///   v_x(y) = ⟨v_x⟩ over grains whose centre is in the bin (all samples)
///   T(y)   = (m/2) ⟨|v − ⟨v⟩_bin|²⟩, the fluctuation kinetic energy per grain
///   φ(y)   = ⟨area of disks inside the bin⟩ / (Lx · Δy), each disk split exactly between the
///            bins it crosses (circle segments), so φ is not biased by bin width
/// Grains above y_top are counted in the last bin. The accumulator is plain numbers, so a
/// checkpoint can store and restore it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/io/run_file.hpp"

namespace dilatancy::observe {

class ProfileAccumulator {
 public:
  ProfileAccumulator(std::int64_t bins, double y_top, double Lx)
      : bins_(static_cast<std::size_t>(bins)), width_(y_top / static_cast<double>(bins)), Lx_(Lx),
        sums_(kFields * bins_, 0.0) {}

  void add(const state::Coords& q, const state::Coords& v, const dynamics::SceneGeometry& g) {
    const std::size_t n = g.grain_count();
    for (std::size_t i = 0; i < n; ++i) {
      const double y = q[n + i], R = g.grains.radius[i];
      const std::size_t b = bin_of(y);
      double* s = &sums_[kFields * b];
      s[0] += 1.0;
      s[1] += v[i];
      s[2] += v[n + i];
      s[3] += v[i] * v[i] + v[n + i] * v[n + i];
      // Bin k holds the disk's area between the lines k·Δy and (k + 1)·Δy (the first bin
      // everything below, the last everything above): the area below each line the disk
      // crosses is computed once and serves the bins on both sides of it.
      const std::size_t lo = bin_of(y - R), hi = bin_of(y + R);
      double below = lo == 0 ? 0.0 : area_below(static_cast<double>(lo) * width_, y, R);
      for (std::size_t k = lo; k <= hi; ++k) {
        const double above = k + 1 == bins_ ? area_below(y + R, y, R)
                                            : area_below(static_cast<double>(k + 1) * width_, y, R);
        sums_[kFields * k + 4] += above - below;
        below = above;
      }
    }
    ++samples_;
  }

  [[nodiscard]] std::vector<double> state() const {
    std::vector<double> s = sums_;
    s.push_back(static_cast<double>(samples_));
    return s;
  }
  void restore(const std::vector<double>& s) {
    if (s.size() != sums_.size() + 1) return;
    std::copy(s.begin(), s.end() - 1, sums_.begin());
    samples_ = static_cast<std::int64_t>(s.back());
  }

  void write(io::RunFile& f, double mass = 1.0) const {
    if (samples_ == 0) return;
    std::vector<double> y(bins_), vx(bins_), temperature(bins_), phi(bins_), count(bins_);
    for (std::size_t b = 0; b < bins_; ++b) {
      const double* s = &sums_[kFields * b];
      y[b] = (static_cast<double>(b) + 0.5) * width_;
      const double c = s[0];
      count[b] = c / static_cast<double>(samples_);
      vx[b] = c > 0 ? s[1] / c : 0.0;
      const double vy = c > 0 ? s[2] / c : 0.0;
      temperature[b] = c > 0 ? std::max(0.0, 0.5 * mass * (s[3] / c - vx[b] * vx[b] - vy * vy)) : 0.0;
      phi[b] = s[4] / (static_cast<double>(samples_) * Lx_ * width_);
    }
    f.write_profile("vx", y, vx, "sigma1/time", "time-averaged grain x velocity (0 in empty bins)");
    f.write_profile("area_fraction", y, phi, "1", "time-averaged area fraction, disks split exactly");
    f.write_profile("granular_temperature", y, temperature, "m g sigma1",
                    "(m/2) <|v - <v>_bin|^2> per grain (0 in empty bins)");
    f.write_profile("grains_per_bin", y, count, "1", "mean number of grain centres per bin");
  }

 private:
  static constexpr std::size_t kFields = 5;  // count, Σvx, Σvy, Σv², Σ area
  [[nodiscard]] std::size_t bin_of(double y) const noexcept {
    if (!(y > 0.0)) return 0;
    // A sample's profiles may run beside its finite check (Simulation::at_once): a non-finite
    // y must still land in a bin (the run then stops on the check's error).
    if (!(y < width_ * static_cast<double>(bins_))) return bins_ - 1;
    return std::min(bins_ - 1, static_cast<std::size_t>(y / width_));
  }
  /// Area of the disk (centre height y, radius R) below the line at height h. A line that
  /// misses the disk (most calls: the lines just below and above it) costs no acos; the
  /// values are those of the formula at t = ∓1, 0 and πR².
  static double area_below(double h, double y, double R) noexcept {
    const double t = (h - y) / R;
    if (!(t > -1.0)) return 0.0;
    if (!(t < 1.0)) return R * R * std::numbers::pi;
    return R * R * (std::acos(-t) + t * std::sqrt(1.0 - t * t));
  }

  std::size_t bins_;
  double width_;  // [σ1]
  double Lx_;
  std::vector<double> sums_;
  std::int64_t samples_ = 0;
};

}  // namespace dilatancy::observe
