// piston::CvodePiston (SPEC §1 piston equation by CVODE BDF) against its oracles (STYLE P9):
// the damped oscillator in closed form (an analytic spring-dashpot and the engine's TopRowForce
// on one fixed grain), the stiff case where explicit velocity Verlet at Δt = 1e-4 diverges, the
// force functor's analytic derivatives against finite differences, bitwise resume from a
// checkpoint (2000 sub-steps straight vs 1000 + save + a new CvodePiston + 1000), error
// reporting, and the cost per advance of a piston on ~30 contacts (printed, for
// docs/numerics.md "SUNDIALS piston").
//
// The oscillator: M Ÿ = k (Y0 − Y) − c Ẏ − P Lx − M g. With Y_eq = Y0 − (P Lx + M g)/k,
// u = Y − Y_eq, β = c/(2M), ω0 = sqrt(k/M), ω = sqrt(ω0² − β²):
//   u(t) = e^(−βt) [u0 cos ωt + (v0 + β u0)/ω sin ωt]
//   u̇(t) = e^(−βt) [v0 cos ωt − (ω0² u0 + β v0)/ω sin ωt]
#include <gtest/gtest.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iostream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include "dilatancy/contact/contact.hpp"
#include "dilatancy/contact/hertz.hpp"
#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/contact/no_tension.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/neighbor/pairs.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/piston/cvode_piston.hpp"
#include "dilatancy/scene/box.hpp"
#include "dilatancy/state/state.hpp"

namespace {

using dilatancy::contact::Hertz;
using dilatancy::contact::Hooke;
using dilatancy::contact::NoTension;
using dilatancy::dynamics::SceneGeometry;
using dilatancy::piston::CvodeOptions;
using dilatancy::piston::CvodePiston;
using dilatancy::piston::ForceSample;
using dilatancy::piston::PistonForce;
using dilatancy::piston::PistonParameters;
using dilatancy::piston::PistonState;
using dilatancy::piston::RestartPolicy;
using dilatancy::piston::TopRowForce;
using dilatancy::state::Coords;

constexpr double kStiffness = 2e5;  // k' (SPEC §1)
constexpr double kDt = 1e-4;        // the grain step Δt (SPEC §1)

/// F = k (Y0 − Y) − c Ẏ: the piston on one fixed spring-dashpot that never lets go.
class LinearSpring final : public PistonForce {
 public:
  LinearSpring(double k, double c, double y0) : k_(k), c_(c), y0_(y0) {}
  [[nodiscard]] ForceSample evaluate(double /*t*/, double y, double y_dot) const override {
    return {k_ * (y0_ - y) - c_ * y_dot, -k_, -c_};
  }

 private:
  double k_, c_, y0_;
};

/// The closed form of the file comment.
struct DampedOscillator {
  double mass, k, c, y0, load, g;
  double u0, v0;  // initial displacement from Y_eq, velocity

  [[nodiscard]] double y_eq() const { return y0 - (load + mass * g) / k; }
  [[nodiscard]] double beta() const { return c / (2.0 * mass); }
  [[nodiscard]] double omega0() const { return std::sqrt(k / mass); }
  [[nodiscard]] double omega() const { return std::sqrt(k / mass - beta() * beta()); }
  [[nodiscard]] double u(double t) const {
    const double b = beta(), w = omega();
    return std::exp(-b * t) * (u0 * std::cos(w * t) + (v0 + b * u0) / w * std::sin(w * t));
  }
  [[nodiscard]] double u_dot(double t) const {
    const double b = beta(), w = omega(), w0 = omega0();
    return std::exp(-b * t) * (v0 * std::cos(w * t) - (w0 * w0 * u0 + b * v0) / w * std::sin(w * t));
  }
  [[nodiscard]] PistonParameters parameters() const { return {mass, load, g, 0.0}; }
  [[nodiscard]] PistonState initial() const { return {0.0, y_eq() + u0, v0}; }
};

struct TrajectoryError {
  double y = 0.0;      // max |Y − Y_exact| / |u0|
  double y_dot = 0.0;  // max |Ẏ − Ẏ_exact| / (ω0 |u0|)
};

/// CVODE over `steps` grain steps of kDt (t from the step count, as the engine does).
TrajectoryError cvode_error(const DampedOscillator& osc, const PistonForce& force, int steps,
                            const CvodeOptions& options = {}) {
  CvodePiston piston(osc.parameters(), osc.initial(), options);
  TrajectoryError e;
  const double scale_y = std::abs(osc.u0), scale_v = osc.omega0() * std::abs(osc.u0);
  for (int n = 1; n <= steps; ++n) {
    const double t = n * kDt;
    const PistonState s = piston.advance(t, force);
    e.y = std::max(e.y, std::abs(s.y - osc.y_eq() - osc.u(t)) / scale_y);
    e.y_dot = std::max(e.y_dot, std::abs(s.y_dot - osc.u_dot(t)) / scale_v);
  }
  return e;
}

/// Plain explicit velocity Verlet with the half-step velocity in the dashpot (the engine's
/// HalfStepVerlet, SPEC §6) on the same oscillator: max |u| / |u0| over the run, or +∞ once
/// it is not finite.
double explicit_verlet_growth(const DampedOscillator& osc, int steps) {
  const auto acceleration = [&](double u, double v) {
    return (-osc.k * u - osc.c * v) / osc.mass;  // about Y_eq: load and weight cancel
  };
  double u = osc.u0, v = osc.v0, a = acceleration(u, v), growth = 1.0;
  for (int n = 0; n < steps; ++n) {
    const double v_half = v + 0.5 * a * kDt;
    u += v_half * kDt;
    a = acceleration(u, v_half);
    v = v_half + 0.5 * a * kDt;
    if (!std::isfinite(u)) return INFINITY;
    growth = std::max(growth, std::abs(u) / std::abs(osc.u0));
  }
  return growth;
}

// ---------------------------------------------------------------------------------------------
// Closed form.

// Bounds. Every advance restarts CVODE (RestartPolicy::every_advance), whose error test keeps
// the weighted RMS local error of each advance ≤ 1, i.e. each component within
// sqrt(2)·(rtol |y| + atol) of the exact flow; over N advances these add up to at most
// ~1.5 N rtol relative to the oscillation (atol_y = 1e-12 against u0 ≥ 2e-4 and atol_y_dot =
// 1e-10 against ω0 u0 ≥ 0.04 add < 1% to that). So the bound is 1.5 N rtol: 7.5e-6 for 500
// advances, 3e-5 for 2000. Measured (Release, defaults): M = 100: 2.9e-6 (Y), 2.4e-6 (Ẏ);
// M = 0.01: 3.1e-6, 3.1e-6; M = 0.001: 1.3e-8, 2.4e-8 (it decays within ~10 advances). Losing
// an order of accuracy or a wrong Jacobian sign would exceed the bound by orders of magnitude.
double accumulated_bound(int advances, const CvodeOptions& options = {}) {
  return 1.5 * advances * options.rtol;
}

TEST(CvodePiston, DampedOscillatorPaperMass) {
  // Paper piston M = 100 on one contact: ω0 = 44.7, ω0Δt = 4.5e-3; 2000 steps = 1.4 periods.
  const DampedOscillator osc{100.0, kStiffness, 50.0, 10.0, 600.0, 1.0, 1e-3, 0.0};
  const LinearSpring spring(osc.k, osc.c, osc.y0);
  const TrajectoryError e = cvode_error(osc, spring, 2000);
  std::cout << "[ measure  ] M=100 closed-form error: Y " << e.y << ", Ydot " << e.y_dot << "\n";
  EXPECT_LT(e.y, accumulated_bound(2000));
  EXPECT_LT(e.y_dot, accumulated_bound(2000));
}

TEST(CvodePiston, DampedOscillatorStiffMass) {
  // M = 0.01, k = 2e5: ω0 = 4472, ω0Δt = 0.45 (SPEC §6's stiff piston), ζ = 0.01;
  // 500 steps = 36 periods, amplitude down to e^(−βt) = 0.64.
  const DampedOscillator osc{0.01, kStiffness, 0.8944, 10.0, 100.0, 1.0, 2e-4, 0.0};
  const LinearSpring spring(osc.k, osc.c, osc.y0);
  const TrajectoryError e = cvode_error(osc, spring, 500);
  std::cout << "[ measure  ] M=0.01 closed-form error: Y " << e.y << ", Ydot " << e.y_dot
            << "; explicit Verlet max|u|/u0 " << explicit_verlet_growth(osc, 500) << "\n";
  EXPECT_LT(e.y, accumulated_bound(500));
  EXPECT_LT(e.y_dot, accumulated_bound(500));
}

TEST(CvodePiston, ExplicitVerletDivergesWhereCvodeFollowsTheClosedForm) {
  // M = 0.001 on one Hookean contact with γ' = 40 (in the paper's sweep): ω0 = 1.41e4,
  // ω0Δt = 1.41, ζ = γ'/(4 sqrt(k M)) = 0.71. The explicit limit (SPEC §6) is
  // ω0Δt < 2(sqrt(1+ζ²) − ζ) = 1.035, so at Δt = 1e-4 the leapfrog's root
  // λ = −1 − sqrt(2) (|λ| = 2.41 per step) blows up. CVODE is implicit and stays on the
  // closed form (which decays as e^(−10⁴ t)).
  const DampedOscillator osc{0.001, kStiffness, 20.0, 10.0, 100.0, 1.0, 2e-4, 0.0};
  const double zeta = osc.c / (2.0 * std::sqrt(osc.k * osc.mass));
  ASSERT_GT(osc.omega0() * kDt, 2.0 * (std::sqrt(1.0 + zeta * zeta) - zeta));
  const double growth = explicit_verlet_growth(osc, 100);
  EXPECT_GT(growth, 1e30);  // 2.41^100 ≈ 1e38
  const LinearSpring spring(osc.k, osc.c, osc.y0);
  const TrajectoryError e = cvode_error(osc, spring, 2000);
  std::cout << "[ measure  ] M=0.001 explicit Verlet max|u|/u0 after 100 steps " << growth
            << "; CVODE closed-form error Y " << e.y << ", Ydot " << e.y_dot << "\n";
  EXPECT_LT(e.y, accumulated_bound(2000));
  EXPECT_LT(e.y_dot, accumulated_bound(2000));
}

/// The engine's functor on a single grain held fixed under a single piston disk: the contact
/// force on the piston is k (y_i + R_i + R_w − Y) − (γ'/2) Ẏ (n = −ŷ, v_n = Ẏ), the linear
/// spring with Y0 = y_i + R_i + R_w and c = γ'/2 while the contact stays closed.
struct OneGrainScene {
  SceneGeometry geometry;
  Coords q, v;
  dilatancy::neighbor::VerletList neighbors{0.3};

  explicit OneGrainScene(double piston_y) {
    geometry.box = dilatancy::scene::Box{20.0};
    geometry.grains.radius = {0.5};
    geometry.grains.species = {0};
    geometry.top.x = {5.0};
    geometry.top.radius = {0.5};
    q = {5.0, 10.0, 0.0, piston_y};  // x_0 | y_0 | X, Y
    v = {0.0, 0.0, 0.0, 0.0};        // grain at rest, U = 0
    neighbors.rebuild(q, geometry.grains, geometry.box, geometry.bottom, geometry.top, 0.0,
                      piston_y);
  }
};

TEST(CvodePiston, TopRowForceOnOneFixedGrainIsTheDampedOscillator) {
  // M = 0.01 as above; load 100 gives ξ_eq = 5e-4, the amplitude 2e-4 keeps the contact closed.
  const double gamma = 1.7889;  // c = γ'/2 = 0.894: ζ = 0.01
  const DampedOscillator osc{0.01, kStiffness, 0.5 * gamma, 11.0, 100.0, 1.0, 2e-4, 0.0};
  const OneGrainScene scene(osc.initial().y);
  ASSERT_EQ(scene.neighbors.top_pairs().size(), 1u);
  const TopRowForce<Hooke> force(scene.geometry, Hooke{kStiffness, gamma}, scene.neighbors,
                                 scene.q, scene.v);
  const TrajectoryError e = cvode_error(osc, force, 500);
  EXPECT_LT(e.y, accumulated_bound(500));  // the analytic spring's bound: the same ODE
  EXPECT_LT(e.y_dot, accumulated_bound(500));
}

// ---------------------------------------------------------------------------------------------
// Analytic derivatives.

/// A piston row of 8 disks over grains touching them at angles up to ±0.9 rad with overlaps
/// 1e-3…1e-2 and random velocities, plus non-touching pairs; all (grain, disk) pairs listed.
struct ManyContactScene {
  SceneGeometry geometry;
  Coords q, v;
  dilatancy::neighbor::PairIndices pairs;
  double Y = 30.0;

  ManyContactScene() {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    geometry.box = dilatancy::scene::Box{32.0};
    const std::size_t n_disks = 8;
    for (std::size_t w = 0; w < n_disks; ++w) {
      geometry.top.x.push_back(1.0 + 4.0 * static_cast<double>(w));  // 4 apart: one contact per grain
      geometry.top.radius.push_back(0.5 + 0.4 * uniform(rng));
    }
    const double X = 0.37, U = 1.5;
    std::vector<double> x, y, vx, vy;
    for (std::size_t w = 0; w < n_disks; ++w) {
      const double R_i = 0.5 + 0.2 * uniform(rng);
      const double theta = -0.9 + 1.8 * uniform(rng);
      const double xi = 1e-3 + 9e-3 * uniform(rng);
      const double r = R_i + geometry.top.radius[w] - xi;
      geometry.grains.radius.push_back(R_i);
      geometry.grains.species.push_back(0);
      x.push_back(geometry.top.x[w] + X + r * std::sin(theta));
      y.push_back(Y - r * std::cos(theta));
      vx.push_back(-2.0 + 4.0 * uniform(rng));
      vy.push_back(-2.0 + 4.0 * uniform(rng));
    }
    const std::size_t n = x.size();
    q.assign(2 * n + 2, 0.0);
    v.assign(2 * n + 2, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      q[i] = x[i];
      q[n + i] = y[i];
      v[i] = vx[i];
      v[n + i] = vy[i];
    }
    q[2 * n] = X;
    q[2 * n + 1] = Y;
    v[2 * n] = U;
    for (std::uint32_t i = 0; i < n; ++i)
      for (std::uint32_t w = 0; w < n_disks; ++w) pairs.push_back(i, w);
  }
};

/// Central differences: with the overlaps ≥ 1e-3 and the steps below, no contact opens or
/// changes clipping state within ±h. Truncation ~h² F''' ≈ 1e-14 k/σ1² ≈ 1e-9 relative;
/// round-off ~ε |F| / h ≈ 2e-16 · 2e4 / 1e-7 ≈ 4e-5 against derivatives ~1e6 (4e-11 relative).
/// Tolerance 1e-7 relative to the derivative's size: 100× above both.
template <class Law>
void expect_derivatives_match(const Law& law, double Y_dot) {
  const ManyContactScene scene;
  const TopRowForce<Law> force(scene.geometry, law, scene.pairs, scene.q, scene.v);
  const double h_y = 1e-7, h_v = 1e-6;
  const ForceSample f = force.evaluate(0.0, scene.Y, Y_dot);
  const double fd_y =
      (force.evaluate(0.0, scene.Y + h_y, Y_dot).force - force.evaluate(0.0, scene.Y - h_y, Y_dot).force) /
      (2.0 * h_y);
  const double fd_v =
      (force.evaluate(0.0, scene.Y, Y_dot + h_v).force - force.evaluate(0.0, scene.Y, Y_dot - h_v).force) /
      (2.0 * h_v);
  EXPECT_NE(f.force, 0.0);
  EXPECT_NEAR(f.d_force_d_y, fd_y, 1e-7 * std::abs(fd_y) + 1e-6);
  EXPECT_NEAR(f.d_force_d_y_dot, fd_v, 1e-7 * std::abs(fd_v) + 1e-6);
}

TEST(CvodePiston, AnalyticDerivativesMatchFiniteDifferencesHooke) {
  expect_derivatives_match(Hooke{kStiffness, 50.0}, 0.3);
}

TEST(CvodePiston, AnalyticDerivativesMatchFiniteDifferencesHertz) {
  expect_derivatives_match(Hertz{kStiffness, 50.0}, -0.4);
}

TEST(CvodePiston, AnalyticDerivativesMatchFiniteDifferencesNoTension) {
  // γ' = 2000: a contact is clipped where v_n > 2kξ/γ' = 200 ξ (0.2…2), which the random
  // velocities reach for some contacts and not for others; check both kinds are present and
  // that none lies within the finite-difference step of the kink.
  const NoTension<Hooke> law{Hooke{kStiffness, 2000.0}};
  const ManyContactScene scene;
  const std::size_t n = scene.geometry.grain_count();
  int clipped = 0, unclipped = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = scene.geometry.box.dx(scene.q[i], scene.geometry.top.x[i] + scene.q[2 * n]);
    const double dy = scene.q[n + i] - scene.Y;
    const double r = std::hypot(dx, dy), R_w = scene.geometry.top.radius[i];
    const double R_i = scene.geometry.grains.radius[i];
    const double v_n = (scene.v[i] - scene.v[2 * n]) * dx / r + (scene.v[n + i] - 0.1) * dy / r;
    const auto f = law.law.force({R_i + R_w - r, v_n, R_i * R_w / (R_i + R_w)});
    ASSERT_GT(std::abs(f.elastic + f.damping), 1.0) << "contact " << i << " too near the kink";
    (f.elastic + f.damping > 0.0 ? unclipped : clipped) += 1;
  }
  EXPECT_GT(clipped, 0);
  EXPECT_GT(unclipped, 0);
  expect_derivatives_match(law, 0.1);
}

// ---------------------------------------------------------------------------------------------
// Bitwise resume.

/// ~30 grains frozen under a 30-disk piston row (Lx = 30), each touching its disk at an angle,
/// with overlaps around the equilibrium one (P Lx + M g)/(n k); the grains are then moved a
/// little every grain step (y_i + A sin(2π t/T)) so the force changes between advances as in
/// the engine.
struct ThirtyContactScene {
  SceneGeometry geometry;
  Coords q0, q, v;
  dilatancy::neighbor::PairIndices pairs;
  double Y0 = 50.0;

  ThirtyContactScene(double mass, double load) {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    const std::size_t n = 30;
    geometry.box = dilatancy::scene::Box{30.0};
    geometry.piston_mass = mass;
    geometry.piston_load = load;
    const double xi_eq = (load + mass) / (static_cast<double>(n) * kStiffness);
    q.assign(2 * n + 2, 0.0);
    v.assign(2 * n + 2, 0.0);
    for (std::size_t w = 0; w < n; ++w) {
      geometry.top.x.push_back(0.5 + static_cast<double>(w));
      geometry.top.radius.push_back(0.5);
      const double R_i = 0.5 + 0.2 * uniform(rng);
      const double theta = -0.4 + 0.8 * uniform(rng);
      const double r = R_i + 0.5 - xi_eq * (0.5 + uniform(rng)) / std::cos(theta);
      geometry.grains.radius.push_back(R_i);
      geometry.grains.species.push_back(0);
      q[w] = geometry.top.x[w] + r * std::sin(theta);
      q[n + w] = Y0 - r * std::cos(theta);
      v[w] = 0.01 * (uniform(rng) - 0.5);
      v[n + w] = 0.01 * (uniform(rng) - 0.5);
      pairs.push_back(static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(w));
    }
    q[2 * n + 1] = Y0;
    q0 = q;
  }

  /// The frozen grains of grain step n (t_n = n Δt).
  void move_grains_to_step(std::int64_t n_step) {
    const std::size_t n = geometry.grain_count();
    const double t = static_cast<double>(n_step) * kDt;
    for (std::size_t i = 0; i < n; ++i)
      q[n + i] = q0[n + i] + 2e-5 * std::sin(2.0 * std::numbers::pi * (t / 0.01 + 0.1 * i));
  }
};

struct Bits {
  std::uint64_t y, y_dot;
  bool operator==(const Bits&) const = default;
};
Bits bits(const PistonState& s) {
  return {std::bit_cast<std::uint64_t>(s.y), std::bit_cast<std::uint64_t>(s.y_dot)};
}

/// Runs grain steps [from, to) of the scene on `piston`, appending the states.
void run_steps(ThirtyContactScene& scene, CvodePiston& piston, std::int64_t from, std::int64_t to,
               std::vector<Bits>& out) {
  const Hooke law{kStiffness, 10.0};
  for (std::int64_t n = from; n < to; ++n) {
    scene.move_grains_to_step(n);
    // The grains' path over the step starts at step n's positions (t0 = t_n).
    const TopRowForce<Hooke> force(scene.geometry, law, scene.pairs, scene.q, scene.v,
                                   static_cast<double>(n) * kDt);
    out.push_back(bits(piston.advance(static_cast<double>(n + 1) * kDt, force)));
  }
}

void expect_bitwise_resume(double mass, const CvodeOptions& options, bool restart_at_checkpoint) {
  const PistonParameters p{mass, 300.0, 1.0, 0.0};
  const PistonState start{0.0, 50.0, 0.01};
  std::vector<Bits> straight, resumed;
  {
    ThirtyContactScene scene(p.mass, p.load);
    CvodePiston piston(p, start, options);
    run_steps(scene, piston, 0, 1000, straight);
    if (restart_at_checkpoint) piston.restart();  // keep_history: both runs restart here
    run_steps(scene, piston, 1000, 2000, straight);
  }
  PistonState saved;
  {
    ThirtyContactScene scene(p.mass, p.load);
    CvodePiston piston(p, start, options);
    run_steps(scene, piston, 0, 1000, resumed);
    saved = piston.checkpoint();
  }
  {
    ThirtyContactScene scene(p.mass, p.load);
    CvodePiston piston(p, saved, options);  // a new solver from the saved (t, Y, Ẏ)
    run_steps(scene, piston, 1000, 2000, resumed);
  }
  ASSERT_EQ(straight.size(), resumed.size());
  std::size_t first_difference = straight.size();
  for (std::size_t k = 0; k < straight.size(); ++k) {
    if (!(straight[k] == resumed[k])) {
      first_difference = k;
      break;
    }
  }
  EXPECT_EQ(first_difference, straight.size()) << "states differ from grain step "
                                                << first_difference;
}

TEST(CvodePiston, ResumeFromCheckpointIsBitwiseIdentical) {
  // Light piston: ω_p Δt ≈ 2.4 on its 30 contacts, the stiff case CVODE is for.
  expect_bitwise_resume(0.01, CvodeOptions{}, /*restart_at_checkpoint=*/false);
}

TEST(CvodePiston, ResumeWithKeptHistoryIsBitwiseIdenticalWhenBothRunsRestart) {
  CvodeOptions options;
  options.restart = RestartPolicy::keep_history;
  // The paper's M = 100 (a third of the steps of M = 0.01: keeps the suite fast under ASan).
  expect_bitwise_resume(100.0, options, /*restart_at_checkpoint=*/true);
}

// ---------------------------------------------------------------------------------------------
// Errors and the C boundary.

class ThrowingForce final : public PistonForce {
 public:
  [[nodiscard]] ForceSample evaluate(double /*t*/, double /*y*/, double /*y_dot*/) const override {
    throw std::runtime_error("force failed");
  }
};

class NanForce final : public PistonForce {
 public:
  [[nodiscard]] ForceSample evaluate(double /*t*/, double /*y*/, double /*y_dot*/) const override {
    return {NAN, 0.0, 0.0};
  }
};

TEST(CvodePiston, ExceptionsCrossCvodeAsReturnCodesAndAreRethrown) {
  CvodePiston piston({1.0, 0.0, 1.0, 0.0}, {0.0, 5.0, 0.0});
  EXPECT_THROW(piston.advance(kDt, ThrowingForce{}), std::runtime_error);
  EXPECT_EQ(piston.state().t, 0.0);  // unchanged after a throw
  EXPECT_THROW(piston.advance(kDt, NanForce{}), dilatancy::core::NumericalError);
  // Still usable afterwards: free fall, Y = 5 − t²/2. BDF2 and up are exact on a quadratic;
  // what remains is the order-1 start and the Newton tolerance, atol-sized per step
  // (measured 1.1e-12 over the ~20 internal steps): bound 1e-10.
  const LinearSpring none(0.0, 0.0, 0.0);
  const PistonState s = piston.advance(0.1, none);
  EXPECT_EQ(s.t, 0.1);
  EXPECT_NEAR(s.y, 5.0 - 0.005, 1e-10);
  EXPECT_NEAR(s.y_dot, -0.1, 1e-10);
}

TEST(CvodePiston, RejectsBadParametersAndTimes) {
  using dilatancy::core::ConfigError;
  EXPECT_THROW(CvodePiston({0.0, 0.0, 1.0, 0.0}, {}), ConfigError);
  EXPECT_THROW(CvodePiston({1.0, 0.0, 1.0, -1.0}, {}), ConfigError);
  CvodeOptions bad;
  bad.rtol = 0.0;
  EXPECT_THROW(CvodePiston({}, {}, bad), ConfigError);
  EXPECT_THROW(CvodePiston({}, {0.0, NAN, 0.0}), dilatancy::core::NumericalError);
  CvodePiston piston({}, {1.0, 0.0, 0.0});
  const LinearSpring none(0.0, 0.0, 0.0);
  EXPECT_THROW(piston.advance(0.5, none), ConfigError);
  EXPECT_EQ(piston.advance(1.0, none).t, 1.0);  // t_stop == t: no-op
}

// ---------------------------------------------------------------------------------------------
// Cost (printed for docs/numerics.md; asserted only loosely).

/// No allocation per advance, by design: the SUNDIALS objects are made in the constructor;
/// CVodeReInit copies y0 into the preallocated Nordsieck array and zeroes counters;
/// CVodeSetStopTime sets two fields; CVode on N_Vector_Serial of length 2 works in its
/// preallocated vectors; the dense LU factors the preallocated 2×2 SUNMatrix in place with
/// preallocated pivots; TopRowForce lives on the caller's stack and only reads. Checked
/// outside the test suite by counting malloc/calloc/realloc calls over 10⁴ advances (0;
/// docs/numerics.md), since an interposed malloc cannot coexist with ASan.
TEST(CvodePiston, CostPerAdvanceThirtyContacts) {
  for (const double mass : {100.0, 0.01}) {
    for (const RestartPolicy policy : {RestartPolicy::every_advance, RestartPolicy::keep_history}) {
      ThirtyContactScene scene(mass, 300.0);
      CvodeOptions options;
      options.restart = policy;
      CvodePiston piston({mass, 300.0, 1.0, 0.0}, {0.0, 50.0, 0.01}, options);
      const Hooke law{kStiffness, 10.0};
      const int steps = 500;
      const auto start = std::chrono::steady_clock::now();
      for (int n = 0; n < steps; ++n) {
        scene.move_grains_to_step(n);
        const TopRowForce<Hooke> force(scene.geometry, law, scene.pairs, scene.q, scene.v, n * kDt);
        piston.advance((n + 1) * kDt, force);
      }
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const auto& st = piston.statistics();
      std::cout << "[ measure  ] 30 contacts, M=" << mass << ", "
                << (policy == RestartPolicy::every_advance ? "every_advance" : "keep_history")
                << ": " << 1e6 * seconds / steps << " us/advance, "
                << static_cast<double>(st.steps) / steps << " steps, "
                << static_cast<double>(st.rhs_evaluations) / steps << " rhs, "
                << static_cast<double>(st.jacobian_evaluations) / steps << " jac, "
                << static_cast<double>(st.error_test_failures) / steps
                << " err-test fails per advance; Y(end) = " << piston.state().y << "\n";
      EXPECT_EQ(st.advances, steps);
      EXPECT_LT(static_cast<double>(st.steps) / steps, 100.0);  // sanity, not a benchmark
      EXPECT_TRUE(std::isfinite(piston.state().y));
    }
  }
}

}  // namespace
