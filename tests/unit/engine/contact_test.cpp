// Contact laws against the analytic two-disk collision of SPEC §7 (STYLE P9), simulated with
// odeint's velocity_verlet and with dynamics::HalfStepVerlet.
//
// Numbers for k' = 2e5, two unit-mass disks (m_eff = 1/2): ω0 = 632.5, t_c = 4.967e-3, so
// SPEC's Δt = 1e-4 is ≈ 50 steps a contact and ω0 Δt = 0.063.
//
// What limits the accuracy of e (measured here, explained once so each tolerance can point to it):
//  (a) Contact boundaries. The unclipped dashpot makes the force jump by (γ/2)|v_n| when a
//      contact starts and ends; a fixed-step scheme integrates that jump with an O(Δt) error
//      whose sign and size depend on where in a step the event falls (the entry "phase"). Worst
//      case |δe| ≈ γ Δt (1 + e) / (4 m_eff). Even at γ = 0 the kink of kξ at ξ = 0 leaves a
//      phase-dependent O((ω0Δt)²) error, at most 0.11 (ω0Δt)² here.
//  (b) The damping lag: velocity_verlet evaluates the dashpot with v(t) instead of v(t+Δt),
//      HalfStepVerlet with v(t+Δt/2). Both are O(Δt) (HalfStepVerlet's half as large).
// A collision that enters half a step after t = 0 with Δt = t_c/N also leaves in mid-step, and
// then (a) cancels at leading order: that "aligned" set-up exposes the schemes' own order.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <boost/numeric/odeint/integrate/integrate_const.hpp>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "dilatancy/contact/any_law.hpp"
#include "dilatancy/contact/contact.hpp"
#include "dilatancy/contact/hertz.hpp"
#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/contact/no_tension.hpp"
#include "dilatancy/contact/pair_class.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"

namespace {

using dilatancy::contact::AnyLaw;
using dilatancy::contact::Contact;
using dilatancy::contact::effective_mass;
using dilatancy::contact::Hertz;
using dilatancy::contact::Hooke;
using dilatancy::contact::make_law;
using dilatancy::contact::net;
using dilatancy::contact::NormalForce;
using dilatancy::contact::NormalLaw;
using dilatancy::contact::NoTension;
using dilatancy::contact::PairClass;

using Coords = std::vector<double>;  // [x_i, x_j | y_i, y_j] (STYLE P3)
using OdeintVerlet = boost::numeric::odeint::velocity_verlet<Coords>;
using HalfStep = dilatancy::dynamics::HalfStepVerlet<Coords>;

constexpr double kStiffness = 2e5;  // k' (SPEC §1)
constexpr double kGrainPair = 0.5;  // m_eff of two unit-mass grains
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// The two-body test system: disks i and j, the law of SPEC §1 between them, nothing else.

/// An odeint second-order system sys(q, v, a, t) for two disks. m_j = +∞ is a fixed wall disk
/// (its acceleration −F/m_j is 0).
template <NormalLaw Law>
struct TwoDisks {
  Law law;
  double m_i = 1.0, m_j = 1.0;            // [m]
  double radius_i = 0.5, radius_j = 0.5;  // [σ1]

  struct Geometry {
    double nx, ny;  // n = (r_i − r_j) / r
    Contact contact;
  };

  Geometry geometry(const Coords& q, const Coords& v) const {
    const double dx = q[0] - q[1];
    const double dy = q[2] - q[3];
    const double r = std::hypot(dx, dy);
    const double nx = dx / r, ny = dy / r;
    return {nx, ny,
            Contact{radius_i + radius_j - r, (v[0] - v[1]) * nx + (v[2] - v[3]) * ny,
                    radius_i * radius_j / (radius_i + radius_j)}};
  }

  void operator()(const Coords& q, const Coords& v, Coords& a, double /*t*/) const {
    const Geometry g = geometry(q, v);
    const double f = g.contact.xi > 0.0 ? net(law.force(g.contact)) : 0.0;  // along n, on i
    a[0] = f * g.nx / m_i;
    a[1] = -f * g.nx / m_j;
    a[2] = f * g.ny / m_i;
    a[3] = -f * g.ny / m_j;
  }

  /// Kinetic plus elastic energy (SPEC §3); m_j = ∞ is at rest and adds nothing.
  double energy(const Coords& q, const Coords& v) const {
    const Contact c = geometry(q, v).contact;
    const double kinetic = 0.5 * m_i * (v[0] * v[0] + v[2] * v[2]) +
                           (std::isinf(m_j) ? 0.0 : 0.5 * m_j * (v[1] * v[1] + v[3] * v[3]));
    return kinetic + (c.xi > 0.0 ? law.energy(c) : 0.0);
  }
};

/// How the collision is set up: i moves at v0 towards j (at rest) along a slanted line, so both
/// blocks of the layout are exercised. Contact starts `phase` of a step after t = 0
/// (0 = the disks touch at t = 0, as in STYLE P4's numbers).
struct HeadOn {
  double v0 = 1.0;     // impact speed [sqrt(gσ1)]
  double phase = 0.0;  // in [0, 1)
  double m_i = 1.0, m_j = 1.0;
  double radius_i = 0.5, radius_j = 0.5;
};

struct Collision {
  double e;    // −v_n(after)/v_n(before)
  double t_c;  // from entry (ξ = 0) to the end of the contact, interpolated in the step
};

/// When the contact ends for the measurement of t_c: at ξ = 0 for a plain law, at net force 0
/// for a clipped one (SPEC §7). The wrapped law's unclipped force crosses 0 smoothly, and no
/// later than ξ does (F = kξ + (γ/2)ξ̇ with ξ̇ < 0 on the way out).
template <NormalLaw L>
double end_of_contact(const L& /*law*/, const Contact& c) {
  return c.xi;
}
template <NormalLaw L>
double end_of_contact(const NoTension<L>& law, const Contact& c) {
  return net(law.law.force(c));
}

template <class Stepper, NormalLaw Law>
Collision collide(const Law& law, double dt, const HeadOn& s) {
  const TwoDisks<Law> sys{law, s.m_i, s.m_j, s.radius_i, s.radius_j};
  const double ux = 0.6, uy = 0.8;  // the line of centres, a unit vector
  const double r0 = s.radius_i + s.radius_j + s.v0 * dt * s.phase;
  Coords q{0.0, r0 * ux, 0.0, r0 * uy};
  Coords v{s.v0 * ux, 0.0, s.v0 * uy, 0.0};
  Stepper stepper;
  double t = 0.0, t_in = 0.0, t_out = kInf;
  bool touching = false;
  double xi_prev = sys.geometry(q, v).contact.xi;
  double end_prev = xi_prev;
  // Enough steps for the slowest contact here (an overdamped one, a few hundred t_F).
  for (long step = 0; step < 4'000'000; ++step) {
    stepper.do_step(std::ref(sys), std::make_pair(std::ref(q), std::ref(v)), t, dt);
    t += dt;
    const Contact c = sys.geometry(q, v).contact;
    const double end = end_of_contact(law, c);
    if (!touching && c.xi > 0.0) {
      touching = true;
      t_in = t - dt * c.xi / (c.xi - xi_prev);  // linear in the step: O(dt²)
    } else if (touching && end <= 0.0 && t_out == kInf) {
      t_out = t - dt * end / (end - end_prev);
    }
    // After ξ <= 0 no force acts again (the disks separate), so v_n is final.
    if (touching && c.xi <= 0.0) return {c.v_n / s.v0, t_out - t_in};
    xi_prev = c.xi;
    end_prev = end;
  }
  return {std::nan(""), std::nan("")};
}

/// The largest |e − e_exact| over `n` entry phases at step dt.
template <class Stepper, NormalLaw Law>
double worst_over_phases(const Law& law, double dt, double e_exact, int n = 32) {
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    HeadOn s;
    s.phase = (i + 0.5) / n;
    worst = std::max(worst, std::abs(collide<Stepper>(law, dt, s).e - e_exact));
  }
  return worst;
}

/// Bound (a) of the header: the boundary jump plus the γ = 0 kink, at step dt.
double boundary_error_bound(const PairClass& p, double e, double dt) {
  const double omega_dt = p.natural_frequency() * dt;
  return p.gamma * dt * (1.0 + e) / (4.0 * p.m_eff) + 0.12 * omega_dt * omega_dt;
}

/// Bound (b) of the header for the aligned set-up, for a lag of one step τ = Δt (velocity_verlet;
/// HalfStepVerlet lags τ = Δt/2). A dashpot lagging by τ acts as a mass m_eff(1 − γτ/(2m_eff)):
/// that shifts e by e ln(e) γτ/(4 m_eff (1 − ζ²)) and t_c by −t_c γτ/(4 m_eff); the shifted exit
/// then misses mid-step by |δt_c|/Δt of a step, which costs that fraction of the exit jump
/// γ e Δt/(2 m_eff) in e. Both parts grow like γ² Δt. Verlet's own frequency error adds
/// t_c (ω0Δt)²/24 to t_c. The bounds are 1.5x these estimates.
double lag_bound_e(const PairClass& p, double e, double t, double dt) {
  const double zeta = p.damping_ratio();
  const double mass_shift = p.gamma * dt / (2.0 * p.m_eff);
  const double from_mass = e * std::abs(std::log(e)) * mass_shift / (2.0 * (1.0 - zeta * zeta));
  const double exit_miss = t * mass_shift / 2.0 / dt;  // |δt_c| / Δt
  const double from_exit = exit_miss * p.gamma * e * dt / (2.0 * p.m_eff);
  return 1.5 * (from_mass + from_exit) + 2e-6;  // 2e-6: the γ = 0 kink, 0.11 (π/800)²
}
double lag_bound_t(const PairClass& p, double t, double dt) {
  const double omega_dt = p.natural_frequency() * dt;
  return 1.5 * (t * p.gamma * dt / (4.0 * p.m_eff) + t * omega_dt * omega_dt / 24.0);
}

/// Observed order from errors at dt, dt/2, dt/4: the two log2 ratios.
std::array<double, 2> observed_orders(double e1, double e2, double e3) {
  return {std::log2(std::abs(e1 / e2)), std::log2(std::abs(e2 / e3))};
}

constexpr std::array<double, 5> kGammas{0.0, 1.0, 10.0, 100.0, 400.0};  // γ' swept

// ---------------------------------------------------------------------------------------------
// The laws themselves.

TEST(ContactLaw, HookeIsSpringPlusHalfGammaDashpotWithRepulsionPositive) {
  const Hooke law{kStiffness, 50.0};
  const Contact approaching{1e-3, -2.0, 0.25};  // v_n < 0: closing
  const NormalForce f = law.force(approaching);
  EXPECT_DOUBLE_EQ(f.elastic, 200.0);  // k ξ
  EXPECT_DOUBLE_EQ(f.damping, 50.0);   // −(γ/2) v_n: resists closing, so repels
  EXPECT_DOUBLE_EQ(net(f), 250.0);
  EXPECT_DOUBLE_EQ(law.energy(approaching), 0.5 * kStiffness * 1e-6);
  // The dashpot pulls while the disks separate: the unclipped law attracts (SPEC §1).
  EXPECT_LT(net(law.force(Contact{1e-5, 2.0, 0.25})), 0.0);
}

TEST(ContactLaw, HertzScalesSpringAndDashpotWithRootOverlap) {
  const Hertz law{kStiffness, 50.0};
  const Contact c{4e-3, -1.0, 0.25};
  const double s = std::sqrt(4e-3 * 0.25);  // sqrt(ξ R_ij)
  EXPECT_DOUBLE_EQ(law.force(c).elastic, kStiffness * s * 4e-3);
  EXPECT_DOUBLE_EQ(law.force(c).damping, 0.5 * 50.0 * s);
  EXPECT_DOUBLE_EQ(law.energy(c), 0.4 * kStiffness * std::sqrt(0.25) * std::pow(4e-3, 2.5));
  // A caller that evaluates a separated pair gets zero, not NaN.
  const NormalForce apart = law.force(Contact{-1e-3, -1.0, 0.25});
  EXPECT_EQ(net(apart), 0.0);
  EXPECT_EQ(law.energy(Contact{-1e-3, -1.0, 0.25}), 0.0);
}

TEST(ContactLaw, ElasticPartIsMinusTheDerivativeOfTheEnergy) {
  // Central difference of E(ξ): error O(h²) ≈ E''' h²/6 ≈ 1e-8 relative at h = 1e-6 ξ.
  const auto check = [](const auto& law) {
    for (const double xi : {1e-4, 1e-3, 1e-2}) {
      const double h = 1e-6 * xi;
      const double de = (law.energy(Contact{xi + h, 0.0, 0.35}) -
                         law.energy(Contact{xi - h, 0.0, 0.35})) / (2.0 * h);
      EXPECT_NEAR(law.force(Contact{xi, 0.0, 0.35}).elastic, de, 1e-7 * de) << "xi = " << xi;
    }
  };
  check(Hooke{kStiffness, 10.0});
  check(Hertz{kStiffness, 10.0});
}

TEST(ContactLaw, NoTensionClipsOnlyNetAttraction) {
  const NoTension<Hooke> law{Hooke{kStiffness, 400.0}};
  const Contact separating{1e-5, 2.0, 0.25};  // unclipped: 2 − 400 < 0
  const NormalForce f = law.force(separating);
  EXPECT_DOUBLE_EQ(f.elastic, 2.0);  // the spring and its energy are untouched
  EXPECT_DOUBLE_EQ(net(f), 0.0);
  EXPECT_DOUBLE_EQ(law.energy(separating), law.law.energy(separating));
  const Contact closing{1e-5, -2.0, 0.25};  // repulsive: passed through unchanged
  EXPECT_DOUBLE_EQ(law.force(closing).damping, law.law.force(closing).damping);
  const NoTension<Hertz> hertz{Hertz{kStiffness, 400.0}};
  EXPECT_GE(net(hertz.force(Contact{1e-6, 5.0, 0.25})), 0.0);
}

TEST(ContactLaw, MakeLawChoosesTheAlternativeOnceAndValidates) {
  EXPECT_TRUE(std::holds_alternative<Hooke>(make_law("hooke", kStiffness, 10.0, false)));
  EXPECT_TRUE(std::holds_alternative<Hertz>(make_law("hertz", kStiffness, 10.0, false)));
  EXPECT_TRUE(
      std::holds_alternative<NoTension<Hooke>>(make_law("hooke", kStiffness, 10.0, true)));
  const AnyLaw clipped_hertz = make_law("hertz", kStiffness, 10.0, true);
  ASSERT_TRUE(std::holds_alternative<NoTension<Hertz>>(clipped_hertz));
  EXPECT_EQ(std::get<NoTension<Hertz>>(clipped_hertz).law.gamma, 10.0);
  // One visit gives the concrete law; the energy of the same contact agrees with the type's.
  const Contact c{1e-3, 0.0, 0.25};
  EXPECT_DOUBLE_EQ(std::visit([&](const auto& law) { return law.energy(c); }, clipped_hertz),
                   (Hertz{kStiffness, 10.0}.energy(c)));

  using dilatancy::core::ConfigError;
  EXPECT_THROW((void)make_law("hertzian", kStiffness, 10.0, false), ConfigError);
  EXPECT_THROW((void)make_law("hooke", 0.0, 10.0, false), ConfigError);
  EXPECT_THROW((void)make_law("hooke", kStiffness, -1.0, false), ConfigError);
  EXPECT_THROW((void)make_law("hooke", kStiffness, std::nan(""), false), ConfigError);
  try {
    (void)make_law("hertzian", kStiffness, 10.0, false);
  } catch (const ConfigError& error) {  // names the key, the value and what is allowed
    EXPECT_NE(std::string(error.what()).find("contact.law"), std::string::npos);
    EXPECT_NE(std::string(error.what()).find("hertzian"), std::string::npos);
  }
}

// ---------------------------------------------------------------------------------------------
// PairClass closed forms.

TEST(PairClass, ClosedFormsOfSpec7) {
  const PairClass elastic{kGrainPair, kStiffness, 0.0};
  EXPECT_DOUBLE_EQ(elastic.restitution(), 1.0);
  EXPECT_DOUBLE_EQ(elastic.contact_time(), std::numbers::pi / std::sqrt(2.0 * kStiffness));
  EXPECT_DOUBLE_EQ(elastic.clipped_contact_time(), elastic.contact_time());

  // SPEC §7: ζ = γ/1264.9 for two grains at k' = 2e5 (1264.9 is rounded to 5 digits).
  const PairClass p{kGrainPair, kStiffness, 100.0};
  EXPECT_NEAR(p.damping_ratio(), 100.0 / 1264.9, 1e-5 * p.damping_ratio());
  EXPECT_DOUBLE_EQ(p.decay_rate(), 50.0);
  const double omega = std::sqrt(4e5 - 2500.0);
  EXPECT_NEAR(p.damped_frequency(), omega, 1e-12 * omega);
  EXPECT_NEAR(p.contact_time(), std::numbers::pi / omega, 1e-15);
  const double zeta = p.damping_ratio();
  EXPECT_NEAR(p.restitution(), std::exp(-std::numbers::pi * zeta / std::sqrt(1 - zeta * zeta)),
              1e-15);
  EXPECT_NEAR(p.clipped_restitution(), std::exp(-50.0 * p.clipped_contact_time()), 1e-15);

  // STYLE P9: clipping raises e from 0.351 to 0.435 at γ' = 400 (quoted to 3 digits).
  const PairClass strong{kGrainPair, kStiffness, 400.0};
  EXPECT_NEAR(strong.restitution(), 0.351, 5e-4);
  EXPECT_NEAR(strong.clipped_restitution(), 0.435, 5e-4);
  EXPECT_LT(strong.clipped_contact_time(), strong.contact_time());  // the tail is cut
}

TEST(PairClass, OverdampedContactNeverEndsUnlessClipped) {
  const PairClass critical{kGrainPair, kStiffness, 4.0 * std::sqrt(kStiffness * kGrainPair)};
  EXPECT_TRUE(critical.overdamped());
  EXPECT_EQ(critical.restitution(), 0.0);
  EXPECT_EQ(critical.contact_time(), kInf);
  // Both branches of the clipped forms meet at ζ = 1 in exp(−2) and t_F = 2/β.
  EXPECT_NEAR(critical.clipped_restitution(), std::exp(-2.0), 1e-15);
  EXPECT_NEAR(critical.clipped_contact_time(), 2.0 / critical.decay_rate(), 1e-15);
  const PairClass below{kGrainPair, kStiffness, critical.gamma * (1.0 - 1e-9)};
  const PairClass above{kGrainPair, kStiffness, critical.gamma * (1.0 + 1e-9)};
  // sqrt(1 − ζ²) ~ 4.5e-5 here, so both sides sit within ~1e-8 of the limit.
  EXPECT_NEAR(below.clipped_restitution(), std::exp(-2.0), 1e-8);
  EXPECT_NEAR(above.clipped_restitution(), std::exp(-2.0), 1e-8);
  // Clipped e keeps falling as γ grows.
  double e_prev = 1.0;
  for (double gamma = 100.0; gamma < 1e6; gamma *= 1.5) {
    const double e = PairClass{kGrainPair, kStiffness, gamma}.clipped_restitution();
    EXPECT_LT(e, e_prev) << "gamma = " << gamma;
    e_prev = e;
  }
}

TEST(PairClass, CriticalStepIsSpec6Limit) {
  for (const double gamma : kGammas) {
    const PairClass p{kGrainPair, kStiffness, gamma};
    const double zeta = p.damping_ratio();
    EXPECT_NEAR(p.critical_time_step() * p.natural_frequency(),
                2.0 * (std::sqrt(1.0 + zeta * zeta) - zeta), 1e-14);
  }
  // SPEC §1's Δt = 1e-4 is far inside it for every γ' swept here (ω0 Δt = 0.063).
  EXPECT_GT((PairClass{kGrainPair, kStiffness, 400.0}.critical_time_step()), 20 * 1e-4);
}

TEST(PairClass, WallAndPistonUseTheSameLawWithTheirEffectiveMass) {
  EXPECT_DOUBLE_EQ(effective_mass(1.0, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(effective_mass(1.0, kInf), 1.0);  // fixed wall disk
  EXPECT_DOUBLE_EQ(effective_mass(1.0, 100.0), 100.0 / 101.0);  // piston, M = 100
  // Same γ/2 in every class (SPEC §1), so ζ scales as 1/sqrt(m_eff): the grain–grain ratio is
  // sqrt(2) times the grain–wall one.
  const double gamma = 50.0;
  const PairClass grains{0.5, kStiffness, gamma}, wall{1.0, kStiffness, gamma},
      piston{100.0 / 101.0, kStiffness, gamma};
  EXPECT_NEAR(grains.damping_ratio() / wall.damping_ratio(), std::sqrt(2.0), 1e-14);
  EXPECT_GT(wall.restitution(), grains.restitution());
  EXPECT_GT(piston.restitution(), grains.restitution());

  // The simulated grain–wall and grain–piston collisions follow PairClass with their m_eff.
  // Aligned set-up at t_c/800: measured |δe| = 1.3e-5, |δt_c| = 3.9e-7 for both (lag (b));
  // asserted 5e-5 and 1e-6 (the same lag as the grain pair, with a heavier m_eff).
  for (const double m_j : {kInf, 100.0}) {
    const PairClass p{effective_mass(1.0, m_j), kStiffness, gamma};
    HeadOn s;
    s.phase = 0.5;
    s.m_j = m_j;
    s.radius_j = 0.7;  // a wall disk of diameter 1.4: only R_ij changes, not the Hooke law
    const Collision c = collide<HalfStep>(Hooke{kStiffness, gamma}, p.contact_time() / 800, s);
    EXPECT_NEAR(c.e, p.restitution(), 5e-5) << "m_j = " << m_j;
    EXPECT_NEAR(c.t_c, p.contact_time(), 1e-6) << "m_j = " << m_j;
  }
}

TEST(PairClass, InverseFunctionsRoundTrip) {
  for (const double m_eff : {0.5, 1.0, 100.0 / 101.0}) {
    for (const double e : {1.0, 0.99, 0.9, 0.5, 0.1, 1e-3}) {
      const double gamma = dilatancy::contact::gamma_from_restitution(e, kStiffness, m_eff);
      EXPECT_NEAR((PairClass{m_eff, kStiffness, gamma}.restitution()), e, 1e-13 * (1 + e));
      const double gamma_clipped =
          dilatancy::contact::gamma_from_clipped_restitution(e, kStiffness, m_eff);
      // Bisection to ~4 ulp of γ; e is smooth in γ, so e agrees to ~1e-13.
      EXPECT_NEAR((PairClass{m_eff, kStiffness, gamma_clipped}.clipped_restitution()), e, 1e-12);
      EXPECT_GE(gamma_clipped, gamma);  // clipping keeps more energy: more γ for the same e
    }
    for (const double zeta : {0.0, 0.05, 0.5, 1.0, 3.0}) {
      const double gamma = dilatancy::contact::gamma_from_damping_ratio(zeta, kStiffness, m_eff);
      EXPECT_NEAR((PairClass{m_eff, kStiffness, gamma}.damping_ratio()), zeta, 1e-15 * (1 + zeta));
    }
  }
  // e = 0 means critical damping, the smallest γ with e = 0.
  EXPECT_NEAR(dilatancy::contact::gamma_from_restitution(0.0, kStiffness, 0.5),
              4.0 * std::sqrt(kStiffness * 0.5), 1e-9);
  using dilatancy::core::ConfigError;
  EXPECT_THROW((void)dilatancy::contact::gamma_from_restitution(1.5, kStiffness, 0.5),
               ConfigError);
  EXPECT_THROW((void)dilatancy::contact::gamma_from_restitution(std::nan(""), kStiffness, 0.5),
               ConfigError);
  EXPECT_THROW((void)dilatancy::contact::gamma_from_restitution(0.5, -1.0, 0.5), ConfigError);
  EXPECT_THROW((void)dilatancy::contact::gamma_from_damping_ratio(-0.1, kStiffness, 0.5),
               ConfigError);
  EXPECT_THROW((void)dilatancy::contact::gamma_from_clipped_restitution(0.0, kStiffness, 0.5),
               ConfigError);
  EXPECT_THROW((void)dilatancy::contact::gamma_from_clipped_restitution(0.5, kStiffness, 0.0),
               ConfigError);
}

// ---------------------------------------------------------------------------------------------
// Simulated Hookean head-on collisions against SPEC §7.

TEST(HookeCollision, MatchesSpec7AtSmallStepForBothSteppersWithAndWithoutClipping) {
  // Aligned set-up at Δt = t_c/800: (a) cancels, the O(Δt) lag (b) is left (lag_bound_*).
  for (const double gamma : kGammas) {
    const PairClass p{kGrainPair, kStiffness, gamma};
    const Hooke law{kStiffness, gamma};
    const NoTension<Hooke> clipped{law};
    HeadOn s;
    s.phase = 0.5;
    const double dt = p.contact_time() / 800;
    const double dt_f = p.clipped_contact_time() / 800;
    const double e = p.restitution(), e_f = p.clipped_restitution();
    const double t_c = p.contact_time(), t_f = p.clipped_contact_time();
    SCOPED_TRACE("gamma' = " + std::to_string(gamma));
    EXPECT_NEAR(collide<OdeintVerlet>(law, dt, s).e, e, lag_bound_e(p, e, t_c, dt));
    EXPECT_NEAR(collide<HalfStep>(law, dt, s).e, e, lag_bound_e(p, e, t_c, dt));
    EXPECT_NEAR(collide<OdeintVerlet>(law, dt, s).t_c, t_c, lag_bound_t(p, t_c, dt));
    EXPECT_NEAR(collide<HalfStep>(law, dt, s).t_c, t_c, lag_bound_t(p, t_c, dt));
    EXPECT_NEAR(collide<OdeintVerlet>(clipped, dt_f, s).e, e_f, lag_bound_e(p, e_f, t_f, dt_f));
    EXPECT_NEAR(collide<HalfStep>(clipped, dt_f, s).e, e_f, lag_bound_e(p, e_f, t_f, dt_f));
    EXPECT_NEAR(collide<OdeintVerlet>(clipped, dt_f, s).t_c, t_f, lag_bound_t(p, t_f, dt_f));
    EXPECT_NEAR(collide<HalfStep>(clipped, dt_f, s).t_c, t_f, lag_bound_t(p, t_f, dt_f));
  }
}

TEST(HookeCollision, SpecDtMeetsSpec7BoundsOverEveryEntryPhase) {
  // SPEC §7 at Δt = 1e-4: "about" 5e-4 (γ ≤ 1), 1e-3 (γ = 10), 5e-3 (γ = 100). The error is
  // dominated by the entry/exit phase (a), so take the worst of 32 phases. Measured worst:
  //   γ' = 0: 4.27e-4 (both);  1: VV 4.77e-4, HS 4.71e-4;  10: VV 1.08e-3, HS 1.04e-3;
  //   100: VV 4.34e-3, HS 5.31e-3 (HS is worse at its worst phase, better in rms).
  // So the SPEC figures hold to about 10 %, which is what "about" allows; 1.1x is asserted.
  const double dt = 1e-4;
  const std::array<std::pair<double, double>, 4> spec_bounds{
      {{0.0, 5e-4}, {1.0, 5e-4}, {10.0, 1e-3}, {100.0, 5e-3}}};
  for (const auto& [gamma, bound] : spec_bounds) {
    const PairClass p{kGrainPair, kStiffness, gamma};
    const Hooke law{kStiffness, gamma};
    SCOPED_TRACE("gamma' = " + std::to_string(gamma));
    EXPECT_LE(worst_over_phases<HalfStep>(law, dt, p.restitution()), 1.1 * bound);
    EXPECT_LE(worst_over_phases<OdeintVerlet>(law, dt, p.restitution()), 1.1 * bound);
  }
  // Every γ', clipped or not, stays inside the boundary-jump bound (a) (e.g. γ' = 400: measured
  // worst 1.6e-2 against 2.75e-2; the bound adds entry and exit worst cases, which the phases
  // never reach together).
  for (const double gamma : kGammas) {
    const PairClass p{kGrainPair, kStiffness, gamma};
    const Hooke law{kStiffness, gamma};
    const NoTension<Hooke> clipped{law};
    SCOPED_TRACE("gamma' = " + std::to_string(gamma));
    EXPECT_LE(worst_over_phases<HalfStep>(law, dt, p.restitution()),
              boundary_error_bound(p, p.restitution(), dt));
    EXPECT_LE(worst_over_phases<OdeintVerlet>(law, dt, p.restitution()),
              boundary_error_bound(p, p.restitution(), dt));
    EXPECT_LE(worst_over_phases<HalfStep>(clipped, dt, p.clipped_restitution()),
              boundary_error_bound(p, p.clipped_restitution(), dt));
    EXPECT_LE(worst_over_phases<OdeintVerlet>(clipped, dt, p.clipped_restitution()),
              boundary_error_bound(p, p.clipped_restitution(), dt));
  }
}

TEST(HookeCollision, ReproducesStyleP4VelocityVerletNumbers) {
  // STYLE P4: γ' = 50, disks touching at t = 0 (phase 0): +0.0040, +0.0009, +0.0002 at
  // Δt = t_c/50, /200, /800, and +0.0030 at Δt = 1e-4. Quoted to 1e-4, so ±5e-5 (half a digit).
  // Measured: +0.004003, +0.000920, +0.000225, +0.002978.
  const PairClass p{kGrainPair, kStiffness, 50.0};
  const Hooke law{kStiffness, 50.0};
  const HeadOn touching;
  const auto error_at = [&](double dt) {
    return collide<OdeintVerlet>(law, dt, touching).e - p.restitution();
  };
  EXPECT_NEAR(error_at(p.contact_time() / 50), 0.0040, 5e-5);
  EXPECT_NEAR(error_at(p.contact_time() / 200), 0.0009, 5e-5);
  EXPECT_NEAR(error_at(p.contact_time() / 800), 0.0002, 5e-5);
  EXPECT_NEAR(error_at(1e-4), 0.0030, 5e-5);
}

TEST(HookeCollision, ErrorOfEFallsAtFirstOrderForBothSteppers) {
  // SPEC §6 expects velocity_verlet to be first order with damping; it is. HalfStepVerlet is
  // first order too: its dashpot lags by Δt/2 (header (b)), half velocity_verlet's lag. In the
  // aligned set-up (where (a) cancels) at Δt = t_c/100, /200, /400 the measured log2 ratios are
  //   γ' = 50:  VV 0.92, 0.96  HS 1.02, 1.01;   γ' = 100:  VV 0.97, 0.98  HS 1.02, 1.01,
  // and HS's error is 0.51-0.58 of VV's. In the touching set-up (STYLE P4's) the entry jump
  // dominates and both are first order too (measured 1.00-1.05). Asserted: [0.75, 1.3], and
  // HS below 0.75 of VV.
  for (const double gamma : {50.0, 100.0}) {
    const PairClass p{kGrainPair, kStiffness, gamma};
    const Hooke law{kStiffness, gamma};
    HeadOn aligned;
    aligned.phase = 0.5;
    std::array<double, 3> vv{}, hs{}, vv_touch{}, hs_touch{};
    for (int i = 0; i < 3; ++i) {
      const double dt = p.contact_time() / (100 << i);
      vv[i] = collide<OdeintVerlet>(law, dt, aligned).e - p.restitution();
      hs[i] = collide<HalfStep>(law, dt, aligned).e - p.restitution();
      vv_touch[i] = collide<OdeintVerlet>(law, dt, HeadOn{}).e - p.restitution();
      hs_touch[i] = collide<HalfStep>(law, dt, HeadOn{}).e - p.restitution();
    }
    SCOPED_TRACE("gamma' = " + std::to_string(gamma));
    for (const auto& errors : {vv, hs, vv_touch, hs_touch}) {
      for (const double order : observed_orders(errors[0], errors[1], errors[2])) {
        EXPECT_GE(order, 0.75);
        EXPECT_LE(order, 1.3);
      }
    }
    for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(hs[i]), 0.75 * std::abs(vv[i]));
  }
}

TEST(HookeCollision, ClippingRaisesRestitution) {
  // STYLE P9: 0.351 -> 0.435 at γ' = 400, +0.0026 at γ' = 50 (a simulated figure; the closed
  // forms give +0.00277, the aligned simulations below +0.00278 (HS) and +0.00280 (VV)).
  // Aligned set-up at t_c/800, so each e is within its lag_bound_e.
  for (const double gamma : {1.0, 10.0, 50.0, 100.0, 400.0}) {
    const PairClass p{kGrainPair, kStiffness, gamma};
    const Hooke law{kStiffness, gamma};
    HeadOn s;
    s.phase = 0.5;
    const double dt = p.contact_time() / 800;
    const double dt_f = p.clipped_contact_time() / 800;
    const double raised = collide<HalfStep>(NoTension<Hooke>{law}, dt_f, s).e;
    const double plain = collide<HalfStep>(law, dt, s).e;
    const double e = p.restitution(), e_f = p.clipped_restitution();
    SCOPED_TRACE("gamma' = " + std::to_string(gamma));
    EXPECT_NEAR(raised - plain, e_f - e,
                lag_bound_e(p, e, p.contact_time(), dt) +
                    lag_bound_e(p, e_f, p.clipped_contact_time(), dt_f));
    // At γ' = 1 the rise (2.5e-6) is below that resolution; from γ' = 10 on it is not.
    if (gamma >= 10.0) {
      EXPECT_GT(raised, plain);
    }
  }
  // SPEC's Δt = 1e-4 resolves STYLE's figures at γ' = 400 only to bound (a) (2.8e-2); at
  // Δt = 1e-5 the bound is 2.8e-3 (measured 0.3507 and 0.4354), so 1.5e-3 is asserted.
  const double dt = 1e-5;
  EXPECT_NEAR(collide<HalfStep>(Hooke{kStiffness, 400.0}, dt, HeadOn{}).e, 0.351, 1.5e-3);
  EXPECT_NEAR(collide<HalfStep>(NoTension<Hooke>{Hooke{kStiffness, 400.0}}, dt, HeadOn{}).e,
              0.435, 1.5e-3);
}

TEST(HookeCollision, OverdampedContactEndsOnlyWhenClipped) {
  // ζ = 1.58: unclipped, ξ → 0+ only asymptotically, so the disks part at ~zero speed.
  // Clipped, the net force reaches 0 at t_F and the disks leave with the closed-form e.
  const PairClass p{kGrainPair, kStiffness, 2000.0};
  ASSERT_TRUE(p.overdamped());
  HeadOn s;
  s.phase = 0.5;
  const double dt = p.clipped_contact_time() / 400;
  EXPECT_LT(collide<HalfStep>(Hooke{kStiffness, 2000.0}, dt, s).e, 1e-6);
  const Collision c = collide<HalfStep>(NoTension<Hooke>{Hooke{kStiffness, 2000.0}}, dt, s);
  // First-order lag (b): relative errors of order β Δt = 6.7e-3 (measured 5.2e-3 in e,
  // 4.7e-3 in t_F), so 1.5 β Δt is asserted.
  const double tol = 1.5 * p.decay_rate() * dt;
  EXPECT_NEAR(c.e, p.clipped_restitution(), tol * p.clipped_restitution());
  EXPECT_NEAR(c.t_c, p.clipped_contact_time(), tol * p.clipped_contact_time());
}

TEST(HookeCollision, ElasticEnergyIsConservedToSecondOrder) {
  // γ = 0 (SPEC §7): the max energy error over the collision falls by ~4 per halving of Δt.
  // Observed with integrate_const and an observer at every step, at Δt = t_c/50, /100, /200.
  // Measured ratios 4.00, 4.00 (Hooke) and 3.88, 3.92 (Hertz: its ξ^(3/2) kink at ξ = 0 is
  // rougher), so [3.5, 4.5] is asserted.
  const auto max_energy_error = [](const auto& law, double dt) {
    const TwoDisks<std::decay_t<decltype(law)>> sys{law};
    Coords q{0.0, 1.0, 0.0, 0.0};  // touching at t = 0
    Coords v{1.0, 0.0, 0.0, 0.0};
    const double e0 = sys.energy(q, v);
    double worst = 0.0;
    const auto observe = [&](const std::pair<Coords&, Coords&>& x, double /*t*/) {
      worst = std::max(worst, std::abs(sys.energy(x.first, x.second) - e0));
    };
    boost::numeric::odeint::integrate_const(HalfStep{}, std::ref(sys),
                                            std::make_pair(std::ref(q), std::ref(v)), 0.0,
                                            0.1, dt, observe);
    return worst / e0;
  };
  const Hooke hooke{kStiffness, 0.0};
  const Hertz hertz{kStiffness, 0.0};
  const double t_hooke = PairClass{kGrainPair, kStiffness, 0.0}.contact_time();
  const double t_hertz = dilatancy::contact::hertz_contact_time(hertz, 0.25, kGrainPair, 1.0);
  for (const double t_c : {t_hooke, t_hertz}) {
    std::array<double, 3> err{};
    for (int i = 0; i < 3; ++i) {
      const double dt = t_c / (50 << i);
      err[i] = t_c == t_hooke ? max_energy_error(hooke, dt) : max_energy_error(hertz, dt);
    }
    SCOPED_TRACE(t_c == t_hooke ? "hooke" : "hertz");
    EXPECT_GT(err[0], 0.0);
    for (int i = 0; i < 2; ++i) {
      EXPECT_GE(err[i] / err[i + 1], 3.5);
      EXPECT_LE(err[i] / err[i + 1], 4.5);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Hertzian head-on collisions against SPEC §7.

TEST(HertzCollision, RestitutionFollowsSmallDissipationFormula) {
  // The formula is first order in γ'; the next term of the series makes the relative deviation
  // of 1 − e grow like (1 − e) (measured −0.60 (1 − e) to −0.64 (1 − e)). At Δt = t_c/2000
  // the step adds < 2e-5 relative (Δt/4 changes the ratio by 7e-6 at most). So
  // |ratio − 1| <= (1 − e) + 3e-4 is asserted.
  for (const double gamma : {1.0, 10.0}) {
    for (const double v0 : {0.1, 1.0, 10.0}) {
      const Hertz law{kStiffness, gamma};
      const double e_formula = dilatancy::contact::hertz_restitution(law, 0.25, kGrainPair, v0);
      const double t_formula = dilatancy::contact::hertz_contact_time(law, 0.25, kGrainPair, v0);
      HeadOn s;
      s.v0 = v0;
      const Collision c = collide<HalfStep>(law, t_formula / 2000, s);
      const double ratio = (1.0 - c.e) / (1.0 - e_formula);
      SCOPED_TRACE("gamma' = " + std::to_string(gamma) + ", v0 = " + std::to_string(v0));
      EXPECT_NEAR(ratio, 1.0, (1.0 - e_formula) + 3e-4);
    }
  }
  // e falls with v0 as v0^(1/5): a decade of v0 multiplies 1 − e by 10^0.2 = 1.585.
  const Hertz law{kStiffness, 1.0};
  HeadOn slow, fast;
  slow.v0 = 0.1;
  fast.v0 = 1.0;
  const double t_slow = dilatancy::contact::hertz_contact_time(law, 0.25, kGrainPair, 0.1);
  const double t_fast = dilatancy::contact::hertz_contact_time(law, 0.25, kGrainPair, 1.0);
  const double ratio = (1.0 - collide<HalfStep>(law, t_fast / 2000, fast).e) /
                       (1.0 - collide<HalfStep>(law, t_slow / 2000, slow).e);
  EXPECT_NEAR(ratio, std::pow(10.0, 0.2), 2e-3);  // both ends carry the ≤ 1e-3 deviations above
}

TEST(HertzCollision, ContactTimeFollowsElasticFormula) {
  // SPEC's 3.218 is 2.9432 (5/4)^(2/5) = 3.21837 rounded (1.1e-4 relative); γ' = 1 lengthens
  // the contact by ~1e-5 relative; the interpolated t_c at t_c/2000 is good to ~1e-6.
  // Measured deviations 4e-5 to 8e-5; 2e-4 relative is asserted.
  const Hertz law{kStiffness, 1.0};
  for (const double v0 : {0.1, 1.0, 10.0}) {
    const double t_formula = dilatancy::contact::hertz_contact_time(law, 0.25, kGrainPair, v0);
    HeadOn s;
    s.v0 = v0;
    const Collision c = collide<HalfStep>(law, t_formula / 2000, s);
    EXPECT_NEAR(c.t_c / t_formula, 1.0, 2e-4) << "v0 = " << v0;
  }
}

}  // namespace
