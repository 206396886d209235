// Spatial order (integrator.sort_every, issue 5): the Simulation renumbers its grains in cell
// order at list rebuilds and keeps internal index → original id. The physics must not change,
// what a caller reads in original order must be the scene's grain i, and a resume from the
// internal state plus the order must continue bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/simulation.hpp"
#include "dilatancy/scene/scene_config.hpp"
#include "layer_fixture.hpp"

namespace {

using dilatancy::contact::Hooke;
using dilatancy::state::Coords;

using HalfStep = dilatancy::dynamics::HalfStepVerlet<Coords>;
using OdeintVerlet = boost::numeric::odeint::velocity_verlet<Coords>;
using Sim = dilatancy::dynamics::Simulation<Hooke, HalfStep>;

/// The threads suite's compressed, sheared layer (layer_fixture.hpp), with its grain indices
/// shuffled over the lattice sites, so that index order says nothing about position (as after
/// the preparation's random insertion), and bidisperse: every third grain of radius 0.47
/// instead of 0.5, so a permutation of the radii that went wrong changes the forces. Random
/// velocities up to 1.
using Scene = dilatancy::dynamics::testing::LayerScene;
Scene shuffled_layer(std::uint64_t seed, std::size_t rows, std::size_t columns) {
  return dilatancy::dynamics::testing::compressed_sheared_layer(
      seed, rows, columns, {.v_max = 1.0, .shuffled = true, .bidisperse = true});
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

bool is_identity(const std::vector<std::uint32_t>& ids) {
  for (std::size_t k = 0; k < ids.size(); ++k)
    if (ids[k] != k) return false;
  return true;
}

constexpr double kDt = 1e-4, kSkin = 0.1;
const Hooke kLaw{2e5, 10.0};

TEST(SpatialOrder, SortedRunFollowsTheUnsortedTrajectoryInOriginalIds) {
  const Scene sc = shuffled_layer(7, 16, 20);  // 320 grains
  Sim plain(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v);
  Sim sorted(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v);
  sorted.set_sort_every(2);  // a renumbering at every other rebuild: several during the run
  std::vector<std::vector<std::uint32_t>> orders;
  for (int k = 0; k < 2000; ++k) {
    plain.step();
    sorted.step();
    if (orders.empty() || orders.back() != sorted.original_ids()) orders.push_back(sorted.original_ids());
  }
  ASSERT_GE(sorted.neighbors().rebuild_count(), 8u);
  ASSERT_GE(orders.size(), 2u) << "the order never changed after the first sort";
  EXPECT_FALSE(is_identity(sorted.original_ids()));
  EXPECT_EQ(plain.original_ids().size(), 0u);  // off by default: never renumbered

  // Not bitwise: each grain's force is summed over its pairs in list order, and the list
  // follows the indices, so the sums round differently from the first step on (~1e-16
  // relative), and the dense contact network amplifies that. Measured after 2000 steps
  // (t = 0.2, 49 rebuilds, 25 different orders): max |Δq| = 1.4e-17 σ1, |Δv| = 1.0e-14 σ1/τ;
  // the bounds leave about four orders of magnitude for other compilers and are far below a
  // real error (with the radii left unpermuted: |Δq| = 7.5 σ1, |Δv| = 81 σ1/τ).
  const Coords q = sorted.original_positions(), v = sorted.original_velocities();
  const Coords& q0 = plain.positions();
  const Coords& v0 = plain.velocities();
  ASSERT_EQ(q.size(), q0.size());
  const std::size_t n = sc.geometry.grain_count();
  double dq = 0.0, dv = 0.0;
  for (std::size_t k = 0; k < q.size(); ++k) {
    const double d = k < n ? sc.geometry.box.dx(q[k], q0[k]) : q[k] - q0[k];  // x: wrapped
    dq = std::max(dq, std::abs(d));
    dv = std::max(dv, std::abs(v[k] - v0[k]));
  }
  EXPECT_LT(dq, 1e-13);
  EXPECT_LT(dv, 1e-10);
  EXPECT_GT(std::abs(q[0] - sc.q[0]) + std::abs(q[n] - sc.q[n]), 1e-3);  // the grains did move
  // The energy account sums the same terms in another order: equal to round-off.
  EXPECT_NEAR(sorted.account().dissipated_grain_grain, plain.account().dissipated_grain_grain,
              1e-9 * plain.account().dissipated_grain_grain);
}

TEST(SpatialOrder, InternalConstantsFollowTheGrainsAndOriginalOrderUndoesThePermutation) {
  const Scene sc = shuffled_layer(3, 10, 12);
  Sim sim(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v);
  sim.set_sort_every(1);
  sim.rebuild_neighbors();  // the first rebuild sorts
  const std::size_t n = sc.geometry.grain_count();
  const auto& ids = sim.original_ids();
  ASSERT_EQ(ids.size(), n);
  EXPECT_FALSE(is_identity(ids));
  std::vector<std::uint32_t> seen(ids);
  std::sort(seen.begin(), seen.end());
  for (std::size_t k = 0; k < n; ++k) ASSERT_EQ(seen[k], k) << "not a permutation";
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = sim.original_id(k);
    EXPECT_EQ(sim.geometry().grains.radius[k], sc.geometry.grains.radius[i]) << "internal " << k;
    EXPECT_EQ(sim.geometry().grains.species[k], sc.geometry.grains.species[i]) << "internal " << k;
    EXPECT_EQ(sim.positions()[n + k], sc.q[n + i]);  // y is not wrapped: exactly the scene's
    EXPECT_EQ(sim.velocities()[k], sc.v[i]);
  }
  // Grain i's radius read through the original order is the scene's grain i's.
  const Coords q = sim.original_positions(), v = sim.original_velocities();
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(q[n + i], sc.q[n + i]);
    EXPECT_EQ(v[i], sc.v[i]);
    EXPECT_EQ(v[n + i], sc.v[n + i]);
  }
  EXPECT_EQ(q[2 * n + 1], sc.q[2 * n + 1]);  // the piston's entries stay last
  // Internal order is cell order: the Verlet list's own binning right after finds every
  // cell's grains consecutive and ascending.
  const auto& cells = sim.neighbors().cells();
  std::uint32_t next = 0;
  for (std::size_t c = 0; c < cells.cell_count(); ++c)
    for (const std::uint32_t g : cells.grains_in(c)) EXPECT_EQ(g, next++);
}

TEST(SpatialOrder, ResumeFromInternalStateAndOrderIsBitwise) {
  const Scene sc = shuffled_layer(5, 12, 16);
  const int before = 700, after = 800;
  Sim straight(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v);
  straight.set_sort_every(3);
  for (int k = 0; k < before + after; ++k) straight.step();

  // What run.cpp's checkpoint stores: q, v, a (captured on the last step), the list's build
  // positions, the order and the rebuilds left before the next sort, and the step.
  Sim first(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v);
  first.set_sort_every(3);
  for (int k = 0; k < before; ++k) {
    first.system().capture_acceleration(k + 1 == before);
    first.step();
  }
  ASSERT_FALSE(first.original_ids().empty());
  const Coords q = first.positions(), v = first.velocities(), a = first.system().captured_acceleration();
  const Coords q_built = first.neighbors().built_positions();
  const double X_built = first.neighbors().built_piston_x(), Y_built = first.neighbors().built_piston_y();
  const std::vector<std::uint32_t> order = first.original_ids();
  const std::int64_t countdown = first.rebuilds_until_sort(), step = first.step_count();

  Sim resumed(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v);  // constructed in original order, as a run is
  resumed.set_sort_every(3);
  resumed.restore_order(order, countdown);
  resumed.positions() = q;
  resumed.velocities() = v;
  resumed.rebuild_neighbors_at(q_built, X_built, Y_built);
  resumed.restore_acceleration(a);
  resumed.set_step(step);
  for (int k = 0; k < after; ++k) resumed.step();

  EXPECT_TRUE(same_bits(resumed.original_ids(), straight.original_ids()));
  EXPECT_TRUE(same_bits(resumed.positions(), straight.positions()));
  EXPECT_TRUE(same_bits(resumed.velocities(), straight.velocities()));
  EXPECT_TRUE(same_bits(resumed.geometry().grains.radius, straight.geometry().grains.radius));
  EXPECT_EQ(resumed.rebuilds_until_sort(), straight.rebuilds_until_sort());
  EXPECT_GT(straight.neighbors().rebuild_count(), 6u);  // sorts happened after the resume point too
}

TEST(SpatialOrder, SortedRunIsBitwiseTheSameOnTwoThreads) {
  const Scene sc = shuffled_layer(9, 16, 20);
  Sim one(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v), two(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v);
  one.set_sort_every(1);
  two.set_sort_every(1);
  two.set_threads(2);
  for (int k = 0; k < 800; ++k) {
    one.step();
    two.step();
  }
  EXPECT_TRUE(same_bits(one.original_ids(), two.original_ids()));
  EXPECT_TRUE(same_bits(one.positions(), two.positions()));
  EXPECT_TRUE(same_bits(one.velocities(), two.velocities()));
}

TEST(SpatialOrder, OdeintStepperIsNeverSortedAndBadOrdersAreRefused) {
  const Scene sc = shuffled_layer(1, 6, 10);
  dilatancy::dynamics::Simulation<Hooke, OdeintVerlet> odeint_sim(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v);
  odeint_sim.set_sort_every(1);  // its stored acceleration is private: sorting stays off
  EXPECT_EQ(odeint_sim.sort_every(), 0);
  odeint_sim.rebuild_neighbors();
  EXPECT_TRUE(odeint_sim.original_ids().empty());

  Sim sim(sc.geometry, kLaw, kDt, kSkin, sc.q, sc.v);
  sim.set_sort_every(4);
  std::vector<std::uint32_t> repeated(sc.geometry.grain_count(), 0);
  EXPECT_THROW(sim.restore_order(repeated, 0), dilatancy::core::ConfigError);
  EXPECT_THROW(sim.restore_order({0, 1}, 0), dilatancy::core::ConfigError);  // wrong length
  EXPECT_THROW(sim.restore_order({}, 4), dilatancy::core::ConfigError);      // countdown ≥ sort_every
  EXPECT_THROW(sim.set_sort_every(-1), dilatancy::core::ConfigError);
}

TEST(SpatialOrder, SceneKeyIsValidated) {
  EXPECT_EQ(dilatancy::scene::load_scene({}, {"integrator.sort_every=0"}).integrator.sort_every, 0);
  try {
    (void)dilatancy::scene::load_scene({}, {"integrator.sort_every=-3"});
    FAIL() << "integrator.sort_every = -3 was accepted";
  } catch (const dilatancy::core::ConfigError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("integrator.sort_every"), std::string::npos) << message;
    EXPECT_NE(message.find("-3"), std::string::npos) << message;
    EXPECT_NE(message.find("[0, 1000000]"), std::string::npos) << message;
  }
}

}  // namespace
