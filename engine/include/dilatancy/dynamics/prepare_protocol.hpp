#pragma once
/// The dynamic phases of the preparation (SPEC §2, steps 2–4), for one law and stepper.
///
/// Compression (step 2) is affine: every step, while the contact force on the piston is below
/// P0·Lx, all heights above the floor (grains and piston) are scaled down so that the piston
/// moves at prepare.compress_speed, slowing as the force approaches its target. An affine move
/// gives no grain a velocity, so the compression is quasi-static at any speed until contacts
/// form; pushing a free piston into a gas instead would register the gas's kinetic pressure
/// (≈ φ v² ≫ P0 at useful speeds) long before the packing touches the piston. Contact damping
/// and the mild drag prepare.compress_drag remove what the contacts store.
/// Settling (step 3) is ordinary dynamics: gravity on, the piston free under P·Lx + M·g,
/// drag prepare.settle_drag, until at rest.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/dynamics/prepare.hpp"
#include "dilatancy/dynamics/simulation.hpp"
#include "dilatancy/dynamics/stability.hpp"

namespace dilatancy::dynamics {

/// The kinetic energy per grain (grains only) of a velocity vector.
[[nodiscard]] inline double kinetic_energy_per_grain(const SceneGeometry& g, const state::Coords& v) {
  const std::size_t n = g.grain_count();
  if (n == 0) return 0.0;
  double v2 = 0.0;
  for (std::size_t i = 0; i < 2 * n; ++i) v2 += v[i] * v[i];
  return 0.5 * g.grains.mass * v2 / static_cast<double>(n);
}

template <contact::NormalLaw Law, class Stepper>
PreparedState run_preparation(const scene::SceneConfig& s, const SceneGeometry& shear_geometry,
                              const Law& law, state::Coords q0, const ProgressCallback& progress,
                              const StabilityDecision& numerics) {
  using core::format_double;
  const auto& cfg = s.prepare;
  const double dt = numerics.step;  // integrator.dt, or its sub-step (stability check)
  const std::int64_t check_every = std::max<std::int64_t>(1, std::llround(0.01 / dt));

  SceneGeometry compress = shear_geometry;
  compress.g = 0.0;
  compress.piston_free = false;
  compress.U = 0.0;
  Simulation<Law, Stepper> sim(compress, law, dt, s.integrator.skin, std::move(q0),
                               state::Coords(compress.state_size(), 0.0));
  sim.set_threads(static_cast<std::size_t>(s.integrator.threads));  // the same bits with any count
  sim.set_sort_every(kPreparationSortEvery);
  sim.system().set_drag(cfg.compress_drag);
  const std::size_t n = compress.grain_count();
  const std::size_t iy = compress.piston_y_index();
  const double floor_y = scene::max_radius(compress.bottom);
  const double target = cfg.P0 * s.box.Lx;

  // Step 2: affine compression until the contact force on the held piston, averaged over
  // kForceWindow, reaches P0·Lx. The average matters: one grain of the dilute gas touching the
  // piston gives an instantaneous force far above P0·Lx long before the packing is dense.
  // A force reached while compressing may be the dynamic stress of the compression itself (a
  // dense gas pushed at a finite rate), not that of a jammed packing: so the compression then
  // pauses for kForceWindow, and ends only if the mean force over the pause stays at P0·Lx.
  constexpr double kForceWindow = 0.5;         // [time]
  constexpr double kHaltedPistonSpeed = 0.01;  // [σ1/time], ends the fall of step 3a
  const auto window_steps = std::max<std::int64_t>(1, std::llround(kForceWindow / dt));
  double force = 0.0, mean_force = 0.0;
  for (;;) {
    auto& q = sim.positions();
    const double height = q[iy] - floor_y;
    const double speed = cfg.compress_speed * std::clamp(1.0 - mean_force / target, 0.02, 1.0);
    const double scale = 1.0 - std::min(0.5, speed * dt / height);
    for (std::size_t i = 0; i < n; ++i) q[n + i] = floor_y + (q[n + i] - floor_y) * scale;
    q[iy] = floor_y + height * scale;
    sim.step();
    force = sim.system().last_totals().piston_force_y;
    mean_force += (force - mean_force) * std::min(1.0, dt / kForceWindow);
    if (mean_force >= target) {
      double held = 0.0;
      for (std::int64_t k = 0; k < window_steps; ++k) {
        sim.step();
        held += sim.system().last_totals().piston_force_y;
      }
      mean_force = held / static_cast<double>(window_steps);
      if (mean_force >= target) break;
    }
    if (sim.step_count() % (100 * check_every) == 0) {
      if (progress) progress("prepare: compressing", sim.time(), q[iy]);
      if (stop_requested()) throw core::Interrupted("interrupted during the preparation (nothing kept; it starts again next time)");
    }
    if (sim.time() > cfg.max_time || !std::isfinite(force))
      throw core::NumericalError("prepare: the contact force on the piston (mean " +
                                 format_double(mean_force) + ") did not reach P0*Lx = " +
                                 format_double(target) + " within prepare.max_time = " +
                                 format_double(cfg.max_time));
  }
  const double compressed_at = sim.time();

  // Step 3: gravity, load, a stronger drag, until at rest.
  auto& g = sim.geometry();
  g.g = shear_geometry.g;
  g.piston_free = shear_geometry.piston_free;
  g.piston_load = shear_geometry.piston_load;
  sim.velocities()[iy] = 0.0;
  // 3a: the column falls onto the packing with the mild drag (the strong one would make it
  // sink at its terminal speed g/η), until the piston has come to a halt; 3b: the strong drag
  // drains what is left.
  if (numerics.piston_integrator == "sundials") sim.use_cvode_piston();  // a light piston: numerics.md
  sim.set_drag(cfg.compress_drag);
  const double settle_start = sim.time();
  bool draining = false;
  for (std::int64_t checks = 1;; ++checks) {
    for (std::int64_t k = 0; k < check_every; ++k) sim.step();
    const double kinetic = kinetic_energy_per_grain(g, sim.velocities());
    const double piston_speed = std::abs(sim.velocities()[iy]);
    if (!draining && sim.time() - settle_start > 1.0 && piston_speed < kHaltedPistonSpeed) {
      draining = true;
      sim.set_drag(cfg.settle_drag);
    }
    if (!std::isfinite(kinetic) || !std::isfinite(sim.positions()[iy]))
      throw core::NumericalError("prepare: non-finite state while settling at t = " +
                                 format_double(sim.time()));
    if (draining && kinetic < cfg.rest_kinetic_energy &&
        piston_speed < cfg.rest_piston_speed)
      break;
    if (checks % 100 == 0 && progress) progress("prepare: settling", sim.time(), kinetic);
    if (stop_requested()) throw core::Interrupted("interrupted during the preparation (nothing kept; it starts again next time)");
    if (sim.time() > cfg.max_time)
      throw core::NumericalError(
          "prepare: not at rest after prepare.max_time = " + format_double(cfg.max_time) +
          " (kinetic energy per grain " + format_double(kinetic) + " vs prepare.rest_kinetic_energy = " +
          format_double(cfg.rest_kinetic_energy) + ", |vy| of the piston " + format_double(piston_speed) +
          " vs prepare.rest_piston_speed = " + format_double(cfg.rest_piston_speed) + ")");
  }
  PreparedState out;
  out.q = sim.original_positions();
  out.v = sim.original_velocities();
  out.rest_height = out.q[iy];
  out.prepare_time = sim.time();
  out.compress_time = compressed_at;
  out.steps = sim.step_count();
  return out;
}

}  // namespace dilatancy::dynamics
