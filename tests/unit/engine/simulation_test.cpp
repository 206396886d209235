// The full engine (dynamics::Simulation: GranularSystem + VerletList + stepper + energy account)
// against the oracles of SPEC §7 and §3 (STYLE P9): two-disk and grain–wall restitution, the
// piston's equation of motion, momentum and energy conservation of an elastic gas, the energy
// balance with damping, walls and a sheared piston, and the neighbour lists against all_pairs.
//
// contact_test.cpp checks the same closed forms on a bare two-body system; here the point is
// that the engine's force loop, its neighbour lists, the minimum image and the piston entries
// of the state vector give the same answers.
//
// Numbers for k' = 2e5: two grains (m_eff = 1/2) t_c = 4.97e-3; a grain on a wall disk
// (m_eff = 1) t_c = 7.02e-3.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/contact/pair_class.hpp"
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

using dilatancy::contact::effective_mass;
using dilatancy::contact::Hooke;
using dilatancy::contact::PairClass;
using dilatancy::dynamics::SceneGeometry;
using dilatancy::dynamics::Simulation;
using dilatancy::scene::Box;
using dilatancy::state::Coords;

using OdeintVerlet = boost::numeric::odeint::velocity_verlet<Coords>;
using HalfStep = dilatancy::dynamics::HalfStepVerlet<Coords>;

constexpr double kStiffness = 2e5;  // k' (SPEC §1)
constexpr double kSkin = 0.3;       // [σ1] Verlet skin

/// contact_test.cpp's bound (b) for the "aligned" set-up (contact enters half a step after
/// t = 0, Δt = t_c/N, so the entry/exit jump errors cancel at leading order): the O(Δt) damping
/// lag of velocity_verlet, 1.5x its estimate, plus 2e-6 for the γ = 0 kink at Δt = t_c/800.
/// Copied verbatim so that the engine is held to the same tolerance as the bare two-body test.
/// HalfStepVerlet lags by Δt/2 and stays inside the same bound.
double lag_bound_e(const PairClass& p, double e, double t, double dt) {
  const double zeta = p.damping_ratio();
  const double mass_shift = p.gamma * dt / (2.0 * p.m_eff);
  const double from_mass = e * std::abs(std::log(e)) * mass_shift / (2.0 * (1.0 - zeta * zeta));
  const double exit_miss = t * mass_shift / 2.0 / dt;
  const double from_exit = exit_miss * p.gamma * e * dt / (2.0 * p.m_eff);
  return 1.5 * (from_mass + from_exit) + 2e-6;
}

/// Overlap and normal of grain i against a disk of radius R_w at (x_w, y_w), minimum image in x.
struct Touch {
  double xi, nx, ny;
};
Touch touch(const Box& box, double x_i, double y_i, double R_i, double x_w, double y_w,
            double R_w) {
  const double dx = box.dx(x_i, x_w), dy = y_i - y_w;
  const double r = std::hypot(dx, dy);
  return {R_i + R_w - r, dx / r, dy / r};
}

/// A row from make_wall_row with a fixed seed (the wall's randomness is not what is tested).
dilatancy::scene::WallRow wall_row(double Lx, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  return dilatancy::scene::make_wall_row(Lx, rng);
}

// ---------------------------------------------------------------------------------------------
// 1. Two disks head-on through the full engine.

/// Disk 0 moves at v0 along u = (0.6, 0.8) towards disk 1 at rest at (x_1, 5), periodic box
/// Lx = 10 without walls, g = 0; contact enters half a step after t = 0 (aligned set-up).
/// Returns e = v_n(after)/v0, with v_n = (v_0 − v_1)·n, n = (r_0 − r_1)/r.
template <class Stepper>
double two_disk_restitution(double gamma, double x_1, double dt) {
  SceneGeometry s;
  s.grains.radius = {0.5, 0.5};
  s.grains.species = {0, 0};
  s.box = Box{10.0};
  s.g = 0.0;
  const double ux = 0.6, uy = 0.8, v0 = 1.0;
  const double r0 = 1.0 + 0.5 * v0 * dt;
  Coords q{s.box.wrap(x_1 - r0 * ux), x_1, 5.0 - r0 * uy, 5.0};
  Coords v{v0 * ux, 0.0, v0 * uy, 0.0};
  Simulation<Hooke, Stepper> sim(s, Hooke{kStiffness, gamma}, dt, kSkin, q, v);
  bool touching = false;
  for (int step = 0; step < 100'000; ++step) {
    sim.step();
    const Coords& p = sim.positions();
    const Coords& w = sim.velocities();
    const Touch t = touch(sim.geometry().box, p[0], p[2], 0.5, p[1], p[3], 0.5);
    if (t.xi > 0.0) touching = true;
    // Once apart no force acts again (the disks separate), so v_n is final.
    if (touching && t.xi <= 0.0) return ((w[0] - w[1]) * t.nx + (w[2] - w[3]) * t.ny) / v0;
  }
  return std::nan("");
}

TEST(Simulation, TwoDisksHeadOnRestituteLikeThePairClass) {
  // Same set-up and tolerance as contact_test.cpp's MatchesSpec7AtSmallStep… (Δt = t_c/800,
  // aligned, lag_bound_e). Measured e − e_exact, velocity_verlet / HalfStepVerlet:
  //   γ' = 0: −2e-11 / −4e-12 (bound 2e-6);  10: −2.09e-6 / −1.15e-6 (5.4e-6);
  //   100: −1.80e-4 / −9.1e-5 (2.75e-4) — HalfStepVerlet's lag is half velocity_verlet's.
  for (const double gamma : {0.0, 10.0, 100.0}) {
    const PairClass p{effective_mass(1.0, 1.0), kStiffness, gamma};
    const double dt = p.contact_time() / 800;
    const double e = p.restitution();
    SCOPED_TRACE("gamma' = " + std::to_string(gamma));
    EXPECT_NEAR(two_disk_restitution<OdeintVerlet>(gamma, 5.0, dt), e,
                lag_bound_e(p, e, p.contact_time(), dt));
    EXPECT_NEAR(two_disk_restitution<HalfStep>(gamma, 5.0, dt), e,
                lag_bound_e(p, e, p.contact_time(), dt));
  }
}

TEST(Simulation, TwoDisksAcrossThePeriodicBoundaryRestituteLikeThePairClass) {
  // Disk 1 at x = 0.2, disk 0 starts at x ≈ 9.6 (≡ −0.4): the contact is seen only through the
  // minimum image, in the cell list and in the force loop. Same tolerance as in the interior;
  // and the interior and boundary runs are the same motion shifted by Lx/2 − 0.2, so they agree
  // up to the rounding of positions of size ~10 instead of ~5 (≈1e-15 absolute in ξ ≈ 1e-3,
  // 1e-12 relative per step, a few 1e-10 over 800 steps at most): 1e-9 is asserted (measured
  // ≤ 1.7e-11; the e − e_exact figures are those of the interior test).
  for (const double gamma : {0.0, 10.0, 100.0}) {
    const PairClass p{effective_mass(1.0, 1.0), kStiffness, gamma};
    const double dt = p.contact_time() / 800;
    const double e = p.restitution();
    SCOPED_TRACE("gamma' = " + std::to_string(gamma));
    const double vv_edge = two_disk_restitution<OdeintVerlet>(gamma, 0.2, dt);
    const double hs_edge = two_disk_restitution<HalfStep>(gamma, 0.2, dt);
    EXPECT_NEAR(vv_edge, e, lag_bound_e(p, e, p.contact_time(), dt));
    EXPECT_NEAR(hs_edge, e, lag_bound_e(p, e, p.contact_time(), dt));
    EXPECT_NEAR(vv_edge, two_disk_restitution<OdeintVerlet>(gamma, 5.0, dt), 1e-9);
    EXPECT_NEAR(hs_edge, two_disk_restitution<HalfStep>(gamma, 5.0, dt), 1e-9);
  }
}

// ---------------------------------------------------------------------------------------------
// 2. A grain on the bottom wall (m_eff = m: the wall disk is fixed).

/// Exit/entry speed ratio of a Hookean contact pressed by a constant m g, SPEC §7's overlap ODE
/// with gravity:  m ξ̈ + (γ/2) ξ̇ + k ξ = m g,  ξ(0) = 0, ξ̇(0) = v0, exit at the next ξ = 0.
/// With u = ξ − ξ_s, ξ_s = m g / k: u = e^{−βt}(A cos ωt + B sin ωt), A = −ξ_s,
/// B = (v0 + βA)/ω; the exit time by Newton from π/ω (converges to round-off in a few steps).
/// For g = 0 it is PairClass::restitution() and contact_time().
struct GravityCollision {
  double e;    // exit speed / entry speed
  double t_c;  // [τ] from ξ = 0 to ξ = 0
};
GravityCollision collision_with_gravity(const PairClass& p, double g, double v0) {
  const double beta = p.decay_rate(), omega = p.damped_frequency();
  const double xi_s = p.m_eff * g / p.k;
  const double A = -xi_s, B = (v0 + beta * A) / omega;
  const auto u = [&](double t) {
    return std::exp(-beta * t) * (A * std::cos(omega * t) + B * std::sin(omega * t));
  };
  const auto u_dot = [&](double t) {
    return std::exp(-beta * t) * ((B * omega - beta * A) * std::cos(omega * t) -
                                  (A * omega + beta * B) * std::sin(omega * t));
  };
  double t = std::numbers::pi / omega;
  for (int i = 0; i < 50; ++i) t -= (u(t) + xi_s) / u_dot(t);
  return {-u_dot(t) / v0, t};
}

struct Bounce {
  double e;        // exit speed / entry speed, both interpolated to ξ = 0 in free flight
  double v_entry;  // [sqrt(gσ1)]
};

/// One grain above the centre of bottom-row disk w, falling at v0 (gap v0 dt/2: aligned).
template <class Stepper>
Bounce wall_bounce(double gamma, double dt) {
  const double g = 1.0, v0 = 1.0, R = 0.5;
  SceneGeometry s;
  s.box = Box{10.0};
  s.bottom = wall_row(10.0, 7);
  s.grains.radius = {R};
  s.grains.species = {0};
  s.g = g;
  const std::size_t w = 3;
  const double x_w = s.bottom.x[w], R_w = s.bottom.radius[w];
  Coords q{x_w, R + R_w + 0.5 * v0 * dt};
  Coords v{0.0, -v0};
  Simulation<Hooke, Stepper> sim(s, Hooke{kStiffness, gamma}, dt, kSkin, q, v);
  bool touching = false;
  double xi_prev = -0.5 * v0 * dt, v_entry = 0.0;
  for (int step = 0; step < 100'000; ++step) {
    const double vy_prev = sim.velocities()[1];
    sim.step();
    const double xi = R + R_w - (sim.positions()[1] - 0.0);
    const double vy = sim.velocities()[1];
    if (!touching && xi > 0.0) {
      touching = true;
      // Free fall until ξ = 0 (linear interpolation of ξ in the step: O(g dt²) in time).
      const double tau = dt * (-xi_prev) / (xi - xi_prev);
      v_entry = -(vy_prev - g * tau);
    } else if (touching && xi <= 0.0) {
      // Free flight since ξ = 0, a fraction of the step ago: undo it.
      const double tau = dt * (-xi) / (xi_prev - xi);
      return {(vy + g * tau) / v_entry, v_entry};
    }
    xi_prev = xi;
  }
  return {std::nan(""), std::nan("")};
}

TEST(Simulation, GrainBouncesOnAWallDiskWithTheWallPairClass) {
  // m_eff = 1 (a fixed wall disk, SPEC §7), same law and γ/2 as two grains. Gravity presses
  // during the contact, so the oracle is the closed form with gravity (collision_with_gravity);
  // it differs from PairClass{1, k, γ}.restitution() by −5.0e-5 (γ' = 10) and −4.6e-4
  // (γ' = 100) at v0 = 1, more than the tolerance. Gravity also lengthens the contact by
  // ~2 ξ_s/v0 ≈ 1e-5 ≈ a whole step at t_c/800, which would undo the alignment of entry and
  // exit; so Δt = t_c(g)/800 with the contact time under gravity. Tolerance: contact_test's
  // lag_bound_e at Δt = t_c/800, aligned. Measured e − e_g, velocity_verlet / HalfStepVerlet:
  //   γ' = 0: −4e-12 / −1e-12 (bound 2e-6);  10: −1.02e-6 / −5.8e-7 (3.7e-6);
  //   100: −9.7e-5 / −4.9e-5 (1.48e-4).
  for (const double gamma : {0.0, 10.0, 100.0}) {
    const PairClass p{effective_mass(1.0, std::numeric_limits<double>::infinity()), kStiffness,
                      gamma};
    ASSERT_DOUBLE_EQ(p.m_eff, 1.0);
    const double dt = collision_with_gravity(p, 1.0, 1.0).t_c / 800;
    SCOPED_TRACE("gamma' = " + std::to_string(gamma));
    for (const Bounce b :
         {wall_bounce<OdeintVerlet>(gamma, dt), wall_bounce<HalfStep>(gamma, dt)}) {
      const double e_g = collision_with_gravity(p, 1.0, b.v_entry).e;
      EXPECT_NEAR(b.e, e_g, lag_bound_e(p, e_g, p.contact_time(), dt));
    }
  }
}

TEST(Simulation, GrainComesToRestOnAWallDiskWhereSpringBalancesWeight) {
  // Dropped from 0.5 above contact onto the top of a wall disk, γ' = 100 (e = 0.84 against the
  // wall): after the bounces die out (the sequence lasts ~2 v0/(g(1 − e)) ≈ 12, then the held
  // contact decays at β = γ/4 = 25) the grain sits at ξ = m g / k = 5e-6 exactly: at a fixed
  // point of either stepper a = 0, i.e. k ξ = m g.
  const double R = 0.5, g = 1.0, dt = 1e-4;
  for (int which = 0; which < 2; ++which) {
    SceneGeometry s;
    s.box = Box{10.0};
    s.bottom = wall_row(10.0, 7);
    s.grains.radius = {R};
    s.grains.species = {0};
    s.g = g;
    const std::size_t w = 5;
    const double x_w = s.bottom.x[w], R_w = s.bottom.radius[w];
    Coords q{x_w, R + R_w + 0.5}, v{0.0, 0.0};
    const auto run = [&](auto& sim) {
      for (int step = 0; step < 250'000; ++step) sim.step();
      const double xi = R + R_w - sim.positions()[1];
      // Round-off: ξ = R + R_w − y with y ≈ 1.5, so ~2e-16 absolute, 4e-11 of ξ (measured
      // −3.8e-11 VV, 6.6e-12 HS); 1e-9 relative is asserted.
      EXPECT_NEAR(xi, g * s.grains.mass / kStiffness, 1e-9 * g / kStiffness);
      // What is left is a limit cycle of a few ulps of y (2.2e-16): k·ulp/m = 4.4e-11 of
      // acceleration, speeds ~ω0·ulp·few ~ 1e-13 (measured up to 7.6e-13); 1e-10 is asserted.
      EXPECT_LT(std::abs(sim.velocities()[1]), 1e-10);
      EXPECT_EQ(sim.positions()[0], x_w);  // n_x = 0 exactly: never a sideways force
    };
    if (which == 0) {
      Simulation<Hooke, OdeintVerlet> sim(s, Hooke{kStiffness, 100.0}, dt, kSkin, q, v);
      run(sim);
    } else {
      Simulation<Hooke, HalfStep> sim(s, Hooke{kStiffness, 100.0}, dt, kSkin, q, v);
      run(sim);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 3. A grain hit by the free piston (m_eff = M m / (M + m)).

struct PistonHit {
  double e;                // −v_n(after)/v_n(before), v_n = (v_grain − V_piston)·n
  double momentum_error;   // |Δ(m v_y + M Ẏ)| / (M v0)
  bool x_velocity_exact;   // Ẋ = U held bit for bit at every step
};

/// Bottom and top rows, one grain at rest below the centre of piston disk w, 1.5 clear of the
/// bottom row (so it is free while the piston hits it); the piston free, mass M, load 0, g = 0,
/// coming down at v0 (gap v0 dt/2: aligned). U = 0 keeps the collision head-on.
template <class Stepper>
PistonHit piston_hit(double gamma, double M, double dt) {
  const double R = 0.5, v0 = 1.0;
  SceneGeometry s;
  s.box = Box{10.0};
  s.bottom = wall_row(10.0, 11);
  s.top = wall_row(10.0, 12);
  s.grains.radius = {R};
  s.grains.species = {0};
  s.g = 0.0;
  s.piston_mass = M;
  s.piston_load = 0.0;
  s.U = 0.0;
  const std::size_t w = 2;
  const double R_w = s.top.radius[w];
  const double y_grain = 1.0 + R + 1.5;  // bottom disks reach at most y = 1
  Coords q{s.top.x[w], y_grain, 0.0, y_grain + R + R_w + 0.5 * v0 * dt};
  Coords v{0.0, 0.0, s.U, -v0};
  Simulation<Hooke, Stepper> sim(s, Hooke{kStiffness, gamma}, dt, kSkin, q, v);
  const double p0 = s.grains.mass * v[1] + M * v[3];
  bool touching = false, exact = true;
  for (int step = 0; step < 100'000; ++step) {
    sim.step();
    const Coords& x = sim.positions();
    const Coords& u = sim.velocities();
    exact = exact && u[2] == s.U;
    const Touch t = touch(sim.geometry().box, x[0], x[1], R, s.top.x[w] + x[2], x[3], R_w);
    if (t.xi > 0.0) touching = true;
    if (touching && t.xi <= 0.0) {
      const double v_n = (u[0] - u[2]) * t.nx + (u[1] - u[3]) * t.ny;
      const double p1 = s.grains.mass * u[1] + M * u[3];
      return {v_n / v0, std::abs(p1 - p0) / (M * v0), exact};
    }
  }
  return {std::nan(""), std::nan(""), false};
}

TEST(Simulation, GrainHitByTheFreePistonRestitutesWithThePistonPairClass) {
  // M = 3 gives m_eff = 0.75, distinct from both the grain pair (0.5) and the wall (1): a piston
  // that ignored the reaction (infinitely heavy) or the grain's motion would fail; M = 100 is
  // SPEC §7's 100/101. Tolerance: contact_test's lag_bound_e at t_c/800, aligned. Measured
  // e − e_exact, velocity_verlet / HalfStepVerlet:
  //   M = 3:   γ' = 0: ~1e-12;  10: −1.37e-6 / −7.7e-7 (bound 4.3e-6);  100: −1.25e-4 / −6.3e-5
  //            (1.9e-4);
  //   M = 100: γ' = 0: ~1e-11;  10: −1.03e-6 / −5.9e-7 (3.7e-6);  100: −9.7e-5 / −4.9e-5
  //            (1.5e-4).
  // The momentum m v_y + M Ẏ of grain and piston is conserved: the reaction on the piston is
  // exactly minus the force on the grain; round-off over 800 steps (measured ≤ 6.2e-15 of
  // M v0): 1e-12 is asserted.
  for (const double M : {3.0, 100.0}) {
    for (const double gamma : {0.0, 10.0, 100.0}) {
      const PairClass p{effective_mass(1.0, M), kStiffness, gamma};
      const double dt = p.contact_time() / 800;
      const double e = p.restitution();
      SCOPED_TRACE("M = " + std::to_string(M) + ", gamma' = " + std::to_string(gamma));
      for (const PistonHit h : {piston_hit<OdeintVerlet>(gamma, M, dt),
                                piston_hit<HalfStep>(gamma, M, dt)}) {
        EXPECT_NEAR(h.e, e, lag_bound_e(p, e, p.contact_time(), dt));
        EXPECT_LT(h.momentum_error, 1e-12);
        EXPECT_TRUE(h.x_velocity_exact);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Random scenes.

/// Random non-overlapping binary disks (σ1 = 1, σ2 = 1.4, alternating species so they mix) in
/// x ∈ [0, Lx), y ∈ [y_lo, y_hi], at least `gap` apart (periodic in x); random sequential
/// placement, so keep the area fraction below ~0.45.
struct Packing {
  dilatancy::state::Grains grains;
  Coords q;
};
Packing random_packing(std::mt19937_64& rng, std::size_t n, double Lx, double y_lo, double y_hi,
                       double gap = 0.01) {
  const Box box{Lx};
  std::uniform_real_distribution<double> ux(0.0, Lx), uy(y_lo, y_hi);
  Packing p;
  std::vector<double> x, y;
  for (std::size_t i = 0; i < n; ++i) {
    const double R = i % 2 == 0 ? 0.5 : 0.7;
    for (int attempt = 0;; ++attempt) {
      if (attempt > 100'000) throw std::runtime_error("random_packing: too dense");
      const double xi = ux(rng), yi = uy(rng);
      bool free = true;
      for (std::size_t j = 0; j < x.size() && free; ++j) {
        const double reach = R + p.grains.radius[j] + gap;
        const double dx = box.dx(xi, x[j]), dy = yi - y[j];
        free = dx * dx + dy * dy >= reach * reach;
      }
      if (free) {
        x.push_back(xi);
        y.push_back(yi);
        p.grains.radius.push_back(R);
        p.grains.species.push_back(static_cast<std::uint8_t>(i % 2));
        break;
      }
    }
  }
  p.q = x;
  p.q.insert(p.q.end(), y.begin(), y.end());
  return p;
}

/// Random velocities, each component uniform in [−v_max, v_max] (2n entries).
Coords random_velocities(std::mt19937_64& rng, std::size_t n, double v_max) {
  std::uniform_real_distribution<double> u(-v_max, v_max);
  Coords v(2 * n);
  for (double& c : v) c = u(rng);
  return v;
}

// ---------------------------------------------------------------------------------------------
// 4. Elastic gas: momentum to round-off, energy to second order.

struct GasRun {
  double momentum_error;  // max_t |P(t) − P(0)| / Σ m|v(0)|, both components
  double energy_error;    // max_t |E(t) − E(0)| / E(0)
  std::size_t contacts;   // Σ over steps of the contacts (how busy the gas is)
};

template <class Stepper>
GasRun elastic_gas(double dt, double t_end, std::uint64_t seed = 2024, double v_max = 5.0) {
  std::mt19937_64 rng(seed);
  const std::size_t n = 200;
  // Area of 100 + 100 disks = 100 π/4 (1 + 1.96) = 232; in 20 x 20: φ = 0.58 would be too dense
  // for random placement, so y ∈ [0, 27]: φ ≈ 0.43.
  Packing pk = random_packing(rng, n, 20.0, 0.0, 27.0);
  SceneGeometry s;
  s.grains = pk.grains;
  s.box = Box{20.0};
  s.g = 0.0;
  const Coords v = random_velocities(rng, n, v_max);
  Simulation<Hooke, Stepper> sim(s, Hooke{kStiffness, 0.0}, dt, kSkin, pk.q, v);
  const auto momentum = [&](const Coords& w) {
    double px = 0.0, py = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      px += s.grains.mass * w[i];
      py += s.grains.mass * w[n + i];
    }
    return std::array<double, 2>{px, py};
  };
  double scale = 0.0;
  for (std::size_t i = 0; i < n; ++i) scale += s.grains.mass * std::hypot(v[i], v[n + i]);
  const auto p0 = momentum(v);
  sim.rebuild_neighbors();
  const double e0 =
      dilatancy::observe::energies(sim.positions(), sim.velocities(), sim.geometry(),
                                   sim.system().law(), sim.neighbors())
          .total();
  GasRun r{0.0, 0.0, 0};
  const auto steps = static_cast<std::int64_t>(std::llround(t_end / dt));
  for (std::int64_t k = 0; k < steps; ++k) {
    sim.step();
    const auto p = momentum(sim.velocities());
    r.momentum_error = std::max({r.momentum_error, std::abs(p[0] - p0[0]) / scale,
                                 std::abs(p[1] - p0[1]) / scale});
    const auto e = dilatancy::observe::energies(sim.positions(), sim.velocities(),
                                                sim.geometry(), sim.system().law(),
                                                sim.neighbors());
    r.energy_error = std::max(r.energy_error, std::abs(e.total() - e0) / e0);
    r.contacts += e.contacts;
  }
  return r;
}

TEST(Simulation, ElasticPeriodicGasConservesMomentumToRoundOffAndEnergyToSecondOrder) {
  // SPEC §7: γ = 0, periodic, no walls, g = 0, N = 200 at φ ≈ 0.43, velocity components uniform
  // in [−5, 5] (≈ 9000 contact-steps in 2000 steps: ~150 collisions).
  // Momentum: forces are added pairwise (+F to i, −F to j), so Σ m v changes only by round-off,
  // ~ε per addition on sums of size Σ m|v|: measured ≤ 2.2e-16 relative; 1e-12 is asserted.
  // Energy: max |ΔE| over T = 0.2 at Δt = 1e-4 (t_c/50, ω0Δt = 0.063) and Δt/2. Each collision
  // leaves an O((ω0Δt)²) energy error whose sign and size depend on its entry phase
  // (contact_test.cpp header (a)); their sum is a random walk whose prefactor changes with the
  // phases, which differ between Δt and Δt/2. So one scene's ratio is 4 only on average
  // (measured 1.5 to 9.6 over 16 single scenes): the ratio is taken of the mean over 8 seeds,
  // measured 3.50-4.54 over six sets of 8 seeds (3.67 for these); [3, 5.5] is asserted, which
  // still rejects first order (2). Measured max |ΔE|/E: 2.3e-5 to 1.2e-4 at Δt, 7.0e-6 to
  // 2.2e-5 at Δt/2, far above round-off. For γ = 0 the two steppers are the same algorithm
  // (rounding apart).
  const double t_end = 0.2;
  const auto check = [&](auto stepper_tag) {
    using Stepper = decltype(stepper_tag);
    double coarse = 0.0, fine = 0.0;
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      const GasRun a = elastic_gas<Stepper>(1e-4, t_end, seed);
      const GasRun b = elastic_gas<Stepper>(5e-5, t_end, seed);
      EXPECT_LT(a.momentum_error, 1e-12);
      EXPECT_LT(b.momentum_error, 1e-12);
      EXPECT_GT(a.contacts, 5000u);  // a busy gas (not a few isolated collisions)
      EXPECT_GT(b.energy_error, 1e-9);  // well above round-off (~1e-14 relative)
      coarse += a.energy_error;
      fine += b.energy_error;
    }
    EXPECT_GE(coarse / fine, 3.0);
    EXPECT_LE(coarse / fine, 5.5);
  };
  check(OdeintVerlet{});
  check(HalfStep{});
}

// ---------------------------------------------------------------------------------------------
// 5. Energy balance with damping, walls and a sheared free piston (SPEC §3).

/// Both wall rows, N grains placed loosely (φ ≈ 0.4) between them with random velocities, the
/// piston just above the highest grain, free (mass M), loaded with P·Lx and sheared at U.
struct ShearScene {
  SceneGeometry geometry;
  Coords q, v;
};
ShearScene shear_scene(std::uint64_t seed, std::size_t n, double Lx, double y_top, double v_max,
                       double U, double piston_speed) {
  std::mt19937_64 rng(seed);
  ShearScene sc;
  SceneGeometry& s = sc.geometry;
  s.box = Box{Lx};
  s.bottom = wall_row(Lx, seed + 1);
  s.top = wall_row(Lx, seed + 2);
  // Bottom disks reach y ≤ 1 (d ≤ 2), grains have R ≤ 0.7.
  Packing pk = random_packing(rng, n, Lx, 1.0 + 0.7 + 0.01, y_top);
  s.grains = pk.grains;
  s.g = 1.0;
  s.piston_free = true;
  s.piston_mass = 10.0;
  s.piston_load = 1.0 * Lx;  // P = 1
  s.U = U;
  double y_max = 0.0;
  for (std::size_t i = 0; i < n; ++i) y_max = std::max(y_max, pk.q[n + i]);
  sc.q = pk.q;
  sc.q.push_back(0.0);                       // X
  sc.q.push_back(y_max + 0.7 + 1.0 + 0.01);  // Y: clear of every grain
  sc.v = random_velocities(rng, n, v_max);
  sc.v.push_back(U);
  sc.v.push_back(-piston_speed);
  return sc;
}

struct Balance {
  double residual;   // E(T) − E(0) − net_input
  double dissipated; // ∫ dissipated power dt (contacts)
  double work;       // ∫ (drive + load) power dt
  double drift_x;    // |X(T) − (X(0) + U T)|
  bool u_exact;      // Ẋ = U bit for bit at the end
};

template <class Stepper>
Balance energy_balance(double dt, double t_end, std::uint64_t seed = 5) {
  const ShearScene sc = shear_scene(seed, 100, 15.0, 21.0, 2.0, 2.0, 0.0);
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
  const auto& acc = sim.account();
  const SceneGeometry& s = sim.geometry();
  const double X = sim.positions()[s.piston_x_index()];
  return {energy() - e0 - acc.net_input(), acc.dissipated_grain_grain + acc.dissipated_grain_wall,
          acc.work_drive + acc.work_load, std::abs(X - s.U * sim.time()),
          sim.velocities()[s.piston_x_index()] == s.U};
}

TEST(Simulation, EnergyBalanceWithWallsAndShearedPistonClosesToAFractionOfTheDissipation) {
  // SPEC §3: E(T) − E(0) = ∫ (drive + load − dissipation) dt up to integration error. Scene:
  // N = 100, Lx = 15, both rows, g = 1, free piston M = 10, P = 1, U = 2, γ' = 10, grains
  // loose (φ ≈ 0.4) with velocity components up to 2, T = 1 (~12 of energy dissipated, ~26 put
  // in). The account takes each step's power from its one force evaluation (rectangle rule at
  // q(t+Δt), with v(t) in velocity_verlet, v(t+Δt/2) in HalfStepVerlet): an O(Δt) residual.
  // Measured over seeds 1-6, |residual|/dissipated at Δt = 1e-4: VV ≤ 4.3e-3, HS ≤ 3.0e-3;
  // at Δt = 2.5e-5: VV ≤ 4.3e-4, HS ≤ 2.4e-4 (seed 5, asserted here: 1.3e-3, 5.9e-4 and
  // 2.4e-4, 1.5e-4). Bounds: 5e-3 and 6e-4 for both. The order (≈ 1) is measured where the
  // first-order part dominates, in simulation_slow_test.cpp; at these Δt a single scene's
  // residual also carries the phase-random O((ω0Δt)²) collision errors of the elastic gas
  // test, so its ratios scatter (0.7 to 12 over 4x in Δt).
  // Ẋ = U: a[2n] = 0 exactly, so v[2n] stays U bit for bit and X = Σ U Δt, which is U T up to
  // the rounding of 40000 additions (~n ε |X| ≈ 1e-11): 1e-10 is asserted (measured 2.0e-12).
  const double t_end = 1.0;
  const auto check = [&](auto stepper_tag) {
    using Stepper = decltype(stepper_tag);
    const Balance coarse = energy_balance<Stepper>(1e-4, t_end);
    const Balance fine = energy_balance<Stepper>(2.5e-5, t_end);
    EXPECT_GT(coarse.dissipated, 5.0);  // a real test: much energy goes through the dashpots
    EXPECT_GT(coarse.work, 10.0);       // and through the piston
    EXPECT_LT(std::abs(coarse.residual), 5e-3 * coarse.dissipated);
    EXPECT_LT(std::abs(fine.residual), 6e-4 * fine.dissipated);
    for (const Balance& b : {coarse, fine}) {
      EXPECT_TRUE(b.u_exact);
      EXPECT_LT(b.drift_x, 1e-10);
    }
  };
  check(OdeintVerlet{});
  check(HalfStep{});
}

// ---------------------------------------------------------------------------------------------
// 6. The Verlet lists never miss a contact.

/// Contacts (ξ > 0, all_pairs with skin 0) that are not in the Verlet list in use; `found`
/// counts the contacts of each class (grain, bottom, top) the oracle saw.
template <class Sim>
std::size_t missed_contacts(const Sim& sim, std::array<std::size_t, 3>& found) {
  const SceneGeometry& s = sim.geometry();
  const Coords& q = sim.positions();
  const bool piston = s.has_piston();
  const auto contacts = dilatancy::neighbor::all_pairs(
      q, s.grains, s.box, s.bottom, s.top, piston ? q[s.piston_x_index()] : 0.0,
      piston ? q[s.piston_y_index()] : 0.0, 0.0);
  const auto& listed = sim.neighbors().pairs();
  using dilatancy::neighbor::PairIndices;
  // Grain pairs are unordered in the Verlet list (either index may be the larger).
  const auto as_set = [](const PairIndices& p, bool unordered) {
    std::set<std::pair<std::uint32_t, std::uint32_t>> out;
    for (std::size_t k = 0; k < p.size(); ++k) {
      const auto a = p.first[k], b = p.second[k];
      out.emplace(unordered ? std::min(a, b) : a, unordered ? std::max(a, b) : b);
    }
    return out;
  };
  const std::array<std::pair<const PairIndices*, const PairIndices*>, 3> classes{
      {{&contacts.grains, &listed.grains},
       {&contacts.bottom, &listed.bottom},
       {&contacts.top, &listed.top}}};
  std::size_t missed = 0;
  for (std::size_t c = 0; c < classes.size(); ++c) {
    const auto in_list = as_set(*classes[c].second, c == 0);
    for (const auto& pair : as_set(*classes[c].first, c == 0)) {
      ++found[c];
      missed += in_list.count(pair) == 0 ? 1 : 0;
    }
  }
  return missed;
}

TEST(Simulation, VerletListsHoldEveryContactAtEveryStep) {
  // A dense (φ ≈ 0.45) scene with both walls and a free piston sheared at U = 5 falling onto it,
  // fast grains (|v| up to 7) and a thin skin (0.05), so the lists go stale every few dozen
  // steps and the look-ahead of is_stale_for_next_step is exercised, with the piston's motion
  // in it. At every step the oracle's contacts must all be listed: 0 misses, exactly.
  // Measured over the 800 steps: 48 rebuilds; 3760 grain, 46 bottom and 231 piston
  // contact-steps checked; 0 missed, both steppers.
  for (int which = 0; which < 2; ++which) {
    const ShearScene sc = shear_scene(9, 200, 15.0, 36.0, 5.0, 5.0, 10.0);
    std::array<std::size_t, 3> found{};
    std::size_t missed = 0;
    std::uint64_t rebuilds = 0;
    const auto run = [&](auto& sim) {
      for (int k = 0; k < 800; ++k) {
        sim.step();
        missed += missed_contacts(sim, found);
      }
      rebuilds = sim.neighbors().rebuild_count();
    };
    if (which == 0) {
      Simulation<Hooke, OdeintVerlet> sim(sc.geometry, Hooke{kStiffness, 10.0}, 1e-4, 0.05,
                                          sc.q, sc.v);
      run(sim);
    } else {
      Simulation<Hooke, HalfStep> sim(sc.geometry, Hooke{kStiffness, 10.0}, 1e-4, 0.05, sc.q,
                                      sc.v);
      run(sim);
    }
    EXPECT_EQ(missed, 0u);
    EXPECT_GT(rebuilds, 5u);
    EXPECT_GT(found[0], 1000u);
    EXPECT_GT(found[1], 0u);
    EXPECT_GT(found[2], 0u);
  }
}

}  // namespace
