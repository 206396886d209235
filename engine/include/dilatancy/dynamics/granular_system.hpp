#pragma once
/// The equations of motion of SPEC §1 as an odeint second-order system sys(q, v, a, t):
///   m r̈_i = Σ_j F_ij + Σ_w F_iw − m g ŷ − η m v_i        (η: global drag, preparation only)
///   M Ÿ   = Σ_(i, w∈top) F_wi·ŷ − P Lx − M g − η M Ẏ,     Ẋ = U (prescribed)
/// with the contact law as a template parameter (STYLE P2: a Hooke run has no Hertz code).
///
/// The system is const for the stepper (STYLE P4). Beside the accelerations it records, for
/// the evaluation just made, the totals the energy balance integrates (contact force on the
/// piston, dissipated power): the velocity-Verlet steppers evaluate it exactly once per step,
/// so these are per-step numbers. It can also copy its output acceleration (the stepper's
/// stored state) for a checkpoint.
///
/// Order of the sums: a_i starts at 0 and receives its grain pairs in list order, then its
/// bottom-wall pairs, then its piston pairs; each total of ForceTotals is summed in the same
/// order. On a ThreadTeam of T threads (integrator.threads) that order is kept exactly, so the
/// results are bitwise those of one thread (docs/performance.md, "Two threads"):
///   - the grain-pair list is cut into T contiguous ranges; the owner of grain g is the first
///     range that lists g (computed once per list rebuild);
///   - range r (one chunk of one team run, on whichever thread takes it) zeroes and then adds
///     its contributions directly into a_g for the grains it owns (no earlier range touches g;
///     a later one only defers), and appends the others, (g, ±F·n), to its deferred list, and
///     its pairs' dissipation terms, in order, to a list of terms; the last range then does
///     the wall pairs the same way, all deferred (they come after every grain pair);
///   - range r ≥ 1 then waits for range r − 1 to be complete, adds its deferred list to a and
///     subtracts its terms, in order, from the sum through range r − 1; the last range adds
///     the wall list last. These are the same additions, in the same order, as one loop over
///     the lists; range 0's own sum and writes are the one loop's first part;
///   - the last, element-wise loop (mass, gravity, drag) is cut by grains.
/// The cut only decides who does what, never the order of an addition: any cut gives the same
/// bits (the ranges are sized to balance the work, threads_test.cpp compares 1, 2 and 3).
/// This needs the compiler not to contract a·b + c into an FMA in one path and not in the
/// other; the build passes -ffp-contract=off.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dilatancy/contact/contact.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/parallel/thread_team.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::dynamics {

/// What one force evaluation adds up besides the accelerations.
struct ForceTotals {
  double piston_force_x = 0.0;           // Σ contact forces of the grains on the piston, x [m g]
  double piston_force_y = 0.0;           // … y
  double dissipation_grain_grain = 0.0;  // Σ −damping·v_n over grain pairs [m g σ1/τ]
  double dissipation_grain_wall = 0.0;   // … over grain–wall-disk pairs (bottom and piston)
  double drag_power = 0.0;               // Σ η m v² (preparation drag), dissipated
  double power_drive = 0.0;              // −U·piston_force_x: what keeps Ẋ = U [m g σ1/τ]
  double power_load = 0.0;               // −P Lx Ẏ: the load's work on the piston
};

template <contact::NormalLaw Law>
class GranularSystem {
 public:
  GranularSystem(const SceneGeometry& geometry, Law law, const neighbor::VerletList& neighbors,
                 double drag = 0.0)
      : geometry_(geometry), law_(law), neighbors_(neighbors), drag_(drag) {}

  void operator()(const state::Coords& q, const state::Coords& v, state::Coords& a,
                  double /*t*/) const {
    const SceneGeometry& s = geometry_;
    const std::size_t n = s.grain_count();
    const Views g{state::components(q, n), state::components(v, n), state::components(a, n),
                  s.grains.radius.data()};
    const double inverse_mass = 1.0 / s.grains.mass;
    const auto finish = [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        g.acc.x[i] = g.acc.x[i] * inverse_mass - drag_ * g.w.x[i];
        g.acc.y[i] = g.acc.y[i] * inverse_mass - s.g - drag_ * g.w.y[i];
      }
    };
    ForceTotals totals;
    if (team_ == nullptr || team_->size() == 1) {
      for (std::size_t i = 0; i < n; ++i) g.acc.x[i] = g.acc.y[i] = 0.0;
      DirectSink direct{g.acc};
      totals.dissipation_grain_grain = for_each_grain_contact(g, 0, neighbors_.grain_pairs().size(), direct);
      DirectWallSink walls{g.acc};
      for_each_wall_contact(q, v, g, walls, totals);
      add_piston_entries(v, a, totals);
      finish(0, n);
      last_deferred_ = 0;
    } else {
      add_contacts_on_team(q, v, g, totals);
      add_piston_entries(v, a, totals);
      const std::size_t chunks = team_->size();
      team_->run(chunks, [&](std::size_t chunk) noexcept {
        const auto [begin, end] = parallel::ThreadTeam::chunk(n, chunk, chunks);
        finish(begin, end);
      });
    }
    if (drag_ != 0.0) {
      double v2 = 0.0;
      for (std::size_t i = 0; i < n; ++i) v2 += g.w.x[i] * g.w.x[i] + g.w.y[i] * g.w.y[i];
      totals.drag_power += drag_ * s.grains.mass * v2;
    }
    last_ = totals;
    if (capture_acceleration_) captured_ = a;
  }

  /// Evaluate on this team from now on (nullptr or a team of 1: on the calling thread). The
  /// team must outlive the evaluations; the results do not depend on it, bit for bit.
  void set_team(parallel::ThreadTeam* team) noexcept {
    team_ = team;
    split_.ranges = 0;  // recomputed at the next evaluation
  }
  /// Contributions the last evaluation deferred across ranges, walls included (0 on one
  /// thread): for tests that must know the deferred path was taken.
  [[nodiscard]] std::size_t last_deferred_contributions() const noexcept { return last_deferred_; }

  /// Totals of the last evaluation.
  [[nodiscard]] const ForceTotals& last_totals() const noexcept { return last_; }
  /// When on, each evaluation copies its output (for the checkpoint after the next step).
  void capture_acceleration(bool on) const noexcept { capture_acceleration_ = on; }
  [[nodiscard]] const state::Coords& captured_acceleration() const noexcept { return captured_; }
  [[nodiscard]] const Law& law() const noexcept { return law_; }
  [[nodiscard]] double drag() const noexcept { return drag_; }
  void set_drag(double drag) noexcept { drag_ = drag; }

 private:
  /// The grain blocks of one evaluation.
  struct Views {
    state::Components<const double> p, w;  // positions, velocities
    state::Components<double> acc;         // output
    const double* radius;
  };

  /// For every touching pair k in [begin, end) of the grain list, in list order, calls
  /// sink(i, j, fx, fy, damping_power): F·n is the force on i (−F·n on j), damping_power =
  /// damping·v_n. Returns −Σ damping_power, summed in that order.
  template <class Sink>
  double for_each_grain_contact(const Views& g, std::size_t begin, std::size_t end, Sink& sink) const {
    const SceneGeometry& s = geometry_;
    const auto& gg = neighbors_.grain_pairs();
    const double* radius = g.radius;
    double dissipation = 0.0;
    for (std::size_t k = begin; k < end; ++k) {
      const std::uint32_t i = gg.first[k], j = gg.second[k];
      const double dx = s.box.dx(g.p.x[i], g.p.x[j]), dy = g.p.y[i] - g.p.y[j];
      const double reach = radius[i] + radius[j];
      const double r2 = dx * dx + dy * dy;
      if (r2 >= reach * reach) continue;
      const double r = std::sqrt(r2);
      const double nx = dx / r, ny = dy / r;
      const double v_n = (g.w.x[i] - g.w.x[j]) * nx + (g.w.y[i] - g.w.y[j]) * ny;
      const contact::NormalForce f = law_.force({reach - r, v_n, radius[i] * radius[j] / reach});
      const double F = f.elastic + f.damping;
      const double damping_power = f.damping * v_n;
      sink(i, j, F * nx, F * ny, damping_power);
      dissipation -= damping_power;
    }
    return dissipation;
  }

  /// The bottom row, disks at (x_w, 0) at rest, then the piston row, disks at (x_w + X, Y)
  /// moving with (U, Ẏ): calls sink(i, fx, fy) with the force on grain i, in list order, and
  /// sums the piston's reaction and the dissipation into totals, in the same order.
  template <class Sink>
  void for_each_wall_contact(const state::Coords& q, const state::Coords& v, const Views& g, Sink& sink,
                             ForceTotals& totals) const {
    const SceneGeometry& s = geometry_;
    const double* radius = g.radius;
    const auto& p = g.p;
    const auto& w = g.w;
    const auto& bottom = neighbors_.bottom_pairs();
    for (std::size_t k = 0; k < bottom.size(); ++k) {
      const std::uint32_t i = bottom.first[k], d = bottom.second[k];
      const double dx = s.box.dx(p.x[i], s.bottom.x[d]), dy = p.y[i];
      const double R_w = s.bottom.radius[d];
      const double reach = radius[i] + R_w;
      const double r2 = dx * dx + dy * dy;
      if (r2 >= reach * reach) continue;
      const double r = std::sqrt(r2);
      const double nx = dx / r, ny = dy / r;
      const double v_n = w.x[i] * nx + w.y[i] * ny;
      const contact::NormalForce f = law_.force({reach - r, v_n, radius[i] * R_w / reach});
      const double F = f.elastic + f.damping;
      sink(i, F * nx, F * ny);
      totals.dissipation_grain_wall -= f.damping * v_n;
    }
    if (!s.has_piston()) return;
    const double X = q[s.piston_x_index()], Y = q[s.piston_y_index()];
    const double U = v[s.piston_x_index()], Y_dot = v[s.piston_y_index()];
    const auto& top = neighbors_.top_pairs();
    for (std::size_t k = 0; k < top.size(); ++k) {
      const std::uint32_t i = top.first[k], d = top.second[k];
      const double dx = s.box.dx(p.x[i], s.top.x[d] + X), dy = p.y[i] - Y;
      const double R_w = s.top.radius[d];
      const double reach = radius[i] + R_w;
      const double r2 = dx * dx + dy * dy;
      if (r2 >= reach * reach) continue;
      const double r = std::sqrt(r2);
      const double nx = dx / r, ny = dy / r;
      const double v_n = (w.x[i] - U) * nx + (w.y[i] - Y_dot) * ny;
      const contact::NormalForce f = law_.force({reach - r, v_n, radius[i] * R_w / reach});
      const double F = f.elastic + f.damping;
      const double fx = F * nx, fy = F * ny;
      sink(i, fx, fy);
      totals.piston_force_x -= fx;
      totals.piston_force_y -= fy;
      totals.dissipation_grain_wall -= f.damping * v_n;
    }
  }

  /// The piston's own entries: Ẍ = 0 (Ẋ = U prescribed), Ÿ from the totals; its powers.
  void add_piston_entries(const state::Coords& v, state::Coords& a, ForceTotals& totals) const {
    const SceneGeometry& s = geometry_;
    if (!s.has_piston()) return;
    const double U = v[s.piston_x_index()], Y_dot = v[s.piston_y_index()];
    totals.power_drive = -U * totals.piston_force_x;
    totals.power_load = -s.piston_load * Y_dot;
    a[s.piston_x_index()] = 0.0;  // Ẋ = U is prescribed
    const bool integrated_here = s.piston_free && !s.piston_external;
    a[s.piston_y_index()] = integrated_here ? (totals.piston_force_y - s.piston_load) / s.piston_mass - s.g -
                                                  drag_ * Y_dot
                                            : 0.0;
    if (integrated_here) totals.drag_power += drag_ * s.piston_mass * Y_dot * Y_dot;
  }

  /// One thread, or range 0 of a team: straight into a.
  struct DirectSink {
    state::Components<double> acc;
    void operator()(std::uint32_t i, std::uint32_t j, double fx, double fy, double /*damping_power*/) const {
      acc.x[i] += fx;
      acc.y[i] += fy;
      acc.x[j] -= fx;
      acc.y[j] -= fy;
    }
  };
  struct DirectWallSink {
    state::Components<double> acc;
    void operator()(std::uint32_t i, double fx, double fy) const {
      acc.x[i] += fx;
      acc.y[i] += fy;
    }
  };

  /// A contribution to a grain that an earlier range also touches, added later in order.
  struct Deferred {
    std::uint32_t grain;
    double fx, fy;
  };

  /// Range r ≥ 1 of a team: into a for the grains it owns, otherwise deferred; the damping
  /// terms kept in order. The buffers are sized at the split (upper bounds), so no allocation
  /// and no capacity check in the loop.
  struct RangeSink {
    state::Components<double> acc;
    const std::uint8_t* owner;
    std::uint8_t range;
    Deferred* deferred;
    double* terms;
    std::size_t n_deferred = 0, n_terms = 0;
    void operator()(std::uint32_t i, std::uint32_t j, double fx, double fy, double damping_power) {
      if (owner[i] == range) {
        acc.x[i] += fx;
        acc.y[i] += fy;
      } else {
        deferred[n_deferred++] = {i, fx, fy};
      }
      // −fx added later is the same IEEE operation as fx subtracted now.
      if (owner[j] == range) {
        acc.x[j] -= fx;
        acc.y[j] -= fy;
      } else {
        deferred[n_deferred++] = {j, -fx, -fy};
      }
      terms[n_terms++] = damping_power;
    }
  };
  /// The walls on a team: every contribution deferred (they follow all grain pairs).
  struct WallDeferSink {
    std::vector<Deferred>* out;
    void operator()(std::uint32_t i, double fx, double fy) const { out->push_back({i, fx, fy}); }
  };

  /// Per range: what it computes and leaves for the next range. Cache-line aligned, so ranges
  /// running at once on two threads do not write to one line.
  struct alignas(64) RangeScratch {
    std::vector<Deferred> deferred;
    std::vector<double> terms;
    std::vector<std::uint32_t> zeroes;  // the grains this range owns: set to 0 before it adds
    std::size_t n_deferred = 0;
    double dissipation_through = 0.0;   // −Σ damping_power over ranges 0 … r, in list order
    parallel::Signal complete;          // raised when a holds ranges 0 … r and the sum is set
  };

  /// The cut of the grain list into the team's ranges, valid for one list build.
  struct Split {
    std::size_t ranges = 0;               // 0: not computed for the current team
    std::uint64_t built = 0;              // neighbors_.rebuild_count() it was made for
    std::vector<std::size_t> bounds;      // range r is [bounds[r], bounds[r+1])
    std::vector<std::uint8_t> owner;      // per grain: first range listing it (0 if none)
    std::vector<RangeScratch> scratch;    // per range
    std::vector<Deferred> walls;          // the wall contributions, in order
    ForceTotals wall_totals;              // the sums over the wall pairs
    std::uint32_t stamp = 0;              // one per evaluation, for the signals
  };

  static constexpr std::uint8_t kUnlisted = 0xFF;

  /// Range sizes: range 0 adds directly; a later range also keeps its terms and afterwards
  /// adds its deferred list and subtracts its terms one by one (a dependent chain, about
  /// kChainCost of a pair's work per listed pair), and the last range also does the walls
  /// (about a pair's work each). The ranges are sized so that each has about the same work.
  static constexpr double kChainCost = 0.2;

  void update_split(std::size_t n) const {
    const std::size_t ranges = team_->size();
    const auto& gg = neighbors_.grain_pairs();
    if (split_.ranges == ranges && split_.built == neighbors_.rebuild_count() && split_.owner.size() == n)
      return;
    Split& sp = split_;
    sp.ranges = ranges;
    sp.built = neighbors_.rebuild_count();
    // Equal work W: range 0 takes W pairs, ranges 1 … T−2 W/(1 + c), the last (W − walls)/(1 + c).
    const double P = static_cast<double>(gg.size()), c = kChainCost;
    const double walls = static_cast<double>(neighbors_.bottom_pairs().size() + neighbors_.top_pairs().size());
    const double later = static_cast<double>(ranges - 1) / (1.0 + c);
    const double work = (P + walls / (1.0 + c)) / (1.0 + later);
    sp.bounds.assign(ranges + 1, gg.size());
    sp.bounds[0] = 0;
    double end = 0.0;
    for (std::size_t r = 0; r + 1 < ranges; ++r) {
      end += r == 0 ? work : work / (1.0 + c);
      sp.bounds[r + 1] = std::min(gg.size(), static_cast<std::size_t>(std::max(0.0, std::round(end))));
    }
    sp.owner.assign(n, kUnlisted);
    sp.scratch.resize(ranges);
    for (std::size_t r = 0; r < ranges; ++r) {
      RangeScratch& rs = sp.scratch[r];
      std::size_t deferred = 0;
      for (std::size_t k = sp.bounds[r]; k < sp.bounds[r + 1]; ++k) {
        for (const std::uint32_t grain : {gg.first[k], gg.second[k]}) {
          if (sp.owner[grain] == kUnlisted) sp.owner[grain] = static_cast<std::uint8_t>(r);
          if (sp.owner[grain] != r) ++deferred;
        }
      }
      rs.deferred.resize(deferred);
      rs.terms.resize(sp.bounds[r + 1] - sp.bounds[r]);
      rs.zeroes.clear();
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (sp.owner[i] == kUnlisted) sp.owner[i] = 0;  // in no grain pair: range 0 zeroes it
      sp.scratch[sp.owner[i]].zeroes.push_back(static_cast<std::uint32_t>(i));
    }
    sp.walls.reserve(neighbors_.bottom_pairs().size() + neighbors_.top_pairs().size());
  }

  /// Grain and wall pairs on the team (the header's scheme); sets the grain-pair dissipation
  /// and the wall sums in totals.
  void add_contacts_on_team(const state::Coords& q, const state::Coords& v, const Views& g,
                            ForceTotals& totals) const {
    update_split(geometry_.grain_count());
    Split& sp = split_;
    if (++sp.stamp == 0) sp.stamp = 1;  // 0 is a fresh signal's value
    const std::uint32_t stamp = sp.stamp;
    const std::size_t last = sp.ranges - 1;
    // noexcept: a later range waits for the earlier one's signal, so none may leave early.
    team_->run(sp.ranges, [&](std::size_t range) noexcept {
      RangeScratch& rs = sp.scratch[range];
      for (const std::uint32_t i : rs.zeroes) g.acc.x[i] = g.acc.y[i] = 0.0;
      const std::size_t begin = sp.bounds[range], end = sp.bounds[range + 1];
      if (range == 0) {
        DirectSink direct{g.acc};
        rs.dissipation_through = for_each_grain_contact(g, begin, end, direct);
        rs.n_deferred = 0;
        rs.complete.raise(stamp);
        return;
      }
      RangeSink sink{g.acc, sp.owner.data(), static_cast<std::uint8_t>(range), rs.deferred.data(),
                     rs.terms.data()};
      for_each_grain_contact(g, begin, end, sink);
      rs.n_deferred = sink.n_deferred;
      if (range == last) {
        sp.walls.clear();
        sp.wall_totals = ForceTotals{};
        WallDeferSink walls{&sp.walls};
        for_each_wall_contact(q, v, g, walls, sp.wall_totals);
      }
      const RangeScratch& before = sp.scratch[range - 1];
      before.complete.await(stamp);
      for (std::size_t k = 0; k < sink.n_deferred; ++k) {
        const Deferred& d = rs.deferred[k];
        g.acc.x[d.grain] += d.fx;
        g.acc.y[d.grain] += d.fy;
      }
      double dissipation = before.dissipation_through;
      for (std::size_t k = 0; k < sink.n_terms; ++k) dissipation -= rs.terms[k];
      rs.dissipation_through = dissipation;
      if (range == last) {
        for (const Deferred& d : sp.walls) {
          g.acc.x[d.grain] += d.fx;
          g.acc.y[d.grain] += d.fy;
        }
      }
      rs.complete.raise(stamp);
    });
    totals.dissipation_grain_grain = sp.scratch[last].dissipation_through;
    totals.piston_force_x = sp.wall_totals.piston_force_x;
    totals.piston_force_y = sp.wall_totals.piston_force_y;
    totals.dissipation_grain_wall = sp.wall_totals.dissipation_grain_wall;
    std::size_t deferred = sp.walls.size();
    for (std::size_t r = 1; r < sp.ranges; ++r) deferred += sp.scratch[r].n_deferred;
    last_deferred_ = deferred;
  }

  const SceneGeometry& geometry_;
  Law law_;
  const neighbor::VerletList& neighbors_;
  double drag_;                               // η [1/τ]
  parallel::ThreadTeam* team_ = nullptr;      // not owned; nullptr: one thread
  mutable Split split_;
  mutable std::size_t last_deferred_ = 0;
  mutable ForceTotals last_;
  mutable bool capture_acceleration_ = false;
  mutable state::Coords captured_;
};

}  // namespace dilatancy::dynamics
