// Long physics checks of the full engine (dynamics::Simulation), SPEC §3 and §7 (STYLE P9):
// the observed order of the energy-balance residual with walls and a sheared piston, and a
// piston at rest on a packing carrying its load down to the bottom wall.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "dilatancy/contact/contact.hpp"
#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/dynamics/granular_system.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/dynamics/simulation.hpp"
#include "dilatancy/neighbor/all_pairs.hpp"
#include "dilatancy/observe/energy.hpp"
#include "dilatancy/scene/box.hpp"
#include "dilatancy/scene/walls.hpp"
#include "dilatancy/state/state.hpp"

namespace {

using dilatancy::contact::Hooke;
using dilatancy::dynamics::SceneGeometry;
using dilatancy::dynamics::Simulation;
using dilatancy::scene::Box;
using dilatancy::state::Coords;

using OdeintVerlet = boost::numeric::odeint::velocity_verlet<Coords>;
using HalfStep = dilatancy::dynamics::HalfStepVerlet<Coords>;

constexpr double kStiffness = 2e5;  // k' (SPEC §1)
constexpr double kSkin = 0.3;       // [σ1]

/// Both wall rows (seeded), N binary grains (σ 1 and 1.4, alternating) placed at random without
/// overlap in y ∈ [1.71, y_top] (bottom disks reach y ≤ 1), velocity components uniform in
/// [−v_max, v_max], the piston just clear of the highest grain, free, M = 10, P = 1, shear U.
struct Scene {
  SceneGeometry geometry;
  Coords q, v;
};
Scene make_scene(std::uint64_t seed, std::size_t n, double Lx, double y_top, double v_max,
                 double U) {
  std::mt19937_64 rng(seed);
  Scene sc;
  SceneGeometry& s = sc.geometry;
  s.box = Box{Lx};
  std::mt19937_64 rows(seed + 1);
  s.bottom = dilatancy::scene::make_wall_row(Lx, rows);
  s.top = dilatancy::scene::make_wall_row(Lx, rows);
  s.g = 1.0;
  s.piston_free = true;
  s.piston_mass = 10.0;
  s.piston_load = 1.0 * Lx;  // P = 1
  s.U = U;
  std::uniform_real_distribution<double> ux(0.0, Lx), uy(1.71, y_top), uv(-v_max, v_max);
  std::vector<double> x, y;
  for (std::size_t i = 0; i < n; ++i) {
    const double R = i % 2 == 0 ? 0.5 : 0.7;
    for (int attempt = 0;; ++attempt) {
      if (attempt > 100'000) throw std::runtime_error("make_scene: too dense");
      const double xi = ux(rng), yi = uy(rng);
      bool free = true;
      for (std::size_t j = 0; j < x.size() && free; ++j) {
        const double reach = R + s.grains.radius[j] + 0.01;
        const double dx = s.box.dx(xi, x[j]), dy = yi - y[j];
        free = dx * dx + dy * dy >= reach * reach;
      }
      if (free) {
        x.push_back(xi);
        y.push_back(yi);
        s.grains.radius.push_back(R);
        s.grains.species.push_back(static_cast<std::uint8_t>(i % 2));
        break;
      }
    }
  }
  sc.q = x;
  sc.q.insert(sc.q.end(), y.begin(), y.end());
  sc.q.push_back(0.0);                                              // X
  sc.q.push_back(*std::max_element(y.begin(), y.end()) + 1.71);     // Y: clear of every grain
  sc.v.resize(2 * n);
  for (double& c : sc.v) c = uv(rng);
  sc.v.push_back(U);
  sc.v.push_back(0.0);
  return sc;
}

template <class Stepper>
double balance_residual(std::uint64_t seed, double dt, double t_end, double& dissipated) {
  const Scene sc = make_scene(seed, 100, 15.0, 21.0, 2.0, 2.0);
  Simulation<Hooke, Stepper> sim(sc.geometry, Hooke{kStiffness, 10.0}, dt, kSkin, sc.q, sc.v);
  sim.rebuild_neighbors();
  const auto energy = [&] {
    return dilatancy::observe::energies(sim.positions(), sim.velocities(), sim.geometry(),
                                        sim.system().law(), sim.neighbors())
        .total();
  };
  const double e0 = energy();
  const auto steps = static_cast<std::int64_t>(std::llround(t_end / dt));
  for (std::int64_t k = 0; k < steps; ++k) sim.step();
  dissipated = sim.account().dissipated_grain_grain + sim.account().dissipated_grain_wall;
  return energy() - e0 - sim.account().net_input();
}

TEST(SimulationSlow, EnergyBalanceResidualFallsAtFirstOrder) {
  // The scene of simulation_test.cpp's energy-balance test (N = 100, Lx = 15, both rows, g = 1,
  // M = 10, P = 1, U = 2, γ' = 10, T = 1, ~12 dissipated), at Δt = 2.5e-5, 1.25e-5, 6.25e-6,
  // where the account's O(Δt) part (each step's power from one evaluation, the damping at
  // v(t) or v(t+Δt/2)) dominates the phase-random collision errors. Summed |residual| over
  // three seeds (single scenes scatter). Measured sums of |residual| (dissipated: ~37):
  //   velocity_verlet: 1.39e-2, 6.01e-3, 2.82e-3  → observed orders 1.21, 1.09
  //   HalfStepVerlet:  6.71e-3, 2.92e-3, 1.31e-3  → observed orders 1.20, 1.16
  // HS's residual is about half VV's, as its dashpot lag is half. Residual/dissipated at the
  // finest Δt: 8.1e-5 (VV), 3.7e-5 (HS). Asserted: each halving divides the sum by ≥ 1.8
  // (order ≥ 0.85), and the residual at the finest Δt is < 2e-4 of the dissipated energy.
  const auto check = [](auto stepper_tag) {
    using Stepper = decltype(stepper_tag);
    std::array<double, 3> sum{}, diss{};
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      for (int i = 0; i < 3; ++i) {
        double d = 0.0;
        sum[i] += std::abs(balance_residual<Stepper>(seed, 2.5e-5 / (1 << i), 1.0, d));
        diss[i] += d;
      }
    }
    EXPECT_GE(sum[0] / sum[1], 1.8);
    EXPECT_GE(sum[1] / sum[2], 1.8);
    EXPECT_LT(sum[2], 2e-4 * diss[2]);
  };
  check(OdeintVerlet{});
  check(HalfStep{});
}

TEST(SimulationSlow, PistonAtRestOnAPackingBalancesLoadAndBottomCarriesTheWeight) {
  // SPEC §7: at rest, Σ contact forces on the piston = P·Lx + M g, and the bottom wall carries
  // N m g + P·Lx + M g. N = 60 grains in Lx = 10, both rows, g = 1, piston free (M = 10,
  // P·Lx = 10), γ' = 10, U = 0; a global drag η (GranularSystem::set_drag) drains the motion:
  // η = 1 while the column falls and compacts, then η = 5 to drain the last kinetic energy.
  // Measured after 20 + 20 time units: max speed 8e-12, Ly = 9.97, 5 piston and 11 bottom
  // contacts; piston force / (P·Lx + M g) − 1 = 4.3e-12, bottom / weight − 1 = −3.4e-12, so the
  // SPEC's 1e-3 holds with a wide margin (what is left is round-off in the force sums).
  const double Lx = 10.0, dt = 1e-4;
  Scene sc = make_scene(21, 60, Lx, 22.0, 0.0, 0.0);
  Simulation<Hooke, HalfStep> sim(sc.geometry, Hooke{kStiffness, 10.0}, dt, kSkin, sc.q, sc.v);
  const SceneGeometry& s = sim.geometry();
  const std::size_t n = s.grain_count();
  sim.system().set_drag(1.0);
  sim.forces_changed();
  for (int k = 0; k < 200'000; ++k) sim.step();
  sim.system().set_drag(5.0);
  sim.forces_changed();
  for (int k = 0; k < 200'000; ++k) sim.step();

  const Coords& q = sim.positions();
  const Coords& v = sim.velocities();
  double v_max = std::abs(v[s.piston_y_index()]);
  for (std::size_t i = 0; i < 2 * n; ++i) v_max = std::max(v_max, std::abs(v[i]));
  const double load = s.piston_load + s.piston_mass * s.g;
  const double weight = static_cast<double>(n) * s.grains.mass * s.g + load;

  // The bottom wall's load, summed in the test from the contacts the oracle finds (force on
  // the grain along n, its y part: the wall disks push the grains up).
  const auto contacts = dilatancy::neighbor::all_pairs(
      q, s.grains, s.box, s.bottom, s.top, q[s.piston_x_index()], q[s.piston_y_index()], 0.0);
  const auto p = dilatancy::state::components(q, n);
  const auto w = dilatancy::state::components(v, n);
  double bottom_force = 0.0;
  for (std::size_t k = 0; k < contacts.bottom.size(); ++k) {
    const auto i = contacts.bottom.first[k], d = contacts.bottom.second[k];
    const double dx = s.box.dx(p.x[i], s.bottom.x[d]), dy = p.y[i];
    const double r = std::hypot(dx, dy);
    const double R_i = s.grains.radius[i], R_w = s.bottom.radius[d];
    const double nx = dx / r, ny = dy / r;
    const auto f = sim.system().law().force(
        {R_i + R_w - r, w.x[i] * nx + w.y[i] * ny, R_i * R_w / (R_i + R_w)});
    bottom_force += dilatancy::contact::net(f) * ny;
  }
  const double piston_force = sim.system().last_totals().piston_force_y;
  EXPECT_LT(v_max, 1e-4);  // at rest: inertia and drag are then < 1e-3 of every force
  EXPECT_GT(contacts.top.size(), 0u);
  EXPECT_NEAR(piston_force, load, 1e-3 * load);
  EXPECT_NEAR(bottom_force, weight, 1e-3 * weight);
}

}  // namespace
