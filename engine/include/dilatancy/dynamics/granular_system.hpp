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
/// bottom-wall pairs, then its piston pairs. The totals the motion needs (the piston's force)
/// are summed over the wall pairs in list order; the grain-pair dissipation, which only the
/// energy account reads, is summed per block of kDissipationBlock grains (the pairs whose
/// first grain is in the block, in list order) and then over the blocks in order.
///
/// On a ThreadTeam of T threads (integrator.threads) the same sums are made in the same order,
/// so the results are bitwise those of one thread (docs/performance.md, "Two threads"):
///   - member t owns the grains of one index block [cut_t, cut_t+1) (cuts at multiples of
///     kDissipationBlock, chosen at each list build so that the members' times are equal: a
///     model of the work, corrected by how long each member took under the previous cut);
///   - member t computes, in list order, every listed pair with a grain of its own (a list of
///     them is made at each list build) and adds each force only to its own grains: a pair
///     between two members' grains is computed by both, each keeping its half. So every grain's
///     sum is made by one thread, from 0, in list order, with no copy, merge or hand-over;
///   - then its grains' wall pairs, each force kept in a per-pair slot too, and the last pass
///     (mass, gravity, drag) over its block; its dissipation blocks are its own grains';
///   - the calling thread then sums the slots and the blocks in order, and the piston's entries.
/// With the stepper's hooks (evaluate_then) the same run also makes the state it reads (the
/// kick-drift: each grain in the chunk of the lowest member that reads it, the grains higher
/// members read first, then a mark they wait for) and the closing kick of each member's grains.
/// With the grains in cell order (integrator.sort_every, on by default) an index block is a
/// slab of the layer, and only the pairs across a slab's edge are computed twice (at N = 4000
/// on two threads, 98 of 10,589 listed pairs). The cut only decides who does what, never the
/// order of an addition: any cut gives the same bits (threads_test.cpp compares 1, 2 and 3
/// threads).
///
/// This needs the compiler not to contract a·b + c into an FMA in one path and not in the
/// other; the build passes -ffp-contract=off.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "dilatancy/contact/contact.hpp"
#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/neighbor/touch_flags.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/parallel/thread_team.hpp"
#include "dilatancy/parallel/timed_shares.hpp"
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
    evaluate(q, v, a, nullptr, nullptr, nullptr, nullptr);
  }

  /// Work for each member's chunk of a team evaluation, given the member and its grains
  /// [begin, end), called once their accelerations are complete (all but the piston's entries,
  /// which follow the team's run): the stepper's closing kick, in the same chunk as the forces
  /// (HalfStepVerlet). It may write anything the evaluation does not read: not q or v, nor
  /// another member's a; with evaluate_in_place, the v of the member's own grains.
  using AfterMember = void (*)(void* context, std::size_t member, std::size_t begin, std::size_t end) noexcept;

  /// Work for each member's chunk before its forces, given grains [begin, end) and whether the
  /// state's entries after the grains' (the piston's) come with them: the stepper's kick-drift,
  /// which makes the q and v this evaluation reads (HalfStepVerlet). It may read a, which the
  /// evaluation then overwrites.
  using BeforeMember = void (*)(void* context, std::size_t begin, std::size_t end, bool rest) noexcept;

  /// On a team of more than one: the evaluation, with after(context, member, its grains) in each
  /// member's chunk, and true. Otherwise false, and nothing is evaluated.
  ///
  /// With `before`, q and v are made in the same run: every grain goes through before() once,
  /// in the chunk of the lowest member that reads it (its owner or one whose pairs reach it,
  /// Split::drifter), and each member then waits for the lower members' marks before it
  /// reads or writes anything of the evaluation. A member's mark is set once it has made what
  /// the higher members read; the piston's entries are member 0's. One team run a step instead
  /// of two: a chunk waits only for earlier chunks, as the team requires.
  bool evaluate_then(const state::Coords& q, const state::Coords& v, state::Coords& a, double /*t*/,
                     AfterMember after, void* context, BeforeMember before = nullptr,
                     void* before_context = nullptr) const {
    if (on_one_thread()) return false;
    evaluate(q, v, a, after, context, before, before_context);
    return true;
  }

  /// evaluate_then with both hooks, the stepper's v_half written over v in place: before() makes
  /// v_half in v, and a member's after() (its closing kick) writes the new v of its grains while
  /// other members' forces may still read them. So what a member reads of another member's
  /// grains, and of its own in the same runs of its list (its mixed ranges), is read from a
  /// copy of v_half made by the grain's drifter before its mark (Member::seam_first, seam_then):
  /// the other velocities are its own grains', which only its own closing kick writes, after its
  /// forces. The v_half buffer this saves cost each kick a stream: at N = 64,000 on two threads
  /// +3 % steps/s, at N = 4000 +1.5 % (docs/performance.md, "Session 19"). False (nothing done)
  /// on one thread, without both hooks, or with drag (the drag power is summed over v_half after
  /// the run).
  bool evaluate_in_place(const state::Coords& q, const state::Coords& v, state::Coords& a, double /*t*/,
                         AfterMember after, void* context, BeforeMember before, void* before_context) const {
    if (on_one_thread() || after == nullptr || before == nullptr || drag_ != 0.0) return false;
    evaluate(q, v, a, after, context, before, before_context, true);
    return true;
  }

  /// On one thread: before() over the grains range by range, each range's pair positions
  /// (Views::xy) right after it, while its q is in cache, then before() on the entries after
  /// the grains, then the evaluation; true. On a team false, and nothing is done (evaluate_then
  /// is the team's). At N = 10⁶ the pair positions made in a pass of their own before the pair
  /// loop made a one-thread step 2.7 % slower than none; made this way, no slower within the
  /// host's noise (docs/performance.md, "Session 17").
  bool evaluate_drifted(const state::Coords& q, const state::Coords& v, state::Coords& a, double /*t*/,
                        BeforeMember before, void* before_context) const {
    if (!on_one_thread()) return false;
    evaluate(q, v, a, nullptr, nullptr, before, before_context);
    return true;
  }

  /// Evaluate on this team from now on (nullptr or a team of 1: on the calling thread). The
  /// team must outlive the evaluations; the results do not depend on it, bit for bit.
  void set_team(parallel::ThreadTeam* team) noexcept {
    team_ = team;
    split_.members = 0;  // recomputed at the next evaluation
  }
  /// Listed grain pairs that two members computed in the last evaluation (0 on one thread):
  /// for tests that must know the cut fell between touching grains.
  [[nodiscard]] std::size_t last_shared_pairs() const noexcept { return last_shared_; }
  /// The first grain of each member's block and the end of the last (one entry per member and
  /// one more), as cut at the last list build: the team's element-wise passes may follow it.
  [[nodiscard]] const std::vector<std::uint32_t>& grain_cut() const noexcept { return split_.cut; }

  /// Per grain, the member whose chunk makes it in a force run with a BeforeMember
  /// (Split::drifter), as cut at the last list build: for tests that must know a member made
  /// grains of a block beyond its neighbour's.
  [[nodiscard]] const std::vector<std::uint8_t>& grain_drifters() const noexcept { return split_.drifter; }

  /// Totals of the last evaluation.
  [[nodiscard]] const ForceTotals& last_totals() const noexcept { return last_; }
  /// When on, each evaluation copies its output (for the checkpoint after the next step).
  void capture_acceleration(bool on) const noexcept { capture_acceleration_ = on; }
  [[nodiscard]] const state::Coords& captured_acceleration() const noexcept { return captured_; }
  [[nodiscard]] const Law& law() const noexcept { return law_; }
  [[nodiscard]] double drag() const noexcept { return drag_; }
  void set_drag(double drag) noexcept { drag_ = drag; }

 private:
  /// The evaluation, with after() in each member's chunk when on a team and given, and before()
  /// when given: in the members' chunks on a team (make_member_state), by ranges on one thread.
  void evaluate(const state::Coords& q, const state::Coords& v, state::Coords& a, AfterMember after,
                void* context, BeforeMember before, void* before_context, bool in_place = false) const {
    const SceneGeometry& s = geometry_;
    const std::size_t n = s.grain_count();
    const Views g{state::components(q, n), state::components(v, n), state::components(a, n),
                  s.grains.radius.data(), pair_positions_for(n)};
    prepare_sums(n);
    if (on_one_thread()) {
      const auto& gg = neighbors_.grain_pairs();
      if (before != nullptr) {
        for (std::size_t begin = 0; begin < n; begin += kDriftRange)
          make_state(g, begin, std::min(n, begin + kDriftRange), before, before_context);
        before(before_context, 0, 0, true);
      } else {
        pair_positions(g, 0, n);
      }
      const PairRun whole{gg.first.data(), gg.second.data(), gg.size(), {}};
      add_member(q, v, g, g, 0, static_cast<std::uint32_t>(n), std::span(&whole, 1));
      last_shared_ = 0;
    } else {
      update_split(g, n);
      // Without `before` the state is made: its pair positions here, at once (the members'
      // chunks make them with the state otherwise, make_member_state).
      if (before == nullptr) pair_positions(g, 0, n);
      Split& sp = split_;
      const std::uint64_t run = ++sp.runs;
      // In place, the mixed ranges read the drifters' copies of v_half (evaluate_in_place).
      Views mixed = g;
      if (in_place) {
        if (seam_velocity_.size() != 2 * n) seam_velocity_.assign(2 * n, 0.0);
        mixed.w = state::components(std::as_const(seam_velocity_), n);
      }
      team_->run(sp.members, [&](std::size_t t) noexcept {
        Member& m = sp.member[t];
        const auto start = std::chrono::steady_clock::now();
        // The time spent waiting for lower members is theirs, not this member's work.
        const double waited = before != nullptr ? make_member_state(g, t, run, before, before_context, in_place) : 0.0;
        add_member(q, v, g, mixed, sp.cut[t], sp.cut[t + 1], m.runs);
        if (after != nullptr) after(context, t, sp.cut[t], sp.cut[t + 1]);
        m.timing.busy_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() - waited;
        ++m.timing.evaluations;
      });
      last_shared_ = sp.shared;
    }
    ForceTotals totals = sum_totals(n);
    add_piston_entries(v, a, totals);
    if (drag_ != 0.0) totals.drag_power += drag_ * s.grains.mass * sum_of_squares(g.w, n);
    last_ = totals;
    if (capture_acceleration_) captured_ = a;
  }

  /// Grains per range of the one-thread evaluation's before() (evaluate_drifted): 8 KB of each
  /// block of q, v and a, so a range's q is still in L1 when its pair positions are made.
  static constexpr std::size_t kDriftRange = 1024;

  /// The grain blocks of one evaluation.
  struct Views {
    state::Components<const double> p, w;  // positions, velocities
    state::Components<double> acc;         // output
    const double* radius;
    double* xy;  // the positions again, (x, y) side by side (pair_positions_): made in the evaluation
  };

  /// Grain i's (x, y) at xy[2i], xy[2i + 1], for grains [begin, end): the pair loop's first pass
  /// reads a pair's four coordinates as two 16-byte loads and subtracts x and y at once (the same
  /// IEEE operations on the same values, so the same bits). With this copy, made where q is made
  /// (make_member_state, evaluate_drifted), a one-thread step is 3.8 % faster at N = 4000 and
  /// no slower at 10⁶; velocities copied the same way for the second pass made it 1.5 % slower
  /// (docs/performance.md, "Session 17").
  static void pair_positions(const Views& g, std::size_t begin, std::size_t end) noexcept {
    const double* __restrict x = g.p.x.data();
    const double* __restrict y = g.p.y.data();
    double* __restrict xy = g.xy;
    for (std::size_t i = begin; i < end; ++i) {
      xy[2 * i] = x[i];
      xy[2 * i + 1] = y[i];
    }
  }

  /// The state of grains [begin, end): before() makes their q and v, then their pair positions
  /// are copied while that q is in cache. On one thread by ranges, on a team by each member's
  /// ranges (make_member_state).
  [[gnu::always_inline]] static void make_state(const Views& g, std::size_t begin, std::size_t end, BeforeMember before,
                         void* context) noexcept {
    before(context, begin, end, false);
    pair_positions(g, begin, end);
  }

  [[nodiscard]] bool on_one_thread() const noexcept { return team_ == nullptr || team_->size() == 1; }

  /// pair_positions_ sized for n grains, its grain 0 at the start of a cache line: the members
  /// of a team each write whole groups of kDriftGroup grains, 128 bytes, so that two never write
  /// one line.
  [[nodiscard]] double* pair_positions_for(std::size_t n) const {
    constexpr std::size_t kLine = 8;  // doubles a cache line
    if (pair_positions_.size() != 2 * n + kLine) pair_positions_.assign(2 * n + kLine, 0.0);
    const auto address = reinterpret_cast<std::uintptr_t>(pair_positions_.data());
    return pair_positions_.data() + ((64 - address % 64) % 64) / sizeof(double);
  }

  /// Member t's part of before() (see evaluate_then): first the grains the higher members read,
  /// its mark, then the rest of its grains; then it waits for the lower members' marks. Returns
  /// the seconds it waited.
  double make_member_state(const Views& g, std::size_t t, std::uint64_t run, BeforeMember before,
                           void* context, bool in_place) const noexcept {
    const Split& sp = split_;
    const Member& m = sp.member[t];
    if (t == 0) before(context, 0, 0, true);  // the piston's entries: every member's walls read them
    for (const auto& [begin, end] : m.drift_first) make_state(g, begin, end, before, context);
    if (in_place) copy_seam(g, m.seam_first);
    sp.mark[t].set(run);
    for (const auto& [begin, end] : m.drift_then) make_state(g, begin, end, before, context);
    if (in_place) copy_seam(g, m.seam_then);
    bool ready = true;
    for (std::size_t u = 0; u < t; ++u) ready = ready && sp.mark[u].is_set(run);
    if (ready) return 0.0;
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t u = 0; u < t; ++u) sp.mark[u].wait(run);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  /// The velocities of grains in these ranges, just made (v_half), into seam_velocity_: what the
  /// mixed ranges read in place (evaluate_in_place).
  void copy_seam(const Views& g, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& ranges) const noexcept {
    const std::size_t n = geometry_.grain_count();
    double* seam = seam_velocity_.data();
    for (const auto& [begin, end] : ranges) {
      std::copy(g.w.x.data() + begin, g.w.x.data() + end, seam + begin);
      std::copy(g.w.y.data() + begin, g.w.y.data() + end, seam + n + begin);
    }
  }

  /// For every touching pair k in [begin, end), in order, with (i, j) = (first[k], second[k])
  /// grain indices, calls sink(i, j, fx, fy, damping_power): F·n is the force on i (−F·n on j),
  /// damping_power = damping·v_n. The sink is taken and returned by value, so that what it
  /// keeps (a partial sum) can live in registers: through a reference it might alias a.
  ///
  /// Two passes per block of kBlock listed pairs. The first computes every pair's separation
  /// into the block's arrays and a touching flag per pair, with no branch on the flag (about
  /// half the listed pairs touch, at random, which a branch predictor cannot learn) and no store
  /// whose address waits on it. The second walks the flags' set bits (touch_flags.hpp), two
  /// touching pairs at a time: their r and unit normals from one sqrtpd and one divpd (SSE2,
  /// baseline x86-64; the divider is what the force loop waits on), then their forces, in list
  /// order. The packed operations round each lane as the scalar ones do and the build does not
  /// contract to FMA, so these are the operations and the bits of one loop with a `continue`.
  template <class Sink>
  [[gnu::aligned(64)]] Sink for_each_grain_contact(const Views& g, const std::uint32_t* first, const std::uint32_t* second,
                              std::size_t begin, std::size_t end, Sink sink) const {
    const scene::Box box = geometry_.box;  // a copy: the sink's stores cannot alias Lx
    const double* radius = g.radius;
    constexpr std::size_t kBlock = 256;
    static_assert(kBlock % neighbor::kFlagWord == 0, "the flag walk zeroes up to a whole word");
    const double* xy = g.xy;
    alignas(16) double sep[2 * kBlock], sep_r2[kBlock];  // sep: (dx, dy) of each listed pair
    alignas(16) std::uint8_t touches[kBlock];
    for (std::size_t block = begin; block < end; block += kBlock) {
      const std::size_t listed = std::min(end, block + kBlock) - block;
      for (std::size_t c = 0; c < listed; ++c) {
        const std::uint32_t i = first[block + c], j = second[block + c];
#if defined(__SSE2__)
        __m128d d = _mm_sub_pd(_mm_load_pd(xy + 2 * i), _mm_load_pd(xy + 2 * j));
        if (const double dx = _mm_cvtsd_f64(d); !box.is_own_image(dx)) [[unlikely]]
          d = _mm_move_sd(d, _mm_set_sd(box.image(dx)));
        const __m128d d2 = _mm_mul_pd(d, d);
        const double r2 = _mm_cvtsd_f64(d2) + _mm_cvtsd_f64(_mm_unpackhi_pd(d2, d2));
        const double reach = radius[i] + radius[j];
        _mm_store_pd(sep + 2 * c, d);
#else
        const double reach = radius[i] + radius[j];
        const double dx = box.image(xy[2 * i] - xy[2 * j]), dy = xy[2 * i + 1] - xy[2 * j + 1];
        const double r2 = dx * dx + dy * dy;
        sep[2 * c] = dx;
        sep[2 * c + 1] = dy;
#endif
        sep_r2[c] = r2;
        touches[c] = !(r2 >= reach * reach);  // NaN counts as touching, as the loop's `continue` did
      }
      // The force of touching pair c of the block, given its unit normal and r.
      const auto contact = [&](std::size_t c, double nx, double ny, double r) {
        const std::uint32_t i = first[block + c], j = second[block + c];
        const double reach = radius[i] + radius[j];
        const double v_n = (g.w.x[i] - g.w.x[j]) * nx + (g.w.y[i] - g.w.y[j]) * ny;
        const contact::NormalForce f = law_.force({reach - r, v_n, radius[i] * radius[j] / reach});
        const double F = f.elastic + f.damping;
        const double damping_power = f.damping * v_n;
        sink(i, j, F * nx, F * ny, damping_power);
      };
      const auto alone = [&](std::size_t c) {
        const double r = std::sqrt(sep_r2[c]);
        const double inverse = 1.0 / r;
        contact(c, sep[2 * c] * inverse, sep[2 * c + 1] * inverse, r);
      };
      const auto both = [&](std::size_t a, std::size_t b) {
#if defined(__SSE2__)
        const __m128d r = _mm_sqrt_pd(_mm_set_pd(sep_r2[b], sep_r2[a]));
        const __m128d inverse = _mm_div_pd(_mm_set1_pd(1.0), r);
        const __m128d sep_a = _mm_load_pd(sep + 2 * a), sep_b = _mm_load_pd(sep + 2 * b);
        const __m128d nx = _mm_mul_pd(_mm_unpacklo_pd(sep_a, sep_b), inverse);
        const __m128d ny = _mm_mul_pd(_mm_unpackhi_pd(sep_a, sep_b), inverse);
        contact(a, _mm_cvtsd_f64(nx), _mm_cvtsd_f64(ny), _mm_cvtsd_f64(r));
        contact(b, _mm_cvtsd_f64(_mm_unpackhi_pd(nx, nx)), _mm_cvtsd_f64(_mm_unpackhi_pd(ny, ny)),
                _mm_cvtsd_f64(_mm_unpackhi_pd(r, r)));
#else
        alone(a);
        alone(b);
#endif
      };
      neighbor::for_each_flagged_two(touches, listed, both, alone);
    }
    return sink;
  }

  /// The bottom row, disks at (x_w, 0) at rest, then the piston row, disks at (x_w + X, Y)
  /// moving with (U, Ẏ), for the grains in [lo, lo + span): adds each force to its grain, in
  /// list order, and keeps it (its damping power too) in the pair's slot, which sum_totals adds
  /// up in list order. A pair that does not touch leaves +0 in its slot: subtracting +0 leaves
  /// every sum as it was, −0 included.
  void add_wall_contacts(const state::Coords& q, const state::Coords& v, const Views& g, std::uint32_t lo,
                         std::uint32_t span) const {
    const SceneGeometry& s = geometry_;
    const double* radius = g.radius;
    const auto& p = g.p;
    const auto& w = g.w;
    const auto& acc = g.acc;
    WallSlots& slots = wall_slots_;
    const auto& bottom = neighbors_.bottom_pairs();
    for (std::size_t k = 0; k < bottom.size(); ++k) {
      const std::uint32_t i = bottom.first[k], d = bottom.second[k];
      if (i - lo >= span) continue;
      slots.bottom_damping[k] = 0.0;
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
      acc.x[i] += F * nx;
      acc.y[i] += F * ny;
      slots.bottom_damping[k] = f.damping * v_n;
    }
    if (!s.has_piston()) return;
    const double X = q[s.piston_x_index()], Y = q[s.piston_y_index()];
    const double U = v[s.piston_x_index()], Y_dot = v[s.piston_y_index()];
    const auto& top = neighbors_.top_pairs();
    for (std::size_t k = 0; k < top.size(); ++k) {
      const std::uint32_t i = top.first[k], d = top.second[k];
      if (i - lo >= span) continue;
      slots.top[k] = {0.0, 0.0, 0.0};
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
      acc.x[i] += fx;
      acc.y[i] += fy;
      slots.top[k] = {fx, fy, f.damping * v_n};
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

  /// Grains per block of the grain-pair dissipation sum: a member's block is a whole number
  /// of them (but the last member's), so each block's partial sum is one member's.
  static constexpr std::uint32_t kDissipationBlock = 64;
  /// The partial sums sit one cache line apart: two members never write one line.
  static constexpr std::size_t kLineDoubles = 8;

  /// A member's grain pairs: the force on i (first) and on j (second) each where the grain is
  /// the member's (every grain when kWhole: a run of pairs between its own grains, or one
  /// member), and the damping power into the dissipation block of i, if i is its own. The
  /// partial sum of the block in hand is kept in a register and stored when another block comes
  /// (flush() at the end): the same subtractions, in the same order, as one read-modify-write
  /// each, without the chain through memory. as<k>() carries that partial sum on into a sink
  /// of the other kind, for the next run of the member's list.
  template <bool kWhole>
  struct MemberSink {
    static constexpr std::uint32_t kNoBlock = 0xFFFFFFFFu;
    std::uint32_t lo, span;  // the member's grains: [lo, lo + span)
    double* ax;
    double* ay;
    double* block_dissipation;
    std::uint32_t block = kNoBlock;
    double partial = 0.0;
    void operator()(std::uint32_t i, std::uint32_t j, double fx, double fy, double damping_power) {
      if (kWhole || i - lo < span) {
        ax[i] += fx;
        ay[i] += fy;
        const std::uint32_t b = i / kDissipationBlock;
        if (b != block) {
          flush();
          block = b;
          partial = block_dissipation[b * kLineDoubles];
        }
        partial -= damping_power;
      }
      // −fx added later is the same IEEE operation as fx subtracted now.
      if (kWhole || j - lo < span) {
        ax[j] -= fx;
        ay[j] -= fy;
      }
    }
    void flush() {
      if (block != kNoBlock) block_dissipation[block * kLineDoubles] = partial;
    }
    template <bool kOther>
    [[nodiscard]] MemberSink<kOther> as() const noexcept {
      return {lo, span, ax, ay, block_dissipation, block, partial};
    }
  };

  /// Consecutive pairs of a list, (first[k], second[k]) for k < count, and the ranges of k, in
  /// order, outside which both grains of every pair are the member's (the mixed ranges: only
  /// there is each grain tested for being the member's).
  struct PairRun {
    const std::uint32_t* first;
    const std::uint32_t* second;
    std::size_t count;
    std::span<const std::pair<std::uint32_t, std::uint32_t>> mixed;
  };

  /// The forces on the grains [lo, hi), complete: zeroed, their grain pairs (the runs, one after
  /// the other, hold the listed pairs with one of them, in list order), their walls, the last
  /// pass. At a cache line's start, like the pair loop: where the linker put it after this
  /// session's other changes, its loops made a one-thread step at N = 4000 1.3-2.5 % slower,
  /// the pair loop's code unchanged (docs/performance.md, "Session 18").
  [[gnu::aligned(64)]] void add_member(const state::Coords& q, const state::Coords& v, const Views& g,
                  const Views& mixed_g, std::uint32_t lo, std::uint32_t hi, std::span<const PairRun> runs) const {
    if (lo >= hi) return;  // a member left without grains (fewer blocks than members)
    double* ax = g.acc.x.data();
    double* ay = g.acc.y.data();
    for (std::uint32_t i = lo; i < hi; ++i) ax[i] = ay[i] = 0.0;
    double* blocks = block_dissipation_.data();
    for (std::uint32_t b = lo / kDissipationBlock; b * kDissipationBlock < hi; ++b) blocks[b * kLineDoubles] = 0.0;
    // The runs between the mixed ranges, and the whole list of one member, take the sink that
    // tests nothing: the tested sink, forced on one thread at N = 4000, cost 2.3 % of the pair
    // loop.
    MemberSink<true> own{lo, hi - lo, ax, ay, blocks};
    for (const PairRun& run : runs) {
      std::size_t k = 0;
      for (const auto& [begin, end] : run.mixed) {
        own = for_each_grain_contact(g, run.first, run.second, k, begin, own);
        own = for_each_grain_contact(mixed_g, run.first, run.second, begin, end, own.template as<false>())
                  .template as<true>();
        k = end;
      }
      own = for_each_grain_contact(g, run.first, run.second, k, run.count, own);
    }
    own.flush();
    add_wall_contacts(q, v, g, lo, hi - lo);
    // Restrict pointers: the arrays do not overlap, so GCC vectorises the loop.
    const LastPass last = last_pass();
    double* __restrict rx = ax;
    double* __restrict ry = ay;
    const double* __restrict vx = g.w.x.data();
    const double* __restrict vy = g.w.y.data();
    for (std::uint32_t i = lo; i < hi; ++i) last(rx[i], ry[i], vx[i], vy[i]);
  }

  /// The wall pairs' forces and damping powers, by pair, for sum_totals.
  struct WallTerms {
    double fx, fy, damping;
  };
  struct WallSlots {
    std::vector<double> bottom_damping;
    std::vector<WallTerms> top;
  };

  /// Sizes the slots and blocks for this evaluation (no allocation while the lists keep their
  /// sizes).
  void prepare_sums(std::size_t n) const {
    wall_slots_.bottom_damping.resize(neighbors_.bottom_pairs().size());
    wall_slots_.top.resize(neighbors_.top_pairs().size());
    block_dissipation_.resize(kLineDoubles * ((n + kDissipationBlock - 1) / kDissipationBlock));
  }

  /// The totals from the slots and blocks, each in its fixed order.
  ForceTotals sum_totals(std::size_t n) const {
    ForceTotals totals;
    double grain_grain = 0.0;
    for (std::size_t b = 0; b * kDissipationBlock < n; ++b) grain_grain += block_dissipation_[b * kLineDoubles];
    totals.dissipation_grain_grain = grain_grain;
    for (const double d : wall_slots_.bottom_damping) totals.dissipation_grain_wall -= d;
    if (geometry_.has_piston()) {
      for (const WallTerms& t : wall_slots_.top) {
        totals.piston_force_x -= t.fx;
        totals.piston_force_y -= t.fy;
        totals.dissipation_grain_wall -= t.damping;
      }
    }
    return totals;
  }

  /// One member's pairs among one chunk's range of the list, in list order, and the ranges of
  /// them that hold its pairs with another member's grain: each such pair, and any run of
  /// fewer than kMixedGap pairs between two of them.
  struct alignas(64) Segment {
    neighbor::PairIndices pairs;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> mixed;
    std::size_t shared = 0;  // its pairs whose first grain is the member's and second is not
    void clear() noexcept {
      pairs.clear();
      mixed.clear();
      shared = 0;
    }
    /// Appends the list's pairs [begin, end), mixed ones or not.
    void append(const neighbor::PairIndices& list, std::size_t begin, std::size_t end, bool mixed_pairs) {
      const auto at = static_cast<std::uint32_t>(pairs.size());
      const auto until = static_cast<std::uint32_t>(at + (end - begin));
      if (mixed_pairs) {
        if (!mixed.empty() && at - mixed.back().second < kMixedGap) {
          mixed.back().second = until;
        } else {
          mixed.emplace_back(at, until);
        }
      }
      pairs.append(list, begin, end);
    }
  };

  /// What one member of the team keeps between list builds: its listed grain pairs in list
  /// order, most of them sorted by the member itself (so they sit in its core's cache), its
  /// scratch for the work count, and how long its force evaluations took under the current cut.
  /// Cache-line aligned: the members write theirs at once.
  struct alignas(64) Member {
    // from[c]: its listed pairs among those chunk c sorted (sort_member_pairs), written by
    // chunk c; runs[c] points into from[c]. In chunk order they are its list, in list order.
    std::vector<Segment> from;
    std::vector<PairRun> runs;
    std::vector<double> work;       // per dissipation block: the work of this member's share of the pairs
    std::size_t shared = 0;         // its pairs whose other grain is another member's, counted once
    std::vector<std::uint8_t> reads;  // per group of kDriftGroup grains: 1 if its evaluation reads one
    // The grains its chunk makes in a force run with a BeforeMember (Split::drifter): first
    // those a higher member reads, then the others.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> drift_first, drift_then;
    // Per group of kDriftGroup grains: 1 if a pair of its mixed ranges reads one (fill_member_pairs).
    std::vector<std::uint8_t> mixed_reads;
    // Its ranges of drift_first and drift_then that some member's mixed ranges read: their v_half
    // is copied there for evaluate_in_place (copy_seam), before its mark and before its forces.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> seam_first, seam_then;
    parallel::MemberTiming timing;  // its blocks' work, and its evaluations, under the current cut
  };

  /// The cut of the grains into the team's members, valid for one list build.
  struct Split {
    std::size_t members = 0;            // 0: not computed for the current team
    std::uint64_t built = 0;            // neighbors_.rebuild_count() it was made for
    std::vector<std::uint32_t> cut;     // member t owns the grains [cut[t], cut[t + 1])
    std::vector<double> work;           // per dissipation block: the work of its grains' pairs
    std::vector<std::uint8_t> owner;    // per dissipation block: its member
    std::vector<double> share;          // per member: the fraction of the total work it gets
    std::vector<Member> member;
    std::size_t shared = 0;             // listed pairs in two members' lists
    // The state made in the force run (evaluate_then with before): each grain is made by the
    // lowest member that reads it (its drifter; the owner reads its own, so the drifter is
    // never above it), in that member's drift_first when a higher member reads it too, before
    // mark[drifter]. So a member reads only grains it made itself or a lower member made before
    // the mark it waits for, and the owner zeroes a grain's acceleration only after its
    // drifter has read it. Whole groups of kDriftGroup grains are made by one member.
    std::vector<std::uint8_t> drifter;
    std::unique_ptr<parallel::ChunkMark[]> mark;  // one per member
    std::uint64_t runs = 0;                       // team evaluations so far: the marks' run number
  };

  /// Pair costs, in units of the first pass over one listed pair: a touching pair costs
  /// kTouchingCost more (its force, in the second pass; 2.5 balanced two threads' times at
  /// N = 4000 best of 1.5, 2.5, 3.5 with session 5's loop, whose instruction counts alone, 36 per
  /// listed and 55 per touching pair, would have said 1.5; the loop has changed since, and the
  /// timed cut, timed_shares.hpp, corrects the model for whatever loop runs). The touching
  /// fraction is far from uniform in the sheared layer: about 0.75 in the dense bottom and below
  /// 0.1 in the dilated, gas-like top next to the piston (measured, N = 4000, U = 14), so a cut
  /// by pair count would leave the bottom's member with twice the top's work. Which pairs touch
  /// is taken from the positions of the first evaluation after each list build; it changes
  /// little in a list's life. A wall pair costs 1 + kTouchingCost. Only the speed depends on
  /// these: any cut gives the same bits.
  static constexpr double kTouchingCost = 2.5;
  /// Each new cut follows the members' measured times under the previous one (timed_shares.hpp).
  void rebalance_shares() const {
    Split& sp = split_;
    const std::size_t members = sp.member.size();
    if (sp.share.size() != members) sp.share.assign(members, 1.0 / static_cast<double>(members));
    // The members' timings side by side (each Member has a cache line of its own).
    std::array<parallel::MemberTiming, parallel::ThreadTeam::kMaxSize> timing;
    for (std::size_t t = 0; t < members; ++t) timing[t] = sp.member[t].timing;
    parallel::follow_timings(sp.share, std::span(timing.data(), members));
  }

  /// Member t's share of the work count: the pairs [k_t, k_{t+1}) of equal ranges, each counted
  /// at its lower grain's block, and the wall pairs in the same way. Every term is a multiple
  /// of 0.5 far below 2^52, so the members' sums add up exactly: the cut does not depend on
  /// the team.
  void count_work(const Views& g, std::size_t t, std::size_t members) const noexcept {
    const auto& gg = neighbors_.grain_pairs();
    double* work = split_.member[t].work.data();  // zeroed, one entry per block
    const scene::Box box = geometry_.box;
    const auto [begin, end] = parallel::block_of(gg.size(), members, t);
    // The block in hand counts its listed and touching pairs in registers, with no branch on
    // touching (about half the pairs, at random), and adds listed + kTouchingCost·touching at
    // the next block: the same exact sum. An addition through memory at every pair, a branch
    // on touching, had taken about 6 ns a pair (docs/performance.md, "Session 18").
    constexpr std::uint32_t kNoBlock = 0xFFFFFFFFu;
    std::uint32_t block = kNoBlock;
    std::uint32_t listed = 0, touching = 0;
    const auto flush = [&] {
      if (block != kNoBlock)
        work[block] += static_cast<double>(listed) + kTouchingCost * static_cast<double>(touching);
    };
    for (std::size_t k = begin; k < end; ++k) {
      const std::uint32_t i = gg.first[k], j = gg.second[k];
      const double dx = box.dx(g.p.x[i], g.p.x[j]), dy = g.p.y[i] - g.p.y[j];
      const double reach = g.radius[i] + g.radius[j];
      const std::uint32_t b = std::min(i, j) / kDissipationBlock;
      if (b != block) {
        flush();
        block = b;
        listed = touching = 0;
      }
      ++listed;
      touching += static_cast<std::uint32_t>(dx * dx + dy * dy < reach * reach);
    }
    flush();
    for (const auto* walls : {&neighbors_.bottom_pairs(), &neighbors_.top_pairs()}) {
      const auto [wall_begin, wall_end] = parallel::block_of(walls->size(), members, t);
      for (std::size_t k = wall_begin; k < wall_end; ++k) work[walls->first[k] / kDissipationBlock] += 1.0 + kTouchingCost;
    }
  }

  /// Pairs between the member's own grains shorter than this, between two mixed pairs, stay in
  /// one mixed range (Segment::mixed): a few pairs cost less tested than another run's start.
  static constexpr std::uint32_t kMixedGap = 64;

  /// Chunk c's part of the members' lists: the pairs of the c-th of equal ranges of the list,
  /// each into the segment from[c] of the member of each of its grains, in list order. So every
  /// pair is read once (the chunks of a list build sit mostly in the core that searched them)
  /// and a member's list is its segments in chunk order. Consecutive pairs of the same members
  /// go as one run, copied at once. Each member had read the whole list, a pair at a time: at
  /// N = 4000 on two threads 17-20 us a list build, 12.3 us sorted a pair at a time, 9.6 us by
  /// runs; at N = 64,000 443-456 us, now 355-394 (docs/performance.md, "Session 18").
  void sort_member_pairs(std::size_t c, std::size_t chunks) const {
    const auto& gg = neighbors_.grain_pairs();
    const std::uint8_t* owner = split_.owner.data();
    std::array<Segment*, parallel::ThreadTeam::kMaxSize> into{};
    for (std::size_t u = 0; u < split_.member.size(); ++u) {
      into[u] = &split_.member[u].from[c];
      into[u]->clear();
    }
    const auto [begin, end] = parallel::block_of(gg.size(), chunks, c);
    if (begin >= end) return;
    const auto owners_of = [&](std::size_t k) {
      return std::pair{owner[gg.first[k] / kDissipationBlock], owner[gg.second[k] / kDissipationBlock]};
    };
    std::size_t run = begin;
    // Plain variables, not a structured binding: C++20 lets a lambda capture a binding, but
    // clang 14 (the sanitizer build) does not.
    std::uint8_t run_i = owners_of(begin).first, run_j = owners_of(begin).second;
    const auto flush = [&](std::size_t until) {
      if (run_i == run_j) {
        into[run_i]->append(gg, run, until, false);
      } else {
        into[run_i]->append(gg, run, until, true);
        into[run_i]->shared += until - run;
        into[run_j]->append(gg, run, until, true);
      }
    };
    for (std::size_t k = begin + 1; k < end; ++k) {
      const auto [oi, oj] = owners_of(k);
      if (oi == run_i && oj == run_j) [[likely]] continue;
      flush(k);
      run = k;
      run_i = oi;
      run_j = oj;
    }
    flush(end);
  }

  /// Member t's list from its segments, and the groups its evaluation reads: its own grains',
  /// and those of the other grain of its mixed pairs (its wall pairs are its own grains').
  void fill_member_pairs(std::size_t t) const {
    Member& m = split_.member[t];
    m.shared = 0;
    m.runs.clear();
    // The cuts are multiples of kDissipationBlock, so of kDriftGroup: a member's groups are whole.
    m.reads.assign((geometry_.grain_count() + kDriftGroup - 1) / kDriftGroup, 0);
    m.mixed_reads.assign(m.reads.size(), 0);
    std::fill(m.reads.begin() + split_.cut[t] / kDriftGroup,
              m.reads.begin() + (split_.cut[t + 1] + kDriftGroup - 1) / kDriftGroup, std::uint8_t{1});
    for (const Segment& seg : m.from) {
      m.shared += seg.shared;
      const neighbor::PairIndices& pairs = seg.pairs;
      m.runs.push_back({pairs.first.data(), pairs.second.data(), pairs.size(), seg.mixed});
      for (const auto& [begin, end] : seg.mixed) {
        for (std::uint32_t k = begin; k < end; ++k) {
          m.reads[pairs.first[k] / kDriftGroup] = m.mixed_reads[pairs.first[k] / kDriftGroup] = 1;
          m.reads[pairs.second[k] / kDriftGroup] = m.mixed_reads[pairs.second[k] / kDriftGroup] = 1;
        }
      }
    }
  }

  /// Who makes each grain's state in the force run (Split::drifter), from the grains each
  /// member's evaluation reads, and each member's ranges of grains to make, in order. The
  /// grains go by groups of kDriftGroup: one member makes a whole group.
  void cut_drift(std::size_t n) const {
    Split& sp = split_;
    const std::size_t members = sp.member.size();
    for (Member& m : sp.member) {
      m.drift_first.clear();
      m.drift_then.clear();
      m.seam_first.clear();
      m.seam_then.clear();
    }
    const auto append = [](std::vector<std::pair<std::uint32_t, std::uint32_t>>& ranges, std::uint32_t begin,
                           std::uint32_t end) {
      if (!ranges.empty() && ranges.back().second == begin) {
        ranges.back().second = end;
      } else {
        ranges.emplace_back(begin, end);
      }
    };
    sp.drifter.assign(n, 0);
    for (std::uint32_t begin = 0; begin < n; begin += kDriftGroup) {
      const auto end = static_cast<std::uint32_t>(std::min<std::size_t>(n, begin + kDriftGroup));
      const std::size_t group = begin / kDriftGroup;
      std::size_t t = 0;
      while (!sp.member[t].reads[group]) ++t;  // its owner reads it: t stops there at the latest
      bool read_above = false;
      for (std::size_t u = t + 1; u < members; ++u) read_above = read_above || sp.member[u].reads[group];
      std::fill(sp.drifter.begin() + begin, sp.drifter.begin() + end, static_cast<std::uint8_t>(t));
      append(read_above ? sp.member[t].drift_first : sp.member[t].drift_then, begin, end);
      bool seam = false;
      for (std::size_t u = 0; u < members; ++u) seam = seam || sp.member[u].mixed_reads[group];
      if (seam) append(read_above ? sp.member[t].seam_first : sp.member[t].seam_then, begin, end);
    }
  }
  /// Grains per group of the force run's kick-drift: a group of 8 is one cache line of each of
  /// the state's arrays (at a line-aligned start), so that two members rarely write one line.
  /// By single grains, the grains a member reads of its neighbour's are scattered through
  /// that neighbour's lines and both cores wrote them: 8 % slower at N = 4000 on two threads.
  /// By blocks of 64, a member that reads one grain of nearly every block of a tile (the tiled
  /// bench layers, in tile order, periodic in x) drifts the whole tile.
  static constexpr std::uint32_t kDriftGroup = 8;

  /// A new cut at each list build: the work of each block counted by the members, the cut by
  /// the members' shares, then each member's list made by the member.
  void update_split(const Views& g, std::size_t n) const {
    const std::size_t members = team_->size();
    if (split_.members == members && split_.built == neighbors_.rebuild_count() && split_.cut.back() == n) return;
    Split& sp = split_;
    if (sp.members != members) {
      sp.member.assign(members, Member{});
      sp.share.clear();
      sp.mark = std::make_unique<parallel::ChunkMark[]>(members);
    }
    rebalance_shares();
    sp.members = members;
    sp.built = neighbors_.rebuild_count();
    const std::size_t n_blocks = (n + kDissipationBlock - 1) / kDissipationBlock;
    for (Member& m : sp.member) m.work.assign(n_blocks, 0.0);
    team_->run(members, [&](std::size_t t) noexcept { count_work(g, t, members); });
    sp.work.assign(n_blocks, 0.0);
    for (const Member& m : sp.member)
      for (std::size_t b = 0; b < n_blocks; ++b) sp.work[b] += m.work[b];
    double total = 0.0;
    for (const double w : sp.work) total += w;
    // Member t's blocks start where the work before them reaches its predecessors' shares.
    sp.cut.assign(members + 1, static_cast<std::uint32_t>(n));
    sp.cut[0] = 0;
    sp.owner.assign(n_blocks, 0);
    double before = 0.0, reach = total * sp.share[0];
    std::size_t t = 0;
    for (std::size_t b = 0; b < n_blocks; ++b) {
      while (t + 1 < members && before >= reach) {
        ++t;
        sp.cut[t] = static_cast<std::uint32_t>(b * kDissipationBlock);
        reach += total * sp.share[t];
      }
      sp.owner[b] = static_cast<std::uint8_t>(t);
      before += sp.work[b];
    }
    for (Member& m : sp.member) m.timing = {};  // the new cut's clock starts
    for (std::size_t b = 0; b < n_blocks; ++b) sp.member[sp.owner[b]].timing.modeled_work += sp.work[b];
    for (Member& m : sp.member) m.from.resize(members);
    team_->run(members, [&](std::size_t c) { sort_member_pairs(c, members); });
    team_->run(members, [&](std::size_t u) { fill_member_pairs(u); });
    sp.shared = 0;
    for (const Member& m : sp.member) sp.shared += m.shared;
    cut_drift(n);
  }

  const SceneGeometry& geometry_;
  Law law_;
  const neighbor::VerletList& neighbors_;
  double drag_;                               // η [1/τ]
  parallel::ThreadTeam* team_ = nullptr;      // not owned; nullptr: one thread
  mutable Split split_;
  mutable WallSlots wall_slots_;
  mutable std::vector<double> block_dissipation_;  // one partial sum per line (kLineDoubles)
  mutable std::vector<double> pair_positions_;     // Views::xy, from a cache line's start on
  mutable state::Coords seam_velocity_;            // v_half of the seam groups (evaluate_in_place)
  mutable std::size_t last_shared_ = 0;
  mutable ForceTotals last_;
  mutable bool capture_acceleration_ = false;
  mutable state::Coords captured_;
};

}  // namespace dilatancy::dynamics
