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
///   - each range is one chunk of one team run, on whichever thread takes it. Range 0 zeroes
///     the grains it owns in a and adds its pairs there directly, as one thread would; then it
///     computes the wall pairs into a list (they come after every grain pair). A later range r
///     zeroes the grains it owns and sums their contributions straight into a (no other
///     range touches them), appends the others, (g, ±F·n), to its deferred list, and keeps its
///     dissipation terms in order; it then waits for range r − 1 and subtracts its terms, in
///     order, from the sum through range r − 1;
///   - a second run completes, in chunk c, the grains range c owns: it adds what later
///     ranges deferred to them, range by range, then their wall contributions, and makes
///     them accelerations (mass, gravity, drag): per grain the same additions, in the same
///     order, as one loop over the lists;
///   - the piston's entries and the drag power's sum follow on the calling thread, as on
///     one thread.
/// The cut only decides who does what, never the order of an addition: any cut gives the same
/// bits (threads_test.cpp compares 1, 2 and 3 threads).
///
/// Memory: unless the Simulation renumbers them in cell order (integrator.sort_every,
/// simulation.hpp), the grains are stored in insertion order, not in space, so the grains of one
/// range are spread over every cache line of q, v and a. In the force run each range writes
/// a only for the grains it owns, and a later range reads positions and velocities from its
/// own compact copy, which it gathers itself at the start of its chunk: in cell order its grains are mostly
/// in the index block its thread has just drifted (the stepper's and the last element-wise
/// pass's cut, parallel::block_of), so those reads stay in that core's cache.
///
/// This needs the compiler not to contract a·b + c into an FMA in one path and not in the
/// other; the build passes -ffp-contract=off.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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
    ForceTotals totals;
    const bool on_team = team_ != nullptr && team_->size() > 1;
    if (!on_team) {
      for (std::size_t i = 0; i < n; ++i) g.acc.x[i] = g.acc.y[i] = 0.0;
      DirectSink direct{g.acc};
      const auto& gg = neighbors_.grain_pairs();
      totals.dissipation_grain_grain =
          for_each_grain_contact(g, gg.first.data(), gg.second.data(), 0, gg.size(), direct);
      DirectWallSink walls{g.acc};
      for_each_wall_contact(q, v, g, walls, totals);
      last_deferred_ = 0;
    } else {
      add_contacts_on_team(q, v, g, totals);  // and the last pass below, per range
    }
    add_piston_entries(v, a, totals);
    if (!on_team) {
      // Restrict pointers: the arrays do not overlap, so GCC vectorises the loop.
      const LastPass last = last_pass();
      double* __restrict ax = g.acc.x.data();
      double* __restrict ay = g.acc.y.data();
      const double* __restrict vx = g.w.x.data();
      const double* __restrict vy = g.w.y.data();
      for (std::size_t i = 0; i < n; ++i) last(ax[i], ay[i], vx[i], vy[i]);
    }
    if (drag_ != 0.0) totals.drag_power += drag_ * s.grains.mass * sum_of_squares(g.w, n);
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

  /// For every touching pair k in [begin, end), in order, with (i, j) = (first[k], second[k])
  /// indices into g (grain indices, or slots of a range's compact copy), calls
  /// sink(i, j, fx, fy, damping_power): F·n is the force on i (−F·n on j), damping_power =
  /// damping·v_n. Returns −Σ damping_power, summed in that order.
  ///
  /// Two passes per block of kBlock listed pairs: the first computes every pair's separation
  /// and appends it to a stack buffer, advancing the buffer's end only for a touching pair
  /// (no branch: about half the listed pairs touch, at random, which a branch predictor cannot
  /// learn); the second computes the forces of the touching ones, in list order. The same
  /// operations on the same values as one loop with a `continue`: the same bits.
  template <class Sink>
  double for_each_grain_contact(const Views& g, const std::uint32_t* first, const std::uint32_t* second,
                                std::size_t begin, std::size_t end, Sink& sink) const {
    const scene::Box box = geometry_.box;  // a copy: the sink's stores cannot alias Lx
    const double* radius = g.radius;
    double dissipation = 0.0;
    constexpr std::size_t kBlock = 256;
    Touching touching[kBlock];
    for (std::size_t block = begin; block < end; block += kBlock) {
      const std::size_t block_end = std::min(end, block + kBlock);
      std::size_t count = 0;
      for (std::size_t k = block; k < block_end; ++k) {
        const std::uint32_t i = first[k], j = second[k];
        const double dx = box.dx(g.p.x[i], g.p.x[j]), dy = g.p.y[i] - g.p.y[j];
        const double reach = radius[i] + radius[j];
        const double r2 = dx * dx + dy * dy;
        touching[count] = {static_cast<std::uint32_t>(k), dx, dy, r2};
        count += !(r2 >= reach * reach);  // NaN counts as touching, as the loop's `continue` did
      }
      to_normals(touching, count);
      for (std::size_t c = 0; c < count; ++c) {
        const Touching& t = touching[c];
        const std::uint32_t i = first[t.k], j = second[t.k];
        const double reach = radius[i] + radius[j];
        const double r = t.r2, nx = t.dx, ny = t.dy;  // after to_normals
        const double v_n = (g.w.x[i] - g.w.x[j]) * nx + (g.w.y[i] - g.w.y[j]) * ny;
        const contact::NormalForce f = law_.force({reach - r, v_n, radius[i] * radius[j] / reach});
        const double F = f.elastic + f.damping;
        const double damping_power = f.damping * v_n;
        sink(i, j, F * nx, F * ny, damping_power);
        dissipation -= damping_power;
      }
    }
    return dissipation;
  }

  /// A touching pair k of the force loop's first pass: its separation (dx, dy) and r², which
  /// to_normals turns into the unit normal (nx, ny) and r in place.
  struct Touching {
    std::uint32_t k;
    double dx, dy, r2;
  };
  static_assert(offsetof(Touching, dy) == offsetof(Touching, dx) + sizeof(double),
                "to_normals loads (dx, dy) as one pair of doubles");

  /// r = sqrt(r²), then (nx, ny) = (dx, dy) · (1 / r), for the first count entries. Two pairs at
  /// a time with SSE2 (baseline x86-64): one sqrtpd for both r and one divpd for both 1 / r, in
  /// place of two sqrtsd and four divsd: the divider is what the force loop waits on. The
  /// packed operations round each lane as the scalar ones do, so the bits do not depend on the
  /// pairing (the scalar tail does the same operations).
  static void to_normals(Touching* touching, std::size_t count) noexcept {
    std::size_t c = 0;
#if defined(__SSE2__)
    for (; c + 2 <= count; c += 2) {
      Touching& a = touching[c];
      Touching& b = touching[c + 1];
      const __m128d r = _mm_sqrt_pd(_mm_set_pd(b.r2, a.r2));
      const __m128d inverse = _mm_div_pd(_mm_set1_pd(1.0), r);
      _mm_storeu_pd(&a.dx, _mm_mul_pd(_mm_loadu_pd(&a.dx), _mm_unpacklo_pd(inverse, inverse)));
      _mm_storeu_pd(&b.dx, _mm_mul_pd(_mm_loadu_pd(&b.dx), _mm_unpackhi_pd(inverse, inverse)));
      _mm_storel_pd(&a.r2, r);
      _mm_storeh_pd(&b.r2, r);
    }
#endif
    for (; c < count; ++c) {
      Touching& t = touching[c];
      const double r = std::sqrt(t.r2);
      const double inverse = 1.0 / r;
      t.dx *= inverse;
      t.dy *= inverse;
      t.r2 = r;
    }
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

  /// The last, element-wise pass of a grain once its force sum is complete: a = F/m − g ŷ − η v.
  /// The constants are copies taken once per evaluation: read through this, every store to a
  /// would make the compiler reload drag_ and g (they might alias) and keep the loop scalar.
  struct LastPass {
    double inverse_mass, gravity, drag;
    void operator()(double& ax, double& ay, double vx, double vy) const noexcept {
      ax = ax * inverse_mass - drag * vx;
      ay = ay * inverse_mass - gravity - drag * vy;
    }
  };
  [[nodiscard]] LastPass last_pass() const noexcept { return {1.0 / geometry_.grains.mass, geometry_.g, drag_}; }

  /// Σ (v_x² + v_y²) over the n grains, in four interleaved partial sums added at the end. One
  /// running sum was a chain of n dependent additions, about 8 µs per evaluation at N = 4000
  /// (12 % of a preparation step, the only phase with drag). The order is fixed, so the sum does
  /// not depend on the thread count; it feeds only the drag's dissipated power (the account),
  /// never the motion.
  static double sum_of_squares(const state::Components<const double>& w, std::size_t n) noexcept {
    double part[4] = {0.0, 0.0, 0.0, 0.0};
    std::size_t i = 0;
    for (; i + 4 <= n; i += 4)
      for (std::size_t k = 0; k < 4; ++k) part[k] += w.x[i + k] * w.x[i + k] + w.y[i + k] * w.y[i + k];
    for (; i < n; ++i) part[0] += w.x[i] * w.x[i] + w.y[i] * w.y[i];
    return (part[0] + part[1]) + (part[2] + part[3]);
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

  /// Range r ≥ 1 of a team, on its compact copy: slot s < owned is a grain the range owns
  /// (summed straight into a: no other range writes it during the force run), a later slot one
  /// an earlier range owns (deferred, by grain index); the damping terms kept in order. The
  /// buffers are sized at the split (upper bounds): no allocation and no capacity check in the
  /// loop.
  struct RangeSink {
    std::uint32_t owned;               // slots [0, owned) are the range's own grains
    const std::uint32_t* grain;        // grain of each slot
    double* acc_x;                     // a, by grain: the owned grains' sums
    double* acc_y;
    Deferred* deferred;
    double* terms;
    std::size_t n_deferred = 0, n_terms = 0;
    void operator()(std::uint32_t si, std::uint32_t sj, double fx, double fy, double damping_power) {
      if (si < owned) {
        acc_x[grain[si]] += fx;
        acc_y[grain[si]] += fy;
      } else {
        deferred[n_deferred++] = {grain[si], fx, fy};
      }
      // −fx added later is the same IEEE operation as fx subtracted now.
      if (sj < owned) {
        acc_x[grain[sj]] -= fx;
        acc_y[grain[sj]] -= fy;
      } else {
        deferred[n_deferred++] = {grain[sj], -fx, -fy};
      }
      terms[n_terms++] = damping_power;
    }
  };
  /// The walls on a team: every contribution deferred (they follow all grain pairs), into a
  /// buffer sized at the split.
  struct WallDeferSink {
    Deferred* out;
    std::size_t n = 0;
    void operator()(std::uint32_t i, double fx, double fy) { out[n++] = {i, fx, fy}; }
  };

  /// Per range: what it computes and leaves for the merge. Cache-line aligned, so ranges
  /// running at once on two threads do not write to one line.
  struct alignas(64) RangeScratch {
    std::vector<std::uint32_t> zeroes;   // range 0: the grains it owns, set to 0 in a first
    // Range ≥ 1: its compact copy. grain[s] is the grain in slot s, the owned ones first, then
    // those an earlier range owns; its pairs as slot pairs, in list order.
    std::vector<std::uint32_t> grain;
    std::uint32_t owned = 0;
    std::vector<std::uint32_t> slot_first, slot_second;
    std::vector<double> radius;                   // per slot
    std::vector<double> qx, qy, vx, vy;           // per slot, gathered before each run
    std::vector<Deferred> deferred;
    std::vector<double> terms;
    std::size_t n_deferred = 0;
    double dissipation_through = 0.0;    // −Σ damping_power over ranges 0 … r, in list order
    parallel::Signal complete;           // raised when dissipation_through is set
  };

  /// The cut of the grain list into the team's ranges, valid for one list build.
  struct Split {
    std::size_t ranges = 0;               // 0: not computed for the current team
    std::uint64_t built = 0;              // neighbors_.rebuild_count() it was made for
    std::vector<std::size_t> bounds;      // range r is [bounds[r], bounds[r+1])
    std::vector<double> cost_before;      // the work of the first k pairs (update_split)
    std::vector<std::uint8_t> owner;      // per grain: first range listing it (0 if none)
    std::vector<std::uint32_t> slot;      // per grain: its slot in range slot_range[grain] …
    std::vector<std::uint8_t> slot_range; // … (scratch while the slots are made)
    std::vector<RangeScratch> scratch;    // per range
    std::vector<Deferred> walls;          // the wall contributions, in order
    std::size_t n_walls = 0;
    ForceTotals wall_totals;              // the sums over the wall pairs
    std::uint32_t stamp = 0;              // one per evaluation, for the signals
  };

  static constexpr std::uint8_t kUnlisted = 0xFF;
  static constexpr std::uint32_t kNoSlot = 0xFFFFFFFFu;

  /// Range sizes, in units of the first pass over one listed pair: a touching pair costs
  /// kTouchingCost more (its force, in the second pass, and the range's sums and deferred
  /// terms; 2.5 balanced the two ranges' times at N = 4000 best of 1.5, 2.5, 3.5, where the
  /// instruction counts alone, 36 per listed and 55 per touching pair, would say 1.5). The
  /// touching fraction is far from uniform in the sheared layer: about 0.75 in the dense
  /// bottom and below 0.1 in the dilated, gas-like top next to the piston (measured,
  /// N = 4000, U = 14), so a cut by pair count left
  /// range 0 (the bottom) with twice range 1's time. Which pairs touch is taken from the
  /// positions of the first evaluation after each list build; it changes little in a list's
  /// life. Range 0 also takes the walls (about a pair each); a later range's pairs each cost
  /// about kChainCost more (the deferred list and the terms it keeps, and the chain of
  /// subtractions afterwards). The serial gather and merge are not balanced. Only the speed
  /// depends on these: any cut gives the same bits.
  static constexpr double kTouchingCost = 2.5;
  static constexpr double kChainCost = 0.3;

  void update_split(const Views& g, std::size_t n) const {
    const std::size_t ranges = team_->size();
    const auto& gg = neighbors_.grain_pairs();
    if (split_.ranges == ranges && split_.built == neighbors_.rebuild_count() && split_.owner.size() == n)
      return;
    Split& sp = split_;
    sp.ranges = ranges;
    sp.built = neighbors_.rebuild_count();
    // cost_before[k]: the work of pairs [0, k).
    std::vector<double>& cost_before = sp.cost_before;
    cost_before.resize(gg.size() + 1);
    cost_before[0] = 0.0;
    const scene::Box box = geometry_.box;
    for (std::size_t k = 0; k < gg.size(); ++k) {
      const std::uint32_t i = gg.first[k], j = gg.second[k];
      const double dx = box.dx(g.p.x[i], g.p.x[j]), dy = g.p.y[i] - g.p.y[j];
      const double reach = g.radius[i] + g.radius[j];
      const bool touching = dx * dx + dy * dy < reach * reach;
      cost_before[k + 1] = cost_before[k] + 1.0 + (touching ? kTouchingCost : 0.0);
    }
    // Equal work W: range 0 has W − walls, every later range W / (1 + c).
    const double P = cost_before.back(), c = kChainCost;
    const std::size_t n_walls = neighbors_.bottom_pairs().size() + neighbors_.top_pairs().size();
    const double work = (P + static_cast<double>(n_walls)) / (1.0 + static_cast<double>(ranges - 1) / (1.0 + c));
    sp.bounds.assign(ranges + 1, gg.size());
    sp.bounds[0] = 0;
    double end = work - static_cast<double>(n_walls);
    for (std::size_t r = 1; r < ranges; ++r) {
      const auto at = std::lower_bound(cost_before.begin(), cost_before.end(), end);
      sp.bounds[r] = std::max(sp.bounds[r - 1], static_cast<std::size_t>(at - cost_before.begin()));
      sp.bounds[r] = std::min(sp.bounds[r], gg.size());
      end += work / (1.0 + c);
    }
    sp.owner.assign(n, kUnlisted);
    sp.slot.assign(n, kNoSlot);
    sp.slot_range.assign(n, kUnlisted);
    sp.scratch.resize(ranges);
    for (std::size_t k = 0; k < sp.bounds[1]; ++k) sp.owner[gg.first[k]] = sp.owner[gg.second[k]] = 0;
    for (std::size_t r = 1; r < ranges; ++r) {
      RangeScratch& rs = sp.scratch[r];
      const std::size_t begin = sp.bounds[r], end_r = sp.bounds[r + 1];
      // Slots: first the grains this range owns, in order of appearance, then the others.
      rs.grain.clear();
      for (std::size_t k = begin; k < end_r; ++k) {
        for (const std::uint32_t i : {gg.first[k], gg.second[k]}) {
          if (sp.owner[i] != kUnlisted) continue;
          sp.owner[i] = sp.slot_range[i] = static_cast<std::uint8_t>(r);
          sp.slot[i] = static_cast<std::uint32_t>(rs.grain.size());
          rs.grain.push_back(i);
        }
      }
      rs.owned = static_cast<std::uint32_t>(rs.grain.size());
      std::size_t deferred = 0;
      rs.slot_first.resize(end_r - begin);
      rs.slot_second.resize(end_r - begin);
      for (std::size_t k = begin; k < end_r; ++k) {
        for (int side = 0; side < 2; ++side) {
          const std::uint32_t i = side == 0 ? gg.first[k] : gg.second[k];
          if (sp.owner[i] != r) {
            ++deferred;
            if (sp.slot_range[i] != r) {  // an earlier range's grain, not yet a slot here
              sp.slot_range[i] = static_cast<std::uint8_t>(r);
              sp.slot[i] = static_cast<std::uint32_t>(rs.grain.size());
              rs.grain.push_back(i);
            }
          }
          (side == 0 ? rs.slot_first : rs.slot_second)[k - begin] = sp.slot[i];
        }
      }
      rs.radius.resize(rs.grain.size());
      for (std::size_t slot = 0; slot < rs.grain.size(); ++slot)
        rs.radius[slot] = geometry_.grains.radius[rs.grain[slot]];
      for (auto* x : {&rs.qx, &rs.qy, &rs.vx, &rs.vy}) x->resize(rs.grain.size());
      rs.deferred.resize(deferred);
      rs.terms.resize(end_r - begin);
    }
    RangeScratch& first = sp.scratch[0];
    first.zeroes.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if (sp.owner[i] == kUnlisted) sp.owner[i] = 0;  // in no grain pair: range 0 zeroes it
      if (sp.owner[i] == 0) first.zeroes.push_back(static_cast<std::uint32_t>(i));
    }
    sp.walls.resize(n_walls);
  }

  /// Grain and wall pairs on the team (the header's scheme); sets the grain-pair dissipation
  /// and the wall sums in totals.
  void add_contacts_on_team(const state::Coords& q, const state::Coords& v, const Views& g,
                            ForceTotals& totals) const {
    update_split(g, geometry_.grain_count());
    Split& sp = split_;
    if (++sp.stamp == 0) sp.stamp = 1;  // 0 is a fresh signal's value
    const std::uint32_t stamp = sp.stamp;
    const std::size_t last = sp.ranges - 1;
    const auto& gg = neighbors_.grain_pairs();
    // noexcept: a later range waits for the earlier one's signal, so none may leave early.
    team_->run(sp.ranges, [&](std::size_t range) noexcept {
      RangeScratch& rs = sp.scratch[range];
      if (range == 0) {
        for (const std::uint32_t i : rs.zeroes) g.acc.x[i] = g.acc.y[i] = 0.0;
        DirectSink direct{g.acc};
        rs.dissipation_through =
            for_each_grain_contact(g, gg.first.data(), gg.second.data(), 0, sp.bounds[1], direct);
        rs.n_deferred = 0;
        rs.complete.raise(stamp);
        ForceTotals wall_totals;
        WallDeferSink walls{sp.walls.data()};
        for_each_wall_contact(q, v, g, walls, wall_totals);
        sp.n_walls = walls.n;
        sp.wall_totals = wall_totals;
        return;
      }
      // Its compact copy, gathered by the range itself: with the grains in cell order most of
      // its grains are in the block this thread has just drifted (parallel::block_of).
      for (std::size_t slot = 0; slot < rs.grain.size(); ++slot) {
        const std::uint32_t i = rs.grain[slot];
        rs.qx[slot] = g.p.x[i];
        rs.qy[slot] = g.p.y[i];
        rs.vx[slot] = g.w.x[i];
        rs.vy[slot] = g.w.y[i];
      }
      const Views mine{{std::span<const double>(rs.qx), std::span<const double>(rs.qy)},
                       {std::span<const double>(rs.vx), std::span<const double>(rs.vy)},
                       g.acc,
                       rs.radius.data()};
      for (std::size_t slot = 0; slot < rs.owned; ++slot) g.acc.x[rs.grain[slot]] = g.acc.y[rs.grain[slot]] = 0.0;
      RangeSink sink{rs.owned, rs.grain.data(), g.acc.x.data(), g.acc.y.data(), rs.deferred.data(),
                     rs.terms.data()};
      for_each_grain_contact(mine, rs.slot_first.data(), rs.slot_second.data(), 0, rs.slot_first.size(), sink);
      rs.n_deferred = sink.n_deferred;
      // The dissipation chain goes on here, off the calling thread: it needs only the sum
      // through the range before (a later chunk may wait for an earlier one).
      const RangeScratch& before = sp.scratch[range - 1];
      before.complete.await(stamp);
      double dissipation = before.dissipation_through;
      for (std::size_t k = 0; k < sink.n_terms; ++k) dissipation -= rs.terms[k];
      rs.dissipation_through = dissipation;
      rs.complete.raise(stamp);
    });
    // The merge, a second run: chunk c completes the grains range c owns, each in the one-
    // thread order (its own sum, then what later ranges deferred to it, in range order, then
    // the walls), and makes them accelerations. A grain's contributions all come from one
    // chunk, and chunk c writes only its range's grains: no order changes, no line is written
    // by two chunks at once except where two ranges' grains share one.
    team_->run(sp.ranges, [&](std::size_t c) noexcept {
      const RangeScratch& mine = sp.scratch[c];
      const auto add_if_mine = [&](const Deferred* d, std::size_t count) {
        for (std::size_t k = 0; k < count; ++k) {
          if (sp.owner[d[k].grain] != c) continue;
          g.acc.x[d[k].grain] += d[k].fx;
          g.acc.y[d[k].grain] += d[k].fy;
        }
      };
      for (std::size_t r = c + 1; r < sp.ranges; ++r)  // only a later range defers to range c
        add_if_mine(sp.scratch[r].deferred.data(), sp.scratch[r].n_deferred);
      add_if_mine(sp.walls.data(), sp.n_walls);
      const LastPass last = last_pass();
      const auto to_acceleration = [&](std::uint32_t i) { last(g.acc.x[i], g.acc.y[i], g.w.x[i], g.w.y[i]); };
      if (c == 0) {
        for (const std::uint32_t i : mine.zeroes) to_acceleration(i);
      } else {
        for (std::size_t slot = 0; slot < mine.owned; ++slot) to_acceleration(mine.grain[slot]);
      }
    });
    totals.dissipation_grain_grain = sp.scratch[last].dissipation_through;
    totals.piston_force_x = sp.wall_totals.piston_force_x;
    totals.piston_force_y = sp.wall_totals.piston_force_y;
    totals.dissipation_grain_wall = sp.wall_totals.dissipation_grain_wall;
    std::size_t deferred = sp.n_walls;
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
