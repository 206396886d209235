// dynamics::HalfStepVerlet as an odeint stepper: the algorithm of SPEC §6, odeint's
// integrate_const and observers, its order with and without damping, and the explicit
// stability limit of SPEC §6 (which is this stepper's, not velocity_verlet's).
//
// The test ODE is a damped isotropic oscillator for n particles in the [x | y] layout
// (STYLE P3):  r̈ = −ω0² r − 2β ṙ, the overlap equation of SPEC §7 without the contact
// boundaries, with the exact solution
//   x(t) = x0 e^{−βt} (cos ωt + (β/ω) sin ωt),  ω = sqrt(ω0² − β²)   (ẋ(0) = 0).
#include <gtest/gtest.h>

#include <array>
#include <boost/numeric/odeint/integrate/integrate_const.hpp>
#include <boost/numeric/odeint/stepper/stepper_categories.hpp>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <cmath>
#include <cstddef>
#include <functional>
#include <type_traits>
#include <utility>
#include <vector>

#include "dilatancy/contact/pair_class.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"

namespace {

using Coords = std::vector<double>;  // [x_0..x_{n-1} | y_0..y_{n-1}]
using HalfStep = dilatancy::dynamics::HalfStepVerlet<Coords>;
using OdeintVerlet = boost::numeric::odeint::velocity_verlet<Coords>;
using dilatancy::contact::PairClass;

constexpr double kStiffness = 2e5;  // k' (SPEC §1)
constexpr double kGrainPair = 0.5;  // m_eff of two grains

/// r̈ = −ω0² r − 2β ṙ for every coordinate (a second-order odeint system).
struct DampedOscillator {
  double omega0;  // [1/τ]
  double beta;    // [1/τ]
  void operator()(const Coords& q, const Coords& v, Coords& a, double /*t*/) const {
    for (std::size_t i = 0; i < q.size(); ++i) a[i] = -omega0 * omega0 * q[i] - 2.0 * beta * v[i];
  }
  [[nodiscard]] double exact(double x0, double t) const {
    const double omega = std::sqrt(omega0 * omega0 - beta * beta);
    return x0 * std::exp(-beta * t) * (std::cos(omega * t) + beta / omega * std::sin(omega * t));
  }
};

DampedOscillator contact_oscillator(double gamma) {
  const PairClass p{kGrainPair, kStiffness, gamma};
  return {p.natural_frequency(), p.decay_rate()};
}

/// Three particles (the y block differs from the x block), started at rest.
std::pair<Coords, Coords> initial_state() {
  return {Coords{1.0, -0.5, 0.25, 2.0, 0.0, -1.0}, Coords(6, 0.0)};
}

/// max_i |q_i(T) − exact| after integrate_const over [0, T] at step dt.
template <class Stepper>
double error_at(const DampedOscillator& sys, double dt, double t_end) {
  auto [q, v] = initial_state();
  const Coords q0 = q;
  boost::numeric::odeint::integrate_const(Stepper{}, std::ref(sys),
                                          std::make_pair(std::ref(q), std::ref(v)), 0.0, t_end,
                                          dt);
  double worst = 0.0;
  for (std::size_t i = 0; i < q.size(); ++i) {
    worst = std::max(worst, std::abs(q[i] - sys.exact(q0[i], t_end)));
  }
  return worst;
}

/// |q| + |v|/ω0 after n steps from (1, 0): bounded if stable, huge or non-finite if not.
template <class Stepper>
double amplitude_after(const DampedOscillator& sys, double dt, int n) {
  Coords q{1.0}, v{0.0};
  Stepper stepper;
  for (int i = 0; i < n; ++i) {
    stepper.do_step(std::ref(sys), std::make_pair(std::ref(q), std::ref(v)), i * dt, dt);
  }
  return std::abs(q[0]) + std::abs(v[0]) / sys.omega0;
}

TEST(HalfStepVerlet, IsAnOdeintStepper) {
  static_assert(std::is_same_v<HalfStep::stepper_category, boost::numeric::odeint::stepper_tag>);
  static_assert(std::is_same_v<HalfStep::state_type, std::pair<Coords, Coords>>);
  static_assert(std::is_copy_constructible_v<HalfStep>);  // integrate_const copies it
  HalfStep stepper;
  EXPECT_EQ(stepper.order(), 2);
  EXPECT_FALSE(stepper.is_initialized());
  const DampedOscillator sys{10.0, 1.0};
  auto [q, v] = initial_state();
  stepper.initialize(std::ref(sys), q, v, 0.0);
  EXPECT_TRUE(stepper.is_initialized());
  stepper.reset();
  EXPECT_FALSE(stepper.is_initialized());
}

TEST(HalfStepVerlet, OneStepIsTheSpec6Algorithm) {
  // A system that records the velocity it was evaluated with: it must be v_half.
  struct Recording {
    std::vector<Coords>* seen;
    void operator()(const Coords& q, const Coords& v, Coords& a, double /*t*/) const {
      seen->push_back(v);
      for (std::size_t i = 0; i < q.size(); ++i) a[i] = -4.0 * q[i] - 3.0 * v[i];
    }
  };
  std::vector<Coords> seen;
  const Recording sys{&seen};
  Coords q{1.0, 2.0}, v{0.5, -1.0};
  const double dt = 0.1;
  HalfStep stepper;
  stepper.do_step(std::ref(sys), std::make_pair(std::ref(q), std::ref(v)), 0.0, dt);
  ASSERT_EQ(seen.size(), 2U);  // a(0) from (q0, v0), then a(dt) from (q1, v_half)
  for (std::size_t i = 0; i < 2; ++i) {
    const double q0 = i == 0 ? 1.0 : 2.0, v0 = i == 0 ? 0.5 : -1.0;
    const double a0 = -4.0 * q0 - 3.0 * v0;
    const double v_half = v0 + 0.5 * a0 * dt;
    const double q1 = q0 + v_half * dt;
    const double a1 = -4.0 * q1 - 3.0 * v_half;
    EXPECT_DOUBLE_EQ(seen[1][i], v_half);
    EXPECT_DOUBLE_EQ(q[i], q1);
    EXPECT_DOUBLE_EQ(v[i], v_half + 0.5 * a1 * dt);
  }
  // The stored acceleration is reused: the next step makes one new evaluation, not two.
  stepper.do_step(std::ref(sys), std::make_pair(std::ref(q), std::ref(v)), dt, dt);
  EXPECT_EQ(seen.size(), 3U);
  stepper.reset();  // the force field changed outside: evaluate a afresh
  stepper.do_step(std::ref(sys), std::make_pair(std::ref(q), std::ref(v)), 2 * dt, dt);
  EXPECT_EQ(seen.size(), 5U);
  // initialize(a) takes a given acceleration instead of evaluating one.
  stepper.initialize(Coords{0.0, 0.0});
  stepper.do_step(std::ref(sys), std::make_pair(std::ref(q), std::ref(v)), 3 * dt, dt);
  EXPECT_EQ(seen.size(), 6U);
}

TEST(HalfStepVerlet, IntegrateConstCallsTheObserverAtEveryStep) {
  const DampedOscillator sys = contact_oscillator(50.0);
  auto [q, v] = initial_state();
  std::vector<double> times;
  std::vector<double> x0;
  const auto observe = [&](const std::pair<Coords&, Coords&>& x, double t) {
    times.push_back(t);
    x0.push_back(x.first[0]);
  };
  const double dt = 1e-4;
  const std::size_t steps = boost::numeric::odeint::integrate_const(
      HalfStep{}, std::ref(sys), std::make_pair(std::ref(q), std::ref(v)), 0.0, 0.01, dt,
      observe);
  EXPECT_EQ(steps, 100U);
  ASSERT_EQ(times.size(), 101U);  // t = 0 and after each of the 100 steps
  EXPECT_DOUBLE_EQ(times.back(), 0.01);
  EXPECT_DOUBLE_EQ(x0.front(), 1.0);
  EXPECT_DOUBLE_EQ(x0.back(), q[0]);
  // Accuracy after 100 steps (ω0 T = 6.3): first-order lag, measured 9.9e-4 (x = 0.78).
  EXPECT_NEAR(q[0], sys.exact(1.0, 0.01), 2e-3);
}

TEST(HalfStepVerlet, EqualsVelocityVerletWithoutVelocityDependentForces) {
  // With β = 0 the two are the same scheme; they differ only in rounding (q += (v + a dt/2) dt
  // vs q += v dt + a dt²/2), ~1e-16 a step, so 1e-12 after 2000 steps.
  const DampedOscillator sys = contact_oscillator(0.0);
  auto [q1, v1] = initial_state();
  auto [q2, v2] = initial_state();
  boost::numeric::odeint::integrate_const(HalfStep{}, std::ref(sys),
                                          std::make_pair(std::ref(q1), std::ref(v1)), 0.0, 0.2,
                                          1e-4);
  boost::numeric::odeint::integrate_const(OdeintVerlet{}, std::ref(sys),
                                          std::make_pair(std::ref(q2), std::ref(v2)), 0.0, 0.2,
                                          1e-4);
  for (std::size_t i = 0; i < q1.size(); ++i) {
    EXPECT_NEAR(q1[i], q2[i], 1e-12);
    EXPECT_NEAR(v1[i] / sys.omega0, v2[i] / sys.omega0, 1e-12);
  }
}

TEST(HalfStepVerlet, SecondOrderWithoutDampingFirstOrderWithHalfTheLagOfVelocityVerlet) {
  // Errors at T = 0.05 (≈ 5 periods) for Δt = 1e-4, 5e-5, 2.5e-5.
  // γ = 0: both second order and identical (measured log2 ratios 2.01, 2.00).
  // γ = 50: both first order, because the dashpot sees a lagged velocity (Δt for VV, Δt/2
  // here): measured HS 1.13, 1.07 and VV 1.08, 1.03; HS's error is 0.51-0.54 of VV's.
  // Asserted: 2 ± 0.15, 1 ± 0.3 (the O(Δt²) part still lifts the first ratio), 0.4-0.7.
  const double t_end = 0.05;
  const std::array<double, 3> steps{1e-4, 5e-5, 2.5e-5};
  const auto orders = [&](const auto& errors) {
    return std::array<double, 2>{std::log2(errors[0] / errors[1]),
                                 std::log2(errors[1] / errors[2])};
  };
  {
    const DampedOscillator elastic = contact_oscillator(0.0);
    std::array<double, 3> hs{};
    for (int i = 0; i < 3; ++i) hs[i] = error_at<HalfStep>(elastic, steps[i], t_end);
    for (const double p : orders(hs)) EXPECT_NEAR(p, 2.0, 0.15);
  }
  {
    const DampedOscillator damped = contact_oscillator(50.0);
    std::array<double, 3> hs{}, vv{};
    for (int i = 0; i < 3; ++i) {
      hs[i] = error_at<HalfStep>(damped, steps[i], t_end);
      vv[i] = error_at<OdeintVerlet>(damped, steps[i], t_end);
      EXPECT_GT(hs[i], 0.4 * vv[i]);
      EXPECT_LT(hs[i], 0.7 * vv[i]);
    }
    for (const double p : orders(hs)) EXPECT_NEAR(p, 1.0, 0.3);
    for (const double p : orders(vv)) EXPECT_NEAR(p, 1.0, 0.3);
  }
}

TEST(HalfStepVerlet, StabilityLimitIsSpec6) {
  // SPEC §6: ω0 Δt < 2(sqrt(1+ζ²) − ζ). For this stepper that is exact: at 0.99 Δt_crit the
  // amplitude stays bounded, at 1.01 Δt_crit it grows without bound. "Bounded" is < 20: near
  // the limit the discrete orbit is an ellipse with |v|/ω0 up to 1/sqrt(1 − (ω0Δt/2)²) ≈ 7.
  for (const double gamma : {0.0, 50.0, 400.0, 2000.0}) {
    const PairClass p{kGrainPair, kStiffness, gamma};
    const DampedOscillator sys{p.natural_frequency(), p.decay_rate()};
    const double dt_crit = p.critical_time_step();
    SCOPED_TRACE("gamma' = " + std::to_string(gamma));
    EXPECT_LT(amplitude_after<HalfStep>(sys, 0.99 * dt_crit, 5000), 20.0);
    const double unstable = amplitude_after<HalfStep>(sys, 1.01 * dt_crit, 5000);
    EXPECT_TRUE(!std::isfinite(unstable) || unstable > 1e6);
  }
  // odeint's velocity_verlet is less stable once there is damping (its extra stored
  // acceleration adds a mode): measured limits ω0 Δt = 1.38 at ζ = 0.04 and 1.13 at ζ = 0.32,
  // so it diverges at 0.99 Δt_crit, and 0.70 Δt_crit is about its limit.
  const PairClass p{kGrainPair, kStiffness, 50.0};
  const DampedOscillator sys{p.natural_frequency(), p.decay_rate()};
  const double vv = amplitude_after<OdeintVerlet>(sys, 0.99 * p.critical_time_step(), 5000);
  EXPECT_TRUE(!std::isfinite(vv) || vv > 1e6);
  EXPECT_LT(amplitude_after<OdeintVerlet>(sys, 0.70 * p.critical_time_step(), 5000), 20.0);
}

}  // namespace
