// integrator.threads (issue 5): the step on a thread team gives the same bits as on one thread.
//
// The force loop cuts the grain-pair list into one range per thread and defers the
// contributions to grains an earlier range also touches (granular_system.hpp); the neighbour
// search is cut by cells (verlet_list.cpp). Each keeps the order of its sums, so the comparison
// here is exact (bit for bit), not a tolerance: any reordering of a floating-point sum would
// show up within a few steps of a dense, sheared scene (checked: see the test's comment).
#include <gtest/gtest.h>

#include <atomic>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "dilatancy/contact/hertz.hpp"
#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/dynamics/bench.hpp"
#include "dilatancy/dynamics/granular_system.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/simulation.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/parallel/team_probe.hpp"
#include "dilatancy/parallel/thread_team.hpp"
#include "dilatancy/parallel/timed_shares.hpp"
#include "layer_fixture.hpp"

namespace {

using dilatancy::dynamics::Simulation;
using dilatancy::parallel::ThreadTeam;
using dilatancy::state::Coords;

using HalfStep = dilatancy::dynamics::HalfStepVerlet<Coords>;
using OdeintVerlet = boost::numeric::odeint::velocity_verlet<Coords>;

// ---------------------------------------------------------------------------------------------
// The team itself.

TEST(ThreadTeam, RunsEveryChunkOnceAndRethrowsAChunksException) {
  for (const std::size_t size : {std::size_t{1}, std::size_t{2}, std::size_t{3}}) {
    ThreadTeam team(size);
    EXPECT_EQ(team.size(), size);
    for (const std::size_t chunks : {std::size_t{0}, std::size_t{1}, size, 2 * size + 1, ThreadTeam::kMaxSize}) {
      for (int round = 0; round < 100; ++round) {
        std::vector<std::atomic<int>> calls(chunks);
        team.run(chunks, [&](std::size_t c) { calls[c].fetch_add(1); });
        for (const auto& c : calls) ASSERT_EQ(c.load(), 1) << size << " threads, " << chunks << " chunks";
      }
    }
    // A chunk throws; run() rethrows after every chunk has finished, and the team still works.
    std::atomic<int> finished{0};
    EXPECT_THROW(team.run(size + 1,
                          [&](std::size_t c) {
                            if (c == 1) throw std::runtime_error("chunk failed");
                            finished.fetch_add(1);
                          }),
                 std::runtime_error);
    EXPECT_EQ(finished.load(), static_cast<int>(size));
    std::atomic<int> after{0};
    team.run(size, [&](std::size_t) { after.fetch_add(1); });
    EXPECT_EQ(after.load(), static_cast<int>(size));
  }
  EXPECT_THROW(ThreadTeam(0), dilatancy::core::ConfigError);
  EXPECT_THROW(ThreadTeam(ThreadTeam::kMaxSize + 1), dilatancy::core::ConfigError);
}

// ---------------------------------------------------------------------------------------------
// The step.

// The scenes: layer_fixture.hpp's dense layer, numbered row by row and monodisperse (the
// lattice is the point, not the mixture): nearly every grain has six contacts.
using Scene = dilatancy::dynamics::testing::LayerScene;
using dilatancy::dynamics::testing::compressed_sheared_layer;

/// The state after `steps` steps on `threads` threads, and what the test needs to know about
/// the run.
struct Outcome {
  Coords q, v;
  std::vector<double> account;           // the five integrated powers
  std::vector<double> totals;            // ForceTotals of the last evaluation
  std::vector<std::uint32_t> pairs;      // the grain-pair list at the end, in order
  std::uint64_t rebuilds = 0;
  std::size_t shared = 0;                // Σ over the steps: listed pairs two members computed
};

template <class Law, class Stepper>
Outcome run(const Scene& sc, Law law, std::size_t threads, int steps, double drag, std::int64_t sort_every = 0) {
  Simulation<Law, Stepper> sim(sc.geometry, law, 1e-4, 0.1, sc.q, sc.v);
  sim.set_threads(threads);
  sim.set_sort_every(sort_every);
  EXPECT_EQ(sim.threads(), threads);
  if (drag != 0.0) sim.set_drag(drag);
  Outcome o;
  for (int k = 0; k < steps; ++k) {
    sim.step();
    o.shared += sim.system().last_shared_pairs();
  }
  o.q = sim.positions();
  o.v = sim.velocities();
  const auto& a = sim.account();
  o.account = {a.work_drive, a.work_load, a.dissipated_grain_grain, a.dissipated_grain_wall, a.dissipated_drag};
  const auto& t = sim.system().last_totals();
  o.totals = {t.piston_force_x, t.piston_force_y, t.dissipation_grain_grain, t.dissipation_grain_wall,
              t.drag_power, t.power_drive, t.power_load};
  const auto& gg = sim.neighbors().grain_pairs();
  o.pairs = gg.first;
  o.pairs.insert(o.pairs.end(), gg.second.begin(), gg.second.end());
  o.rebuilds = sim.neighbors().rebuild_count();
  return o;
}

/// Bit for bit: memcmp, so that even −0.0 against +0.0 or two NaN payloads would differ.
template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

template <class Law, class Stepper>
void expect_thread_count_independent(const Law& law, double drag) {
  // N = 300 (20 rows of 15), velocity components up to 2, skin 0.1, 1000 steps. Measured
  // (Hooke, half-step / Hertz, odeint with drag): 28 / 9 list builds (each a new cut of the
  // list), ~800 listed grain pairs, per step 31 / 32 pairs computed by two members on 2 threads
  // and 63 / 64 on 3. Giving a member the pairs it shares after its own ones, or counting a
  // shared pair's damping in both members, is caught by the comparisons below.
  const Scene sc = compressed_sheared_layer(11, 20, 15, {.v_max = 2.0});
  const int steps = 1000;
  const Outcome one = run<Law, Stepper>(sc, law, 1, steps, drag);
  EXPECT_GE(one.rebuilds, 5u);
  EXPECT_GT(one.account[2], 0.0);  // grain-grain contacts were damped
  EXPECT_GT(one.account[3], 0.0);  // and grain-wall ones
  EXPECT_NE(one.account[0], 0.0);  // the grains pushed the sheared piston
  EXPECT_EQ(one.shared, 0u);
  for (const std::size_t threads : {2u, 3u}) {
    const Outcome many = run<Law, Stepper>(sc, law, threads, steps, drag);
    EXPECT_GT(many.shared, 0u) << threads << " threads: no pair was shared by two members";
    EXPECT_TRUE(same_bits(one.q, many.q)) << threads << " threads: positions differ";
    EXPECT_TRUE(same_bits(one.v, many.v)) << threads << " threads: velocities differ";
    EXPECT_TRUE(same_bits(one.account, many.account)) << threads << " threads: energy account differs";
    EXPECT_TRUE(same_bits(one.totals, many.totals)) << threads << " threads: force totals differ";
    EXPECT_TRUE(same_bits(one.pairs, many.pairs)) << threads << " threads: neighbour list differs";
    EXPECT_EQ(one.rebuilds, many.rebuilds);
  }
}

// bench --team measures hand-offs between threads: one thread has none to measure, and a pass
// needs a grain a member. (What it measures is machine-dependent; only its refusals are tested.)
TEST(TeamProbe, RefusesOneThreadAndFewerGrainsThanThreads) {
  const auto refusal = [](std::size_t threads, std::size_t grains) {
    try {
      (void)dilatancy::parallel::probe_team(threads, grains);
    } catch (const dilatancy::core::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal(1, 4000), "bench --team: 1 threads: expected 2 to 64");
  EXPECT_EQ(refusal(65, 4000), "bench --team: 65 threads: expected 2 to 64");
  EXPECT_EQ(refusal(3, 2), "bench --team: a pass over 2 grains: expected 3 to 100000000");
}

// bench --team's spell probe: what it reports is consistent, whatever the host's speed.
TEST(TeamProbe, CoreSpeedsAreOrderedSharesOfTheirSlicesAndBins) {
  dilatancy::parallel::TeamProbe p;
  dilatancy::parallel::probe_core_speeds(p, 2, 0.05);
  ASSERT_EQ(p.cores.size(), 2u);
  EXPECT_EQ(p.spell_probe_seconds, 0.05);
  for (const auto& c : p.cores) {
    EXPECT_GT(c.p10_us, 0.0);
    EXPECT_LE(c.p10_us, c.p50_us);
    EXPECT_LE(c.p50_us, c.p90_us);
    EXPECT_GE(c.slow_share, 0.0);
    EXPECT_LE(c.slow_share, 0.9);  // slow means slower than the 10th percentile, so 90 % at most
  }
  EXPECT_GE(p.bins_all_fast, 0.0);
  EXPECT_GE(p.bins_mixed, 0.0);
  EXPECT_LE(p.bins_all_fast + p.bins_mixed, 1.0);
  EXPECT_THROW(dilatancy::parallel::probe_core_speeds(p, 0, 0.05), dilatancy::core::ConfigError);
  EXPECT_THROW(dilatancy::parallel::probe_core_speeds(p, 2, 0.0), dilatancy::core::ConfigError);
}

// bench --threads 1,2: the ratio of the median rates, and the median of the rounds' own ratios,
// which differ when the host's speed changes between rounds (exact arithmetic on these values).
TEST(BenchSpeedups, RatioOfMediansAndMedianOfTheRoundsRatios) {
  std::vector<dilatancy::dynamics::BenchResult> results;
  const auto add = [&](int threads, std::int64_t round, double rate) {
    dilatancy::dynamics::BenchResult r;
    r.name = "case";
    r.threads = threads;
    r.round = round;
    r.steps_per_second = rate;
    results.push_back(r);
  };
  // One thread at 100, 200, 400 (a slow, a middle and a fast spell), two at 150, 320, 600.
  add(1, 0, 100.0), add(2, 0, 150.0);
  add(1, 1, 200.0), add(2, 1, 320.0);
  add(1, 2, 400.0), add(2, 2, 600.0);
  const auto speedups = dilatancy::dynamics::bench_speedups(results);
  ASSERT_EQ(speedups.size(), 2u);
  EXPECT_EQ(speedups[0].threads, 1);
  EXPECT_EQ(speedups[0].ratio, 1.0);
  EXPECT_EQ(speedups[0].median_round_ratio, 1.0);
  EXPECT_EQ(speedups[1].threads, 2);
  EXPECT_EQ(speedups[1].median_steps_per_second, 320.0);
  EXPECT_EQ(speedups[1].ratio, 1.6);                     // 320 / 200
  EXPECT_EQ(speedups[1].round_ratios, (std::vector<double>{1.5, 1.6, 1.5}));
  EXPECT_EQ(speedups[1].median_round_ratio, 1.5);        // of 1.5, 1.6, 1.5
}

// ---------------------------------------------------------------------------------------------
// The force cut following the members' measured times (timed_shares.hpp).

using dilatancy::parallel::MemberTiming;

// A team whose members' cores run at different speeds: member t takes cost[t] seconds per unit
// of work. Each list life times kTimedEvaluations evaluations of the cut's shares; the next cut
// follows them.
std::vector<MemberTiming> timed(const std::vector<double>& shares, const std::vector<double>& cost) {
  std::vector<MemberTiming> m(shares.size());
  for (std::size_t t = 0; t < shares.size(); ++t) {
    const double work = 1000.0 * shares[t];
    m[t] = {work, dilatancy::parallel::kTimedEvaluations * work * cost[t], dilatancy::parallel::kTimedEvaluations};
  }
  return m;
}

TEST(TimedShares, ACutOnCoresOfDifferentSpeedsConvergesToEqualTimes) {
  // Two cores, the second 1.75x slower (the host's two modes, docs/performance.md "Session
  // 12"), and three cores of speeds 1, 1.3, 0.8, from equal shares. Equal times need
  // s_t proportional to 1 / cost_t; each cut goes half way, so the error halves each time and
  // 60 cuts bring it to round-off (2^-60): 1e-12 is far above that and far below any real
  // imbalance.
  for (const std::vector<double>& cost : {std::vector<double>{1.0, 1.75}, std::vector<double>{1.0, 1.3, 0.8}}) {
    std::vector<double> shares(cost.size(), 1.0 / static_cast<double>(cost.size()));
    for (int cut = 0; cut < 60; ++cut) ASSERT_TRUE(dilatancy::parallel::follow_timings(shares, timed(shares, cost)));
    double sum = 0.0;
    for (const double s : shares) sum += s;
    EXPECT_NEAR(sum, 1.0, 1e-15);
    for (std::size_t t = 1; t < cost.size(); ++t)
      EXPECT_NEAR(shares[t] * cost[t], shares[0] * cost[0], 1e-12) << "member " << t << " of " << cost.size();
  }
  // The first cut goes half way from the old share to the one that equalises the times.
  std::vector<double> shares{0.5, 0.5};
  ASSERT_TRUE(dilatancy::parallel::follow_timings(shares, timed(shares, {1.0, 1.75})));
  const double target = 1.75 / 2.75;  // member 0's share at equal times
  EXPECT_NEAR(shares[0], 0.5 * 0.5 + 0.5 * target, 1e-15);
  EXPECT_NEAR(shares[1], 1.0 - shares[0], 1e-15);
}

TEST(TimedShares, EqualTimesKeepTheSharesAndASlowCoreKeepsItsFloor) {
  std::vector<double> shares{0.6, 0.4};
  // Member 0's core 1.5x faster: under (0.6, 0.4) both took the same time, nothing to follow.
  ASSERT_TRUE(dilatancy::parallel::follow_timings(shares, timed(shares, {1.0, 1.5})));
  EXPECT_NEAR(shares[0], 0.6, 1e-15);
  // A member 1000x slower (descheduled through its whole list life) is not left without work:
  // its share stays above kShareFloor of an equal share (0.125 before the shares are scaled back
  // to a sum of 1, so about 0.117 at the fixed point).
  shares = {0.5, 0.5};
  for (int cut = 0; cut < 60; ++cut) ASSERT_TRUE(dilatancy::parallel::follow_timings(shares, timed(shares, {1.0, 1000.0})));
  EXPECT_GT(shares[1], 0.9 * dilatancy::parallel::kShareFloor / 2.0);
  EXPECT_LT(shares[1], dilatancy::parallel::kShareFloor / 2.0);
  EXPECT_NEAR(shares[0] + shares[1], 1.0, 1e-15);
}

TEST(TimedShares, ACutTimedTooBrieflyOrWithoutWorkIsNotFollowed) {
  const std::vector<double> before{0.7, 0.3};
  std::vector<double> shares = before;
  auto members = timed(shares, {1.0, 3.0});
  members[1].evaluations = dilatancy::parallel::kTimedEvaluations - 1;
  EXPECT_FALSE(dilatancy::parallel::follow_timings(shares, members));
  members = timed(shares, {1.0, 3.0});
  members[0].busy_seconds = 0.0;
  EXPECT_FALSE(dilatancy::parallel::follow_timings(shares, members));
  members = timed(shares, {1.0, 3.0});
  members[1].modeled_work = 0.0;
  EXPECT_FALSE(dilatancy::parallel::follow_timings(shares, members));
  members = timed(shares, {1.0, 3.0});
  members[1].busy_seconds = std::nan("");
  EXPECT_FALSE(dilatancy::parallel::follow_timings(shares, members));
  members.pop_back();
  EXPECT_FALSE(dilatancy::parallel::follow_timings(shares, members));
  EXPECT_EQ(shares, before);
}

TEST(Threads, ShearedDenseSceneIsBitwiseTheSameOnOneTwoAndThreeThreads) {
  expect_thread_count_independent<dilatancy::contact::Hooke, HalfStep>(dilatancy::contact::Hooke{2e5, 10.0}, 0.0);
}

TEST(Threads, HalfStepWithDragIsBitwiseTheSame) {
  // On a team the closing kick runs in each member's force chunk (evaluate_then) and writes v
  // before the evaluation sums the drag's power over the half-step velocities: with drag those
  // have a buffer of their own (evaluate_in_place, which writes them over v, refuses drag), and
  // the sum must read them, not the kicked v.
  expect_thread_count_independent<dilatancy::contact::Hooke, HalfStep>(dilatancy::contact::Hooke{2e5, 10.0}, 0.5);
}

TEST(Threads, OneThreadKickDriftByRangesInTheEvaluationIsTheWholeStatePass) {
  // On one thread GranularSystem::evaluate_drifted makes the kick-drift range by range (1024
  // grains) and each range's pair positions right after it. Against a system seen only through
  // its call operator, which takes the stepper's pass over the whole state and the evaluation's
  // own copy of the positions: the same bits. 1200 grains, so the last range is a partial one;
  // leaving out its pair positions, or a range's drift, makes this fail.
  const Scene sc = compressed_sheared_layer(23, 40, 30, {.v_max = 2.0});
  const std::size_t n = sc.geometry.grain_count();
  ASSERT_EQ(n, 1200u);
  using dilatancy::contact::Hooke;
  dilatancy::neighbor::VerletList lists(0.1);
  const bool piston = sc.geometry.has_piston();
  lists.rebuild(sc.q, sc.geometry.grains, sc.geometry.box, sc.geometry.bottom, sc.geometry.top,
                piston ? sc.q[sc.geometry.piston_x_index()] : 0.0, piston ? sc.q[sc.geometry.piston_y_index()] : 0.0);
  const dilatancy::dynamics::GranularSystem<Hooke> system(sc.geometry, Hooke{2e5, 10.0}, lists);
  const auto plain = [&system](const Coords& q, const Coords& v, Coords& a, double t) { system(q, v, a, t); };
  HalfStep by_ranges, whole;
  by_ranges.set_team(nullptr, n);  // the [x | y | piston] layout, as Simulation gives it
  whole.set_team(nullptr, n);
  Coords q1 = sc.q, v1 = sc.v, q2 = sc.q, v2 = sc.v;
  for (int k = 0; k < 40; ++k) {  // 40 steps move no grain by the skin: the lists stay valid
    by_ranges.do_step(std::ref(system), std::make_pair(std::ref(q1), std::ref(v1)), k * 1e-4, 1e-4);
    whole.do_step(plain, std::make_pair(std::ref(q2), std::ref(v2)), k * 1e-4, 1e-4);
  }
  EXPECT_TRUE(same_bits(q1, q2)) << "positions differ";
  EXPECT_TRUE(same_bits(v1, v2)) << "velocities differ";
  EXPECT_TRUE(same_bits(by_ranges.acceleration(), whole.acceleration())) << "accelerations differ";
  EXPECT_FALSE(same_bits(q1, sc.q));  // the grains moved
  EXPECT_FALSE(lists.is_stale(q1, piston ? q1[sc.geometry.piston_x_index()] : 0.0,
                              piston ? q1[sc.geometry.piston_y_index()] : 0.0));
}

TEST(Threads, HertzWithTheOdeintStepperAndDragIsBitwiseTheSame) {
  // odeint's velocity_verlet keeps its own (serial) algebra: only forces and lists are cut.
  // The drag (preparation) adds its power in a serial sum after the cut loops.
  expect_thread_count_independent<dilatancy::contact::Hertz, OdeintVerlet>(dilatancy::contact::Hertz{2e5, 10.0},
                                                                           0.5);
}

TEST(Threads, WideLayerWithManyForceBlocksIsBitwiseTheSame) {
  // 2400 grains (24 rows of 100), ~7000 listed grain pairs: the force loop's blocks of 256
  // pairs (granular_system.hpp) and the team's range bounds fall at many places, never on
  // each other by design. 300 steps: a few list builds (each a new cut). Also in cell order
  // (sort_every = 10, the scene default), where each member's grains are a slab of the layer.
  const Scene sc = compressed_sheared_layer(23, 24, 100, {.v_max = 2.0});
  const dilatancy::contact::Hooke law{2e5, 10.0};
  for (const std::int64_t sort_every : {0, 10}) {
    const Outcome one = run<dilatancy::contact::Hooke, HalfStep>(sc, law, 1, 300, 0.0, sort_every);
    EXPECT_GE(one.rebuilds, 2u);
    EXPECT_GT(one.pairs.size() / 2, 6000u);
    for (const std::size_t threads : {2u, 3u}) {
      const Outcome many = run<dilatancy::contact::Hooke, HalfStep>(sc, law, threads, 300, 0.0, sort_every);
      const std::string what = std::to_string(threads) + " threads, sort_every " + std::to_string(sort_every);
      EXPECT_GT(many.shared, 0u) << what;
      EXPECT_TRUE(same_bits(one.q, many.q)) << what << ": positions differ";
      EXPECT_TRUE(same_bits(one.v, many.v)) << what << ": velocities differ";
      EXPECT_TRUE(same_bits(one.account, many.account)) << what << ": energy account differs";
      EXPECT_TRUE(same_bits(one.pairs, many.pairs)) << what << ": neighbour list differs";
    }
  }
}

TEST(Threads, FewerGrainBlocksThanThreadsIsBitwiseTheSame) {
  // 40 grains (4 rows of 10): one block of 64 grains, so the second and third members own
  // nothing (their cut is [n, n)). They must leave the first member's sums alone: an empty
  // member once zeroed the dissipation block it does not own.
  const Scene sc = compressed_sheared_layer(5, 4, 10, {.v_max = 2.0});
  const dilatancy::contact::Hooke law{2e5, 10.0};
  const Outcome one = run<dilatancy::contact::Hooke, HalfStep>(sc, law, 1, 300, 0.0);
  EXPECT_GT(one.account[2], 0.0);
  for (const std::size_t threads : {2u, 3u}) {
    const Outcome many = run<dilatancy::contact::Hooke, HalfStep>(sc, law, threads, 300, 0.0);
    EXPECT_EQ(many.shared, 0u) << threads << " threads: one member holds every grain";
    EXPECT_TRUE(same_bits(one.q, many.q)) << threads << " threads: positions differ";
    EXPECT_TRUE(same_bits(one.v, many.v)) << threads << " threads: velocities differ";
    EXPECT_TRUE(same_bits(one.account, many.account)) << threads << " threads: energy account differs";
    EXPECT_TRUE(same_bits(one.totals, many.totals)) << threads << " threads: force totals differ";
  }
}

TEST(Threads, AMemberWhosePairsReachPastTheNextBlockMakesThoseGrainsFirst) {
  // 200 grains (2 rows of 100), 3 threads: blocks of 64 grains are shorter than a row, so the first
  // member's pairs reach past the second member's block into the third's. In the force run every
  // grain (by groups of 8) is drifted in the chunk of the lowest member that reads it, before that
  // member's mark (granular_system.hpp, Split::drifter): here the first member makes grains of the
  // third member's block, which must wait for it. Drifting them where they are owned, or after the
  // mark, gives other bits (or a race that ThreadSanitizer reports).
  const Scene sc = compressed_sheared_layer(7, 2, 100, {.v_max = 2.0});
  const dilatancy::contact::Hooke law{2e5, 10.0};
  const Outcome one = run<dilatancy::contact::Hooke, HalfStep>(sc, law, 1, 300, 0.0);
  EXPECT_GT(one.account[2], 0.0);
  Simulation<dilatancy::contact::Hooke, HalfStep> sim(sc.geometry, law, 1e-4, 0.1, sc.q, sc.v);
  sim.set_threads(3);
  sim.set_sort_every(0);
  int reached = 0;  // steps where a member made grains past its neighbour's block
  for (int k = 0; k < 300; ++k) {
    sim.step();
    const auto& cut = sim.system().grain_cut();
    const auto& drifter = sim.system().grain_drifters();
    ASSERT_EQ(drifter.size(), cut.back());
    bool past = false;
    for (std::size_t i = 0, owner = 0; i < drifter.size(); ++i) {
      while (cut[owner + 1] <= i) ++owner;
      EXPECT_LE(drifter[i], owner) << "grain " << i << " is made above its owner";
      past = past || static_cast<std::size_t>(drifter[i]) + 1 < owner;
    }
    reached += past ? 1 : 0;
  }
  EXPECT_GT(reached, 0) << "the cut never let a member's pairs reach past the next block";
  EXPECT_TRUE(same_bits(one.q, sim.positions())) << "positions differ";
  EXPECT_TRUE(same_bits(one.v, sim.velocities())) << "velocities differ";
}

TEST(Threads, StalenessCheckCutIntoBlocksAnswersAsOnOneThread) {
  // The check's first pass runs per index block on a team (verlet_list.cpp) and ORs the
  // answers. One grain moved just past or just short of the limit (0.49 skin: skin/2 less the
  // look-ahead margin, the piston where it was built), or made NaN, at the edges of the blocks
  // of 2 and 3 threads: the answer must be one thread's. 195 grains, so that the cuts (97;
  // 65, 130) fall inside the SSE2 loop's pairs of grains and the blocks have scalar tails.
  const Scene sc = compressed_sheared_layer(3, 15, 13, {.v_max = 0.0});
  const std::size_t n = sc.geometry.grain_count();
  ASSERT_EQ(n, 195u);
  constexpr double skin = 0.1;
  const double X = sc.q[2 * n], Y = sc.q[2 * n + 1];
  const Coords still(sc.q.size(), 0.0);
  for (const std::size_t threads : {2u, 3u}) {
    ThreadTeam team(threads);
    dilatancy::neighbor::VerletList alone(skin), on_team(skin);
    on_team.set_team(&team);
    for (auto* list : {&alone, &on_team})
      list->rebuild(sc.q, sc.geometry.grains, sc.geometry.box, sc.geometry.bottom, sc.geometry.top, X, Y);
    for (const std::size_t k : {std::size_t{0}, std::size_t{64}, std::size_t{65}, std::size_t{96},
                                std::size_t{97}, std::size_t{98}, std::size_t{129}, std::size_t{130},
                                n - 2, n - 1}) {
      for (const std::size_t component : {k, n + k}) {
        for (const double moved : {0.4899 * skin, 0.4901 * skin, std::nan("")}) {
          Coords q = sc.q;
          q[component] += moved;
          const bool expected = alone.is_stale_for_next_step(q, still, 1e-4, X, Y);
          EXPECT_EQ(expected, !(moved <= 0.49 * skin)) << "grain " << k << ", moved " << moved;
          EXPECT_EQ(on_team.is_stale_for_next_step(q, still, 1e-4, X, Y), expected)
              << threads << " threads, grain " << k << ", moved " << moved;
          // The first pass made ahead (Simulation on a team, in the closing kick) over any cut
          // of the grains, merged: the same answer. Likewise with the grain moving by v dt.
          Coords v(sc.q.size(), 0.0);
          v[component] = moved / 1e-4;
          const bool expected_v = alone.is_stale_for_next_step(sc.q, v, 1e-4, X, Y);
          for (const std::size_t cut : {std::size_t{0}, std::size_t{1}, k, k + 1, n / 3 + 1}) {
            auto ahead = alone.plain_lookahead(q, still, 1e-4, 0, cut);
            ahead.merge(alone.plain_lookahead(q, still, 1e-4, cut, n));
            EXPECT_EQ(alone.is_stale_for_next_step(q, still, 1e-4, X, Y, &ahead), expected)
                << "made ahead, cut at " << cut << ", grain " << k << ", moved " << moved;
            auto ahead_v = alone.plain_lookahead(sc.q, v, 1e-4, 0, cut);
            ahead_v.merge(alone.plain_lookahead(sc.q, v, 1e-4, cut, n));
            EXPECT_EQ(alone.is_stale_for_next_step(sc.q, v, 1e-4, X, Y, &ahead_v), expected_v)
                << "made ahead with v, cut at " << cut << ", grain " << k << ", moved " << moved;
          }
        }
      }
    }
  }
}

TEST(Threads, AGrainMovedBetweenStepsIsSeenByTheNextCheck) {
  // On a team the next step's check is made ahead, in the closing kick; a grain moved through
  // positions() after the step must still make the list rebuild, as on one thread.
  const Scene sc = compressed_sheared_layer(5, 16, 12, {.v_max = 2.0});
  const dilatancy::contact::Hooke law{2e5, 10.0};
  const auto moved_run = [&](std::size_t threads) {
    Simulation<dilatancy::contact::Hooke, HalfStep> sim(sc.geometry, law, 1e-4, 0.1, sc.q, sc.v);
    sim.set_threads(threads);
    for (int k = 0; k < 60; ++k) sim.step();
    const auto rebuilds = sim.neighbors().rebuild_count();
    sim.positions()[7] += 0.08;  // past skin/2 (0.05): the lists no longer hold
    sim.step();
    EXPECT_EQ(sim.neighbors().rebuild_count(), rebuilds + 1) << threads << " threads";
    for (int k = 0; k < 40; ++k) sim.step();
    return std::make_pair(sim.positions(), sim.velocities());
  };
  const auto one = moved_run(1);
  for (const std::size_t threads : {2u, 3u}) {
    const auto many = moved_run(threads);
    EXPECT_TRUE(same_bits(one.first, many.first)) << threads << " threads: positions differ";
    EXPECT_TRUE(same_bits(one.second, many.second)) << threads << " threads: velocities differ";
  }
}

TEST(Threads, SwitchingTheCountMidRunChangesNothing) {
  // The bench times chunks of one trajectory at alternating counts: that must be one run.
  const Scene sc = compressed_sheared_layer(5, 16, 12, {.v_max = 2.0});
  const dilatancy::contact::Hooke law{2e5, 10.0};
  const Outcome one = run<dilatancy::contact::Hooke, HalfStep>(sc, law, 1, 400, 0.0);
  Simulation<dilatancy::contact::Hooke, HalfStep> sim(sc.geometry, law, 1e-4, 0.1, sc.q, sc.v);
  for (int k = 0; k < 400; ++k) {
    if (k % 50 == 0) sim.set_threads(k % 100 == 0 ? 2 : 1);
    sim.step();
  }
  EXPECT_TRUE(same_bits(one.q, sim.positions()));
  EXPECT_TRUE(same_bits(one.v, sim.velocities()));
  EXPECT_THROW(sim.set_threads(0), dilatancy::core::ConfigError);
}

}  // namespace
