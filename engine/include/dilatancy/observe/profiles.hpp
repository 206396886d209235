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
      add_motion(i, n, y, v);
      for_each_area_piece(y, R, [&](std::size_t k, double piece) { sums_[kFields * k + 4] += piece; });
    }
    ++samples_;
  }

  /// add() in parts, so that two threads can share a sample's disk areas (their acos are most
  /// of its time): begin_sample(g), then areas(q, g, begin, end) for the grains of any cut of
  /// [0, n), on any threads at once (each grain's pieces go to slots of its own), then
  /// end_sample(q, v, g) on one thread, which adds up everything as add() does, in its order:
  /// the same bits.
  void begin_sample(const dynamics::SceneGeometry& g) {
    double R_max = 0.0;
    for (const double R : g.grains.radius) R_max = std::max(R_max, R);
    // A disk spans at most 2R/Δy + 1 lines, so 2R/Δy + 2 bins; one more for the rounding of
    // the bins' ends. Should a disk still span more, end_sample makes its areas itself.
    slots_ = static_cast<std::size_t>(std::min(64.0, std::floor(2.0 * R_max / width_))) + 3;
    pieces_.resize(slots_ * g.grain_count());
  }
  void areas(const state::Coords& q, const dynamics::SceneGeometry& g, std::size_t begin, std::size_t end) {
    const std::size_t n = g.grain_count();
    for (std::size_t i = begin; i < end; ++i) {
      double* slot = &pieces_[slots_ * i];
      std::size_t used = 0;
      for_each_area_piece(q[n + i], g.grains.radius[i], [&](std::size_t, double piece) {
        if (used < slots_) slot[used] = piece;
        ++used;
      });
    }
  }
  void end_sample(const state::Coords& q, const state::Coords& v, const dynamics::SceneGeometry& g) {
    const std::size_t n = g.grain_count();
    for (std::size_t i = 0; i < n; ++i) {
      const double y = q[n + i], R = g.grains.radius[i];
      add_motion(i, n, y, v);
      const std::size_t lo = bin_of(y - R), hi = bin_of(y + R);
      if (hi - lo < slots_) {
        const double* slot = &pieces_[slots_ * i];
        for (std::size_t k = lo; k <= hi; ++k) sums_[kFields * k + 4] += slot[k - lo];
      } else {
        for_each_area_piece(y, R, [&](std::size_t k, double piece) { sums_[kFields * k + 4] += piece; });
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

  /// Grain i's count and velocity sums, into the bin of its centre.
  void add_motion(std::size_t i, std::size_t n, double y, const state::Coords& v) noexcept {
    double* s = &sums_[kFields * bin_of(y)];
    s[0] += 1.0;
    s[1] += v[i];
    s[2] += v[n + i];
    s[3] += v[i] * v[i] + v[n + i] * v[n + i];
  }
  /// piece(k, area) for the bins k = lo … hi the disk reaches, in order. Bin k holds the disk's
  /// area between the lines k·Δy and (k + 1)·Δy (the first bin everything below, the last
  /// everything above): the area below each line the disk crosses is computed once and serves
  /// the bins on both sides of it.
  template <class Piece>
  void for_each_area_piece(double y, double R, Piece&& piece) const {
    const std::size_t lo = bin_of(y - R), hi = bin_of(y + R);
    double below = lo == 0 ? 0.0 : area_below(static_cast<double>(lo) * width_, y, R);
    for (std::size_t k = lo; k <= hi; ++k) {
      const double above = k + 1 == bins_ ? area_below(y + R, y, R)
                                          : area_below(static_cast<double>(k + 1) * width_, y, R);
      piece(k, above - below);
      below = above;
    }
  }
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
  std::size_t slots_ = 0;        // per grain in pieces_ (begin_sample)
  std::vector<double> pieces_;   // areas(): grain i's pieces from slots_·i, bin lo first
};

/// A sample's profiles (into `profiles`, when given) beside the rest of the sample, `here` (its
/// check and energies), which runs on the calling thread. On a simulation with a team
/// (Simulation::at_once) the disks' areas are cut between the two threads, the caller taking
/// kCallerShare of the grains after `here`, and the sums are then made on the caller; on one
/// thread it is here() and add(). Either way the same bits.
template <class Sim, class Here>
void add_profiles_beside(Sim& sim, ProfileAccumulator* profiles, Here&& here) {
  // Through a const view: Simulation's non-const accessors drop the step's look-ahead.
  const Sim& state = sim;
  const auto& g = state.geometry();
  if (profiles == nullptr) {
    here();
  } else if (sim.threads() < 2) {
    here();
    profiles->add(state.positions(), state.velocities(), g);
  } else {
    // The check and the energies take about a third of the areas' time, so a third of the
    // areas about evens the threads: at N = 4000 on two threads a third beat a half and a
    // fifth (docs/performance.md, "Session 16").
    constexpr double kCallerShare = 1.0 / 3.0;
    const std::size_t n = g.grain_count();
    const auto cut = static_cast<std::size_t>(kCallerShare * static_cast<double>(n));
    profiles->begin_sample(g);
    sim.at_once(
        [&] {
          here();
          profiles->areas(state.positions(), g, 0, cut);
        },
        [&] { profiles->areas(state.positions(), g, cut, n); });
    profiles->end_sample(state.positions(), state.velocities(), g);
  }
}

}  // namespace dilatancy::observe
