// The preparation protocol of SPEC §2 ends with a packing at rest whose forces balance:
// the grains push the piston up with P·Lx + M·g, and the floor carries N m g + P·Lx + M·g.
#include <gtest/gtest.h>

#include <cmath>

#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/prepare_protocol.hpp"
#include "dilatancy/scene/scene_config.hpp"

namespace dilatancy::dynamics {
namespace {

using Stepper = HalfStepVerlet<state::Coords>;

scene::SceneConfig small_scene() {
  scene::SceneConfig s;
  s.grains.N = 300;
  s.box.Lx = 8.0;
  scene::validate(s);
  return s;
}

TEST(Preparation, PackingAtRestBalancesLoadOnPistonAndWeightOnFloor) {
  scene::SceneConfig s = small_scene();
  SceneRandom random(static_cast<std::uint64_t>(s.run.seed));
  const SceneGeometry geometry = build_geometry(s, random);
  const contact::Hooke law{s.contact.k, scene::resolved_gamma(s)};
  const PreparedState prepared = run_preparation<contact::Hooke, Stepper>(
      s, geometry, law, insert_grains(geometry, s.prepare.insert_area_fraction, random), {},
      check_stability(s).decision);
  const std::size_t n = geometry.grain_count();

  // SPEC §1: Ly(0) ≈ 94 for the paper's N/Lx; this scene has N/Lx = 37.5 against 66.7, so
  // about 94 · 37.5/66.7 ≈ 53 (the wall rows add a little).
  EXPECT_NEAR(prepared.rest_height, 53.0, 3.0);

  // One more step at rest, no drag: the force evaluation gives the contact forces. The
  // preparation sorts its grains (kPreparationSortEvery), so this also checks that it returns
  // them in the scene's ids: returned in its internal order, both balances fail.
  Simulation<contact::Hooke, Stepper> sim(geometry, law, s.integrator.dt, s.integrator.skin,
                                          prepared.q, prepared.v);
  sim.step();
  const double load = s.piston.P * s.box.Lx + s.piston.M * s.gravity.g;
  // At rest the residual kinetic energy is < 1e-8 per grain (prepare.rest_kinetic_energy), so
  // inertial forces are ~1e-4 of the load at most: 1e-3 relative is a safe bound (SPEC §7).
  EXPECT_NEAR(sim.system().last_totals().piston_force_y / load, 1.0, 1e-3);

  double floor_force = 0.0;
  const auto p = state::components(sim.positions(), n);
  const auto& bottom = sim.neighbors().bottom_pairs();
  for (std::size_t k = 0; k < bottom.size(); ++k) {
    const auto i = bottom.first[k], d = bottom.second[k];
    const double dx = geometry.box.dx(p.x[i], geometry.bottom.x[d]), dy = p.y[i];
    const double reach = geometry.grains.radius[i] + geometry.bottom.radius[d];
    const double r = std::hypot(dx, dy);
    if (r < reach) floor_force += law.k * (reach - r) * dy / r;  // elastic part; v ≈ 0
  }
  const double weight = static_cast<double>(n) * s.grains.mass * s.gravity.g + load;
  EXPECT_NEAR(floor_force / weight, 1.0, 1e-3);

  // At rest: every grain and the piston nearly still.
  EXPECT_LT(kinetic_energy_per_grain(geometry, prepared.v), s.prepare.rest_kinetic_energy);
}

}  // namespace
}  // namespace dilatancy::dynamics
