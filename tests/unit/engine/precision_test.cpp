// The work-precision study's pieces (dynamics/precision.hpp, precision_systems.hpp): the
// adapters that let odeint's RK4, dopri5 and McLachlan drive GranularSystem, tier 1's two-disk
// restitution against SPEC §7, and the order fit. The whole study runs in
// tests/cli/precision_cli_test.sh.
#include <gtest/gtest.h>

#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <cmath>
#include <functional>
#include <vector>

#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/contact/pair_class.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/precision.hpp"
#include "dilatancy/dynamics/precision_systems.hpp"

namespace {

using namespace dilatancy;
using state::Coords;

/// Two unit-mass disks of diameter 1, no walls, no gravity (tier 1's geometry).
dynamics::SceneGeometry two_disks() {
  dynamics::SceneGeometry g;
  g.box = scene::Box{20.0};
  g.grains.radius = {0.5, 0.5};
  g.grains.species = {0, 0};
  g.g = 0.0;
  return g;
}

TEST(PrecisionSystems, FirstOrderFormGivesTheSecondOrderSystemsAcceleration) {
  dynamics::StandaloneForces<contact::Hooke> forces(two_disks(), contact::Hooke{2e5, 10.0}, 1.0);
  Coords q{5.0, 5.999, 1.0, 1.0}, v{0.5, -0.5, 0.0, 0.1};  // overlapping by 1e-3, approaching
  forces.rebuild(q);
  Coords a(4);
  forces.system()(q, v, a, 0.0);
  const dynamics::FirstOrderSystem<contact::Hooke> first_order(forces.system(), q.size());
  const Coords x = dynamics::FirstOrderSystem<contact::Hooke>::join(q, v);
  Coords dxdt(8);
  first_order(x, dxdt, 0.0);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(dxdt[i], v[i]);
    EXPECT_EQ(dxdt[4 + i], a[i]);
  }
  EXPECT_EQ(first_order.evaluations(), 1);
  // k ξ + (γ/2)|v_n| on each disk along x: 2e5·1e-3 + 5·1 = 205, opposite signs.
  EXPECT_NEAR(a[1], 205.0, 1e-9);
  EXPECT_NEAR(a[0], -205.0, 1e-9);
}

TEST(PrecisionSystems, RungeKutta4OnTheAdapterConvergesToTheHalfStepCollision) {
  // The same collision through two unrelated paths: RK4 on [q | v] and HalfStepVerlet on
  // (q, v), both at Δt = 1e-6 (5000 steps a contact): they must agree on the final relative
  // velocity to their common O(Δt) accuracy (measured 1.1e-6 apart).
  const auto final_relative_velocity = [](bool rk4) {
    dynamics::StandaloneForces<contact::Hooke> forces(two_disks(), contact::Hooke{2e5, 10.0}, 1.0);
    Coords q{5.0, 6.00105, 1.0, 1.0}, v{0.5, -0.5, 0.0, 0.0};
    forces.rebuild(q);
    const double dt = 1e-6;
    if (rk4) {
      const dynamics::FirstOrderSystem<contact::Hooke> f(forces.system(), q.size());
      Coords x = dynamics::FirstOrderSystem<contact::Hooke>::join(q, v);
      boost::numeric::odeint::runge_kutta4<Coords> stepper;
      for (int k = 0; k < 8000; ++k) stepper.do_step(std::ref(f), x, k * dt, dt);
      f.split(x, q, v);
    } else {
      dynamics::HalfStepVerlet<Coords> stepper;
      for (int k = 0; k < 8000; ++k)
        stepper.do_step(std::ref(forces.system()), std::make_pair(std::ref(q), std::ref(v)), k * dt, dt);
    }
    return v[1] - v[0];
  };
  const contact::PairClass pair{0.5, 2e5, 10.0};
  const double e = pair.restitution();
  EXPECT_NEAR(final_relative_velocity(true), final_relative_velocity(false), 5e-6);
  EXPECT_NEAR(final_relative_velocity(true), e, 1e-5);
}

TEST(PrecisionSystems, PositionOnlyForceRefusesDamping) {
  dynamics::StandaloneForces<contact::Hooke> forces(two_disks(), contact::Hooke{2e5, 10.0}, 1.0);
  const Coords v(4, 0.0);
  EXPECT_THROW(dynamics::PositionOnlyForce<contact::Hooke>(forces.system(), forces.geometry(), v, 10.0),
               core::ConfigError);
  dynamics::StandaloneForces<contact::Hooke> elastic(two_disks(), contact::Hooke{2e5, 0.0}, 1.0);
  EXPECT_NO_THROW(dynamics::PositionOnlyForce<contact::Hooke>(elastic.system(), elastic.geometry(), v, 0.0));
}

TEST(PrecisionRestitution, VerletMatchesTheNumericsTable) {
  // docs/numerics.md, worst of 32 contact phases at Δt = 1e-4: 4.27e-4 (γ' = 0), 1.04e-3 (HS,
  // γ' = 10), 1.08e-3 (VV, γ' = 10); the same collisions, so to 2%.
  const auto hs0 = dynamics::measure_restitution("half_step_verlet", 2e5, 0.0, 1e-4, 32);
  const auto hs10 = dynamics::measure_restitution("half_step_verlet", 2e5, 10.0, 1e-4, 32);
  const auto vv10 = dynamics::measure_restitution("velocity_verlet", 2e5, 10.0, 1e-4, 32);
  EXPECT_NEAR(hs0.error_max, 4.27e-4, 0.02 * 4.27e-4);
  EXPECT_NEAR(hs10.error_max, 1.04e-3, 0.02 * 1.04e-3);
  EXPECT_NEAR(vv10.error_max, 1.08e-3, 0.02 * 1.08e-3);
  const contact::PairClass pair{0.5, 2e5, 10.0};
  EXPECT_DOUBLE_EQ(hs10.e_exact, pair.restitution());
  EXPECT_NEAR(hs10.steps_per_contact, 49.67, 1.0);  // t_c/Δt, give or take the step at either end
}

TEST(PrecisionRestitution, Dopri5FollowsItsTolerance) {
  // Regression: through odeint's make_controlled(abs, rel, stepper) without the generation
  // header the controller silently kept eps_rel = 1e-6, and the error stalled at ~1e-4 for any
  // tolerance. Built explicitly it follows: measured 1.6e-4 at 1e-6, 1.5e-7 at 1e-10 (worst phase).
  const auto loose = dynamics::measure_restitution("dopri5", 2e5, 0.0, 1e-6, 32);
  const auto tight = dynamics::measure_restitution("dopri5", 2e5, 0.0, 1e-10, 32);
  EXPECT_LT(tight.error_max, 1e-6);
  EXPECT_LT(tight.error_max, 1e-2 * loose.error_max);
  EXPECT_GT(tight.force_evaluations, 2.0 * loose.force_evaluations);
  EXPECT_EQ(tight.dt, 0.0);
  EXPECT_EQ(tight.tolerance, 1e-10);
}

TEST(PrecisionRestitution, McLachlanOnlyWithoutDamping) {
  const auto damped = dynamics::measure_restitution("mclachlan", 2e5, 10.0, 1e-4, 4);
  EXPECT_FALSE(damped.applicable);
  const auto elastic = dynamics::measure_restitution("mclachlan", 2e5, 0.0, 1e-4, 32);
  EXPECT_TRUE(elastic.applicable);
  // Six force evaluations a step (sb3a has six stages); measured 7.7e-5 at Δt = 1e-4.
  EXPECT_LT(elastic.error_max, 1e-4);
  EXPECT_THROW((void)dynamics::measure_restitution("leapfrog", 2e5, 0.0, 1e-4, 4), core::ConfigError);
}

TEST(PrecisionOrders, LeastSquaresSlope) {
  const std::vector<double> h{4e-4, 2e-4, 1e-4, 5e-5};
  std::vector<double> e2, e1;
  for (const double x : h) {
    e2.push_back(3.0 * x * x);
    e1.push_back(0.1 * x);
  }
  EXPECT_NEAR(dynamics::observed_order(h, e2), 2.0, 1e-12);
  EXPECT_NEAR(dynamics::observed_order(h, e1), 1.0, 1e-12);
  e2[1] = 0.0;  // a zero error (below round-off) is left out, not fitted as -inf
  EXPECT_NEAR(dynamics::observed_order(h, e2), 2.0, 1e-12);
  EXPECT_EQ(dynamics::observed_order(std::vector<double>{1e-4}, std::vector<double>{1e-3}), 0.0);
  EXPECT_EQ(dynamics::nominal_order("runge_kutta4"), 4);
  EXPECT_EQ(dynamics::nominal_order("half_step_verlet"), 2);
}

}  // namespace
