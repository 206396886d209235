// dynamics::ImexSimulation (ARKODE IMEX, damping implicit, matrix-free GMRES) against closed
// forms of the overdamped Hookean contact (SPEC §7, pair_class.hpp), at a Δt where the explicit
// half-step Verlet is unstable (STYLE P9: an oracle, and a test that can fail).
//
// The overlap of a head-on Hookean contact obeys m_eff ξ̈ + (γ/2) ξ̇ + k ξ = F_ext with
// β = γ/(4 m_eff), ω0² = k/m_eff. Overdamped (ζ = β/ω0 > 1): λ± = −β ± κ, κ = sqrt(β² − ω0²),
//   ξ(t) = ξ_eq + A e^(λ+ t) + B e^(λ− t),   A + B = ξ(0) − ξ_eq,  λ+ A + λ− B = ξ̇(0),
// with ξ_eq = F_ext/k. The unclipped contact never opens (ξ → ξ_eq > 0 or 0+ monotonically
// after its maximum), so the closed form holds for all t: the contact set never changes.
// γ' = 1e5 gives, for two grains (m_eff = 1/2): ζ = 79, λ+ ≈ −4, λ− ≈ −1e5, and the explicit
// limit Δt_crit = 2(sqrt(1+ζ²) − ζ)/ω0 = 2.0e-5, a fifth of SPEC's Δt = 1e-4.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iostream>
#include <limits>
#include <random>

#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/contact/pair_class.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/imex_grains.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/dynamics/simulation.hpp"
#include "dilatancy/scene/box.hpp"
#include "dilatancy/scene/walls.hpp"
#include "dilatancy/state/state.hpp"

namespace {

using dilatancy::contact::Hooke;
using dilatancy::contact::PairClass;
using dilatancy::dynamics::ImexMethod;
using dilatancy::dynamics::ImexOptions;
using dilatancy::dynamics::ImexSimulation;
using dilatancy::dynamics::SceneGeometry;
using dilatancy::dynamics::Simulation;
using dilatancy::scene::Box;
using dilatancy::state::Coords;
using HalfStep = dilatancy::dynamics::HalfStepVerlet<Coords>;

constexpr double kStiffness = 2e5;  // k' (SPEC §1)
constexpr double kGamma = 1e5;      // γ': ζ ≈ 79 for two grains
constexpr double kDt = 1e-4;        // SPEC's Δt, the interval of the IMEX loop
constexpr double kSkin = 0.3;

/// The closed form of the file comment.
struct Overdamped {
  double m_eff, k, gamma, xi0, xi_dot0, xi_eq;
  [[nodiscard]] double beta() const { return gamma / (4.0 * m_eff); }
  [[nodiscard]] double kappa() const { return std::sqrt(beta() * beta() - k / m_eff); }
  [[nodiscard]] double xi(double t) const {
    const double slow = -beta() + kappa(), fast = -beta() - kappa();
    const double d0 = xi0 - xi_eq;
    const double a = (xi_dot0 - fast * d0) / (slow - fast), b = d0 - a;
    return xi_eq + a * std::exp(slow * t) + b * std::exp(fast * t);
  }
};

/// Two unit-mass disks of radius 1/2 on the x axis of a periodic box without walls or gravity,
/// overlapping by xi0 and approaching at xi_dot0 (each at half of it). ξ = 1 − (x1 − x0).
struct TwoDisks {
  SceneGeometry geometry;
  Coords q, v;
  Overdamped exact;
};

TwoDisks two_disks(double xi0, double xi_dot0) {
  TwoDisks s;
  s.geometry.grains.radius = {0.5, 0.5};
  s.geometry.grains.species = {0, 0};
  s.geometry.box = Box{20.0};
  s.geometry.g = 0.0;
  s.q = {10.0 - 0.5 * (1.0 - xi0), 10.0 + 0.5 * (1.0 - xi0), 5.0, 5.0};
  s.v = {0.5 * xi_dot0, -0.5 * xi_dot0, 0.0, 0.0};
  s.exact = {0.5, kStiffness, kGamma, xi0, xi_dot0, 0.0};
  return s;
}

double two_disk_overlap(const Coords& q) { return 1.0 - (q[1] - q[0]); }

/// Max |ξ − ξ_exact| over the samples at every interval of [0, T], and the largest ξ.
struct OverlapError {
  double max_error = 0.0, max_overlap = 0.0;
};

template <class Sim, class Overlap>
OverlapError track(Sim& sim, const Overdamped& exact, double T, Overlap overlap) {
  OverlapError out;
  const auto steps = static_cast<long>(std::llround(T / kDt));
  for (long k = 0; k < steps; ++k) {
    sim.step();
    const double xi = overlap(sim.positions());
    const double expected = exact.xi(sim.time());
    if (!std::isfinite(xi)) return {std::numeric_limits<double>::infinity(), 0.0};
    out.max_error = std::max(out.max_error, std::abs(xi - expected));
    out.max_overlap = std::max(out.max_overlap, expected);
  }
  return out;
}

/// One IMEX run of the two disks over [0, T]: the largest error over the samples, the error at
/// T relative to ξ(T), and the counters.
struct ImexRun {
  OverlapError error;
  double final_relative_error = 0.0;
  dilatancy::dynamics::ImexStatistics statistics;
};

ImexRun run_two_disks(const TwoDisks& s, const ImexOptions& o, double T) {
  ImexSimulation<Hooke> sim(s.geometry, Hooke{kStiffness, kGamma}, kDt, kSkin, s.q, s.v, 0.0, o);
  ImexRun r;
  r.error = track(sim, s.exact, T, two_disk_overlap);
  const double xi_T = s.exact.xi(sim.time());
  r.final_relative_error = std::abs(two_disk_overlap(sim.positions()) - xi_T) / xi_T;
  r.statistics = sim.statistics();
  // Momentum: the pair forces are equal and opposite in both halves of the split, so every
  // pass conserves Σ v to round-off (speeds ≤ 0.5: a few 1e-16 per step); 1e-12 asserted.
  EXPECT_NEAR(sim.velocities()[0] + sim.velocities()[1], 0.0, 1e-12);
  std::cout << "[" << dilatancy::dynamics::method_name(o.method) << " "
            << dilatancy::dynamics::partition_name(o.partition)
            << (o.fixed_step > 0 ? " h = " : " rtol ") << (o.fixed_step > 0 ? o.fixed_step : o.rtol)
            << "] max |xi error| " << r.error.max_error << " of max xi " << r.error.max_overlap
            << ", at T " << r.final_relative_error << " of xi(T); " << r.statistics.steps << " steps, "
            << r.statistics.force_passes() << " force passes, " << r.statistics.linear_iterations
            << " GMRES iterations\n";
  return r;
}

TEST(ImexGrains, TwoDisksOverdampedHeadOnFollowTheClosedForm) {
  const PairClass pair{0.5, kStiffness, kGamma};
  ASSERT_GT(pair.damping_ratio(), 50.0);
  ASSERT_LT(pair.critical_time_step(), 0.25 * kDt);  // explicit at kDt is well past its limit

  // ξ(0) = 1e-4 (inside: no contact event to resolve), closing at 1: the fast mode (rate
  // γ/(2 m_eff) = 1e5) brings ξ̇ to the slow manifold, adding the penetration
  // v0 m_eff/(γ/2) = 1e-5; then ξ decays at λ+ ≈ −4 from its maximum ≈ 1.1e-4.
  const TwoDisks s = two_disks(1e-4, 1.0);
  const double T = 0.05;  // 500 intervals: the transient, then a quarter of the slow decay
  const double penetration = 1.0 * 0.5 / (0.5 * kGamma);

  {
    // Adaptive ARK3(2)4L at rtol 1e-7, atol 1e-12 σ1: each internal step's local error is held
    // to ~atol in ξ; the ODE contracts, so the global error stays at a few local ones (measured
    // 9e-14 σ1, the printout). Bound 1e-6 of the largest overlap (1.1e-10 σ1): 1000× the
    // measurement, far below what a wrong split (a force counted twice or not at all) makes,
    // O(ξ).
    ImexOptions o;
    o.method = ImexMethod::ark324;
    o.rtol = 1e-7;
    o.atol_position = 1e-12;
    o.atol_velocity = 1e-9;
    const ImexRun r = run_two_disks(s, o, T);
    EXPECT_LT(r.error.max_error, 1e-6 * r.error.max_overlap);
    EXPECT_GT(r.statistics.jacobian_products, 0);  // the Krylov solver was used
  }
  {
    // Fixed-step ARS(2,2,2) at h = Δt = 1e-4, h × 1e5 = 10: the fast mode is not resolved, the
    // L-stable implicit half damps it within a step instead. An unresolved impact can lose at
    // most its penetration (1e-5 σ1, 9% of the largest overlap); measured max error 2.0e-6 σ1,
    // in the first interval. Bound: the penetration. After it the solution is on the slow
    // manifold, where the scheme is second order in h|λ+| = 4e-4: the error at T, relative to
    // ξ(T), is what the first interval left, decayed (measured 1.2e-5); bound 1e-3.
    ImexOptions o;
    o.method = ImexMethod::ars222;
    o.fixed_step = kDt;
    const ImexRun r = run_two_disks(s, o, T);
    EXPECT_LT(r.error.max_error, penetration);
    EXPECT_LT(r.final_relative_error, 1e-3);
    // The other partition (positions from the explicit weights, one of them negative in
    // ARS(2,2,2)) turns the relaxed velocity jump into an O(h v0) error: the reason
    // kinematics_implicit is the default (imex_grains.hpp). Measured 3.7e-5 σ1 (18× the above)
    // and 0.30 of ξ(T) at T.
    o.partition = dilatancy::dynamics::ImexPartition::kinematics_explicit;
    const ImexRun worse = run_two_disks(s, o, T);
    EXPECT_GT(worse.error.max_error, 5.0 * r.error.max_error);
    EXPECT_GT(worse.final_relative_error, 1e-1);
  }
  {
    // The same Δt with the explicit half-step Verlet: past its limit it diverges (the point
    // of the implicit damping): the relative velocity grows ×(1 − hγ/(2 m_eff)) = ×(−9) a step
    // until the disks fly apart, so ξ ends far from the closed form.
    Simulation<Hooke, HalfStep> sim(s.geometry, Hooke{kStiffness, kGamma}, kDt, kSkin, s.q, s.v);
    bool diverged = false;
    try {
      const OverlapError e = track(sim, s.exact, T, two_disk_overlap);
      diverged = !(e.max_error < e.max_overlap);  // NaN included
    } catch (const dilatancy::core::NumericalError&) {
      diverged = true;  // the neighbour list refuses a non-finite position
    }
    EXPECT_TRUE(diverged);
  }
}

TEST(ImexGrains, GrainSettlesOnAWallDiskWithGravityCountedOnce) {
  // One grain just touching the top of a fixed wall disk, at rest, under gravity: the overlap
  // creeps (overdamped, m_eff = 1, ζ = 56) to ξ_eq = m g / k = 5e-6. Gravity in both halves
  // would give 1e-5, in neither 0: the test tells them apart by 100%.
  const double R = 0.5;
  SceneGeometry s;
  s.box = Box{10.0};
  std::mt19937_64 rng(7);
  s.bottom = dilatancy::scene::make_wall_row(10.0, rng);
  s.grains.radius = {R};
  s.grains.species = {0};
  s.g = 1.0;
  const std::size_t w = 5;
  const double x_w = s.bottom.x[w], R_w = s.bottom.radius[w];
  const Coords q{x_w, R + R_w}, v{0.0, 0.0};
  const Overdamped exact{1.0, kStiffness, kGamma, 0.0, 0.0, s.g * s.grains.mass / kStiffness};
  ImexOptions o;
  o.rtol = 1e-7;
  o.atol_position = 1e-13;
  o.atol_velocity = 1e-10;
  ImexSimulation<Hooke> sim(s, Hooke{kStiffness, kGamma}, kDt, kSkin, q, v, 0.0, o);
  // T = 2: eight slow time constants (λ+ = −k/(γ/2) ≈ −4: e^(−8) = 3e-4 of ξ_eq left).
  const OverlapError e = track(sim, exact, 2.0, [&](const Coords& p) { return R + R_w - p[1]; });
  std::cout << "[grain on wall] max |xi error| = " << e.max_error << " of xi_eq "
            << exact.xi_eq << "\n";
  // Local errors held at ~1e-13 σ1 (atol) over 2e4 intervals of a contracting ODE; the bound,
  // 1e-3 ξ_eq = 5e-9 σ1, is far below the 5e-6 a miscounted gravity would make.
  EXPECT_LT(e.max_error, 1e-3 * exact.xi_eq);
  EXPECT_NEAR(R + R_w - sim.positions()[1], exact.xi(sim.time()), 1e-3 * exact.xi_eq);
  EXPECT_EQ(sim.positions()[0], x_w);  // n_x = 0 exactly: never a sideways force
}

TEST(ImexGrains, RejectsOptionsItCannotHonour) {
  const TwoDisks s = two_disks(1e-4, 1.0);
  ImexOptions o;
  o.method = ImexMethod::ars222;  // no embedded error estimate: needs a fixed step
  EXPECT_THROW((ImexSimulation<Hooke>(s.geometry, Hooke{kStiffness, kGamma}, kDt, kSkin, s.q, s.v, 0.0, o)),
               dilatancy::core::ConfigError);
  ImexOptions bad;
  bad.rtol = 0.0;
  EXPECT_THROW((ImexSimulation<Hooke>(s.geometry, Hooke{kStiffness, kGamma}, kDt, kSkin, s.q, s.v, 0.0, bad)),
               dilatancy::core::ConfigError);
}

}  // namespace
