#pragma once
/// Velocity Verlet with the half-step velocity in the force (SPEC §6, STYLE P4): an odeint
/// stepper, a sibling of boost::numeric::odeint::velocity_verlet.
///
/// One step of ẍ = A(q, v, t):
///   v_half = v + ½ a dt
///   q      = q + v_half dt
///   a      = A(q, v_half, t + dt)
///   v      = v_half + ½ a dt
/// odeint's velocity_verlet instead evaluates A(q(t+dt), v(t)), so a velocity-dependent force
/// (the contact dashpot) lags by a whole dt. Here it lags by dt/2: for forces that do not depend
/// on v the two schemes are the same second-order method; with linear damping this one is the
/// leapfrog whose explicit stability limit is ω Δt < 2(sqrt(1+ζ²) − ζ) (SPEC §6,
/// pair_class.hpp: critical_time_step).
///
/// Usage is the same as velocity_verlet's: the system is a callable sys(q, v, a, t) passed with
/// std::ref (odeint takes it by value), the state a std::pair of references to q and v, laid out
/// [x_0..x_{n-1} | y_0..y_{n-1}] (STYLE P3). The acceleration is stored between steps; call
/// reset() whenever the force field changes outside the stepper (STYLE P4).
///
/// On a thread team (set_team, integrator.threads) the two element-wise passes run in chunks,
/// one per member, cut by parallel::grains_of (the force members' blocks when the engine gives
/// them, else equal blocks) over the grain blocks of the engine's layout
/// [x | y | rest]: chunk c updates its block of x, its block of y, and the last chunk the rest
/// (the piston's entries). Each element gets the same operations as in the odeint algebra's
/// loop, so the bits do not depend on the team (threads_test.cpp). set_after_kick adds work to
/// each chunk of the closing kick, on the grains it has just updated (Simulation: the next
/// step's staleness check).
///
/// With a system that runs work in its own team chunks (GranularSystem::evaluate_then), the
/// closing kick of a member's grains is made in the member's force chunk, as soon as their
/// accelerations are complete, and the kick-drift before the forces, on the grains the system
/// gives each chunk (each grain once, in the chunk of the lowest member that reads it, with
/// marks that order a member's reads after the lower members' drifts): one team run a step
/// instead of three, and the force cut, which balances the members' measured times, balances
/// both kicks with them. Both kicks are then made in place when the system keeps what a member
/// reads of the others' grains apart (GranularSystem::evaluate_in_place, without drag); else
/// v_half is kept in a buffer of its own (a member's kick writes v while another member's forces
/// still read the half-step velocities). The operations on every element are the same, so are
/// the bits.
#include <cstddef>
#include <concepts>
#include <cstdint>
#include <type_traits>
#include <utility>
#include <vector>

#include <boost/numeric/odeint/algebra/algebra_dispatcher.hpp>
#include <boost/numeric/odeint/algebra/operations_dispatcher.hpp>
#include <boost/numeric/odeint/stepper/base/algebra_stepper_base.hpp>
#include <boost/numeric/odeint/stepper/stepper_categories.hpp>
#include <boost/numeric/odeint/util/bind.hpp>
#include <boost/numeric/odeint/util/copy.hpp>
#include <boost/numeric/odeint/util/resizer.hpp>
#include <boost/numeric/odeint/util/state_wrapper.hpp>
#include <boost/numeric/odeint/util/unwrap_reference.hpp>

#include "dilatancy/parallel/thread_team.hpp"

namespace dilatancy::dynamics {

namespace odeint = boost::numeric::odeint;

/// Template parameters as odeint's velocity_verlet (Coor, Velocity, Value, Acceleration, Time,
/// TimeSq, Algebra, Operations, Resizer), so the two are interchangeable in integrate_const.
template <class Coor, class Velocity = Coor, class Value = double, class Acceleration = Coor,
          class Time = Value, class TimeSq = Time,
          class Algebra = typename odeint::algebra_dispatcher<Coor>::algebra_type,
          class Operations = typename odeint::operations_dispatcher<Coor>::operations_type,
          class Resizer = odeint::initially_resizer>
class HalfStepVerlet : public odeint::algebra_stepper_base<Algebra, Operations> {
 public:
  using algebra_stepper_base_type = odeint::algebra_stepper_base<Algebra, Operations>;
  using algebra_type = typename algebra_stepper_base_type::algebra_type;
  using operations_type = typename algebra_stepper_base_type::operations_type;

  using coor_type = Coor;
  using velocity_type = Velocity;
  using acceleration_type = Acceleration;
  using state_type = std::pair<coor_type, velocity_type>;
  using deriv_type = std::pair<velocity_type, acceleration_type>;
  using wrapped_acceleration_type = odeint::state_wrapper<acceleration_type>;
  using value_type = Value;
  using time_type = Time;
  using time_square_type = TimeSq;
  using resizer_type = Resizer;
  using stepper_category = odeint::stepper_tag;
  using order_type = unsigned short;

  /// 2 for forces independent of v (then this is velocity Verlet exactly). With a
  /// velocity-dependent force the dt/2 lag leaves an O(dt) term, half velocity_verlet's.
  static constexpr order_type order_value = 2;

  explicit HalfStepVerlet(const algebra_type& algebra = algebra_type())
      : algebra_stepper_base_type(algebra) {}

  [[nodiscard]] order_type order() const noexcept { return order_value; }

  /// One step in place: x = std::pair<coor&, velocity&> (or a pair of values).
  template <class System, class StateInOut>
  void do_step(System system, StateInOut& x, time_type t, time_type dt) {
    do_step_in_place(system, x, t, dt);
  }

  /// The same, for a temporary pair of references, as integrate_const passes it.
  template <class System, class StateInOut>
  void do_step(System system, const StateInOut& x, time_type t, time_type dt) {
    do_step_in_place(system, x, t, dt);
  }

  /// One step out of place: ain is A at (qin, ·) from the previous step; aout receives A at
  /// (qout, v_half). The outputs may alias the inputs (each operation is element-wise, and ain
  /// is last read before aout is written).
  template <class System, class CoorIn, class VelocityIn, class AccelerationIn, class CoorOut,
            class VelocityOut, class AccelerationOut>
  void do_step(System system, const CoorIn& qin, const VelocityIn& vin, const AccelerationIn& ain,
               CoorOut& qout, VelocityOut& vout, AccelerationOut& aout, time_type t,
               time_type dt) {
    const value_type one = static_cast<value_type>(1.0);
    const value_type one_half = static_cast<value_type>(0.5);
    auto& algebra = algebra_stepper_base_type::m_algebra;
    using Sum2 = typename operations_type::template scale_sum2<value_type, time_type>;

    const KickDrift<Sum2> kick_drift{Sum2(one, one_half * dt), Sum2(one, dt)};
    const Sum2 kick(one, one_half * dt);
    typename odeint::unwrap_reference<System>::type& sys = system;
    if (on_team(vout)) {
      do_step_on_team(sys, kick_drift, kick, qin, vin, ain, qout, vout, aout, t, dt);
      return;
    }
    // v_half, then q(t + dt), in one pass over the elements.
    if (is_in_place(qin, vin, qout, vout)) {
      // A system that makes the state it reads range by range (GranularSystem on one thread):
      // the kick-drift goes there, for a state laid out [block | block | rest] (set_team).
      if constexpr (drifts_alone<decltype(sys), CoorOut, VelocityOut, AccelerationOut>) {
        if (block_ > 0 && 2 * block_ <= vout.size()) {
          InPlaceKickDrift<KickDrift<Sum2>, VelocityOut, AccelerationIn, CoorOut> opening{this, kick_drift, &vout,
                                                                                          &ain, &qout};
          if (sys.evaluate_drifted(qout, std::as_const(vout), aout, t + dt, &decltype(opening)::grains, &opening)) {
            kick_in_place(algebra, kick, vout, aout);
            return;
          }
        }
      }
      kick_drift_in_place(algebra, kick_drift, vout, ain, qout);
    } else {
      algebra.for_each5(vout, vin, ain, qout, qin, kick_drift);
    }
    sys(qout, std::as_const(vout), aout, t + dt);  // A(q(t+dt), v_half)
    kick_in_place(algebra, kick, vout, aout);
  }

  /// The step writes its q and v over the ones it starts from (do_step_in_place's call).
  template <class CoorIn, class VelocityIn, class CoorOut, class VelocityOut>
  static bool is_in_place(const CoorIn& qin, const VelocityIn& vin, const CoorOut& qout, const VelocityOut& vout) noexcept {
    return static_cast<const void*>(&vout) == static_cast<const void*>(&vin) &&
           static_cast<const void*>(&qout) == static_cast<const void*>(&qin);
  }

  /// The one-thread passes of a step in place, out of line and each at the start of a 64-byte
  /// line: on the Zen hosts a small hot loop's speed depends on where it sits in the code (up to
  /// 15 % for the closing kick, docs/performance.md, "Session 15"), and here its place does not
  /// move with changes elsewhere in the step. Each takes an array read and written once, so that
  /// the compiler knows input and output are the same (given as two arguments it checks them for
  /// overlap at run time and, finding them equal, takes its scalar loop: 60 % slower at 10⁶).
  template <class Op, class V, class A, class Q>
  [[gnu::noinline, gnu::aligned(64)]] static void kick_drift_in_place(algebra_type& algebra, const Op& op, V& v,
                                                                      const A& a, Q& q) {
    algebra.for_each5(v, v, a, q, q, op);
  }
  template <class Op, class V, class A>
  [[gnu::noinline, gnu::aligned(64)]] static void kick_in_place(algebra_type& algebra, const Op& op, V& v, const A& a) {
    algebra.for_each3(v, v, a, op);
  }

  /// do_step's two kicks and the forces on the team (out of line: the one-thread path's loops
  /// keep their places in the code whatever this path becomes).
  template <class Sys, class KD, class Sum2, class CoorIn, class VelocityIn, class AccelerationIn, class CoorOut,
            class VelocityOut, class AccelerationOut>
  [[gnu::noinline]] void do_step_on_team(Sys& sys, const KD& kick_drift, const Sum2& kick,
                                         const CoorIn& qin, const VelocityIn& vin, const AccelerationIn& ain,
                                         CoorOut& qout, VelocityOut& vout, AccelerationOut& aout, time_type t,
                                         time_type dt) {
    if constexpr (kicks_in_place_in_system<decltype(sys), CoorOut, VelocityOut, AccelerationOut>) {
      // Both kicks in the members' chunks and in place, v_half written over v, when the system
      // can keep what its members read of each other's grains apart (GranularSystem::
      // evaluate_in_place): the buffer below gives each kick's pass one stream more.
      if (is_in_place(qin, vin, qout, vout)) {
        InPlaceKickDrift<KD, VelocityOut, AccelerationIn, CoorOut> opening{this, kick_drift, &vout, &ain, &qout};
        ClosingKick<Sum2, VelocityOut, AccelerationOut> closing{this, kick, &vout, nullptr, &aout};
        if (sys.evaluate_in_place(qout, std::as_const(vout), aout, t + dt, &decltype(closing)::chunk, &closing,
                                  &decltype(opening)::grains, &opening)) {
          update_rest(kick, vout, vout, aout);
          return;
        }
      }
    }
    if constexpr (kicks_in_system<decltype(sys), CoorOut, VelocityOut, AccelerationOut>) {
      // v_half in a buffer of its own, so that a member's closing kick (which writes vout)
      // cannot change a velocity another member's forces still read.
      velocity_type& v_half = v_half_.m_v;
      odeint::adjust_size_by_resizeability(v_half_, vout, typename odeint::is_resizeable<velocity_type>::type());
      ClosingKick<Sum2, VelocityOut, AccelerationOut> closing{this, kick, &vout, &v_half, &aout};
      const auto closing_rest = [&] { update_rest(kick, vout, v_half, aout); };
      if constexpr (drifts_in_system<decltype(sys), CoorOut, VelocityOut, AccelerationOut>) {
        // The kick-drift too in the members' chunks: one team run a step.
        OpeningKickDrift<KD, VelocityIn, AccelerationIn, CoorOut, CoorIn> opening{
            this, kick_drift, &v_half, &vin, &ain, &qout, &qin};
        if (sys.evaluate_then(qout, std::as_const(v_half), aout, t + dt, &decltype(closing)::chunk, &closing,
                              &decltype(opening)::grains, &opening)) {
          closing_rest();
          return;
        }
      }
      for_each_on_team(nullptr, kick_drift, v_half, vin, ain, qout, qin);
      if (sys.evaluate_then(qout, std::as_const(v_half), aout, t + dt, &decltype(closing)::chunk, &closing)) {
        closing_rest();
      } else {
        sys(qout, std::as_const(v_half), aout, t + dt);
        for_each_on_team(after_kick_, kick, vout, v_half, aout);
      }
      return;
    }
    for_each_on_team(nullptr, kick_drift, vout, vin, ain, qout, qin);
    sys(qout, std::as_const(vout), aout, t + dt);
    for_each_on_team(after_kick_, kick, vout, vout, aout);
  }

  /// The element-wise passes on this team from now on (nullptr: the odeint algebra, on the
  /// calling thread), for states laid out [block | block | rest] (see the header comment); the
  /// team must outlive the steps. Any block ≤ size/2 updates every element once, so block
  /// only decides who updates what (a state shorter than 2 blocks takes the algebra's loop).
  void set_team(parallel::ThreadTeam* team, std::size_t block,
                const std::vector<std::uint32_t>* grain_cut = nullptr) noexcept {
    team_ = team;
    block_ = block;
    grain_cut_ = grain_cut;
  }

  /// Work for each team chunk right after its closing kick, given the chunk and its grains
  /// [begin, end): it runs where those grains' new q and v were just written (Simulation: the
  /// next step's staleness check, VerletList::plain_lookahead). Only on the team path.
  using AfterKick = void (*)(void* context, std::size_t chunk, std::size_t begin, std::size_t end) noexcept;
  /// `after` with `context` from now on (nullptr: none); the context must outlive the steps.
  void set_after_kick(AfterKick after, void* context) noexcept {
    after_kick_ = after;
    after_kick_context_ = context;
  }

  /// v_half = v + ½ a dt and then q + v_half dt for one element: the step's first two
  /// updates in one pass over the state (v_half is not read back from memory), with the bits
  /// of two scale_sum2 passes.
  template <class Sum2>
  struct KickDrift {
    Sum2 kick, drift;
    template <class V, class VIn, class A, class Q, class QIn>
    void operator()(V& v, const VIn& v_in, const A& a, Q& q, const QIn& q_in) const {
      kick(v, v_in, a);
      drift(q, q_in, v);
    }
  };

  /// A system that can run work in its own team chunks right after their forces
  /// (GranularSystem::evaluate_then): the closing kick goes there, one team run a step fewer.
  template <class Sys, class Q, class V, class A>
  static constexpr bool kicks_in_system =
      requires(Sys& sys, const Q& q, const V& v, A& a, time_type t, void* context) {
        { sys.evaluate_then(q, v, a, t, static_cast<AfterKick>(nullptr), context) } -> std::convertible_to<bool>;
      };

  /// Work a system's chunk does before its forces, on grains [begin, end) and, with rest, on the
  /// state's entries after the grains' (GranularSystem::BeforeMember).
  using BeforeForces = void (*)(void* context, std::size_t begin, std::size_t end, bool rest) noexcept;
  /// A system that also makes the state it reads in its own chunks, before their forces
  /// (GranularSystem::evaluate_then with a BeforeMember): the kick-drift goes there too.
  template <class Sys, class Q, class V, class A>
  static constexpr bool drifts_in_system =
      requires(Sys& sys, const Q& q, const V& v, A& a, time_type t, void* context) {
        { sys.evaluate_then(q, v, a, t, static_cast<AfterKick>(nullptr), context,
                            static_cast<BeforeForces>(nullptr), context) } -> std::convertible_to<bool>;
      };

  /// A system that makes the state it reads in its own chunks and runs the closing kick there
  /// too, both in place: the kick-drift writes v_half over v, and a member's closing kick v
  /// while other members' forces still run (GranularSystem::evaluate_in_place).
  template <class Sys, class Q, class V, class A>
  static constexpr bool kicks_in_place_in_system =
      requires(Sys& sys, const Q& q, const V& v, A& a, time_type t, void* context) {
        { sys.evaluate_in_place(q, v, a, t, static_cast<AfterKick>(nullptr), context,
                                static_cast<BeforeForces>(nullptr), context) } -> std::convertible_to<bool>;
      };

  /// A system that, on one thread, makes the state it reads itself, range by range, before its
  /// forces (GranularSystem::evaluate_drifted): the in-place kick-drift goes there.
  template <class Sys, class Q, class V, class A>
  static constexpr bool drifts_alone =
      requires(Sys& sys, const Q& q, const V& v, A& a, time_type t, void* context) {
        { sys.evaluate_drifted(q, v, a, t, static_cast<BeforeForces>(nullptr), context) } -> std::convertible_to<bool>;
      };

  /// The one-thread kick-drift in place, for the grains [begin, end) a system gives it and,
  /// with rest, the entries after them: the same operations as kick_drift_in_place.
  template <class Op, class V, class A, class Q>
  struct InPlaceKickDrift {
    const HalfStepVerlet* stepper;
    Op kick_drift;
    V* v;
    const A* a;
    Q* q;
    static void grains(void* context, std::size_t begin, std::size_t end, bool rest) noexcept {
      const auto& self = *static_cast<const InPlaceKickDrift*>(context);
      kick_drift_range(self.kick_drift, *self.v, *self.a, *self.q, begin, end, self.stepper->block_);
      if (rest) self.stepper->update_rest(self.kick_drift, *self.v, *self.v, *self.a, *self.q, *self.q);
    }
  };
  /// kick_drift_in_place for grains [begin, end) of a [block | block | rest] state: each array
  /// passed once, so the compiler knows what it reads and writes is one array (see
  /// kick_drift_in_place), out of line and at a line's start like it.
  template <class Op, class V, class A, class Q>
  [[gnu::noinline, gnu::aligned(64)]] static void kick_drift_range(const Op& op, V& v, const A& a, Q& q,
                                                                   std::size_t begin, std::size_t end,
                                                                   std::size_t block) {
    for (std::size_t i = begin; i < end; ++i) op(v[i], v[i], a[i], q[i], q[i]);
    for (std::size_t i = block + begin; i < block + end; ++i) op(v[i], v[i], a[i], q[i], q[i]);
  }

  /// The kick-drift v_half = v + ½ a dt, q + v_half dt of grains [begin, end) (their x and y
  /// blocks) and, with rest, of the entries after them: what for_each_on_team does for a
  /// chunk, called by the system's chunks on the grains it gives them.
  template <class Op, class VIn, class AIn, class QOut, class QIn>
  struct OpeningKickDrift {
    const HalfStepVerlet* stepper;
    Op kick_drift;
    velocity_type* v_half;
    const VIn* v_in;
    const AIn* a_in;
    QOut* q_out;
    const QIn* q_in;
    static void grains(void* context, std::size_t begin, std::size_t end, bool rest) noexcept {
      const auto& self = *static_cast<const OpeningKickDrift*>(context);
      self.stepper->update_grains(self.kick_drift, begin, end, *self.v_half, *self.v_in, *self.a_in, *self.q_out,
                                  *self.q_in);
      if (rest) self.stepper->update_rest(self.kick_drift, *self.v_half, *self.v_in, *self.a_in, *self.q_out, *self.q_in);
    }
  };

  /// The closing kick v = v_half + ½ a dt of one chunk's grains (their x and y blocks), then
  /// after_kick: what for_each_on_team does for that chunk, called by the system's chunk. In
  /// place without v_half (evaluate_in_place): v = v + ½ a dt, each array passed once, as in
  /// kick_drift_range.
  template <class Sum2, class V, class A>
  struct ClosingKick {
    const HalfStepVerlet* stepper;
    Sum2 kick;
    V* v;
    const velocity_type* v_half;  // nullptr: in place
    const A* a;
    static void chunk(void* context, std::size_t c, std::size_t begin, std::size_t end) noexcept {
      const auto& self = *static_cast<const ClosingKick*>(context);
      if (self.v_half == nullptr) {
        kick_range(self.kick, *self.v, *self.a, begin, end, self.stepper->block_);
      } else {
        self.stepper->update_grains(self.kick, begin, end, *self.v, *self.v_half, *self.a);
      }
      if (self.stepper->after_kick_ != nullptr) self.stepper->after_kick_(self.stepper->after_kick_context_, c, begin, end);
    }
  };
  template <class Op, class V, class A>
  [[gnu::noinline, gnu::aligned(64)]] static void kick_range(const Op& op, V& v, const A& a, std::size_t begin,
                                                             std::size_t end, std::size_t block) {
    for (std::size_t i = begin; i < end; ++i) op(v[i], v[i], a[i]);
    for (std::size_t i = block + begin; i < block + end; ++i) op(v[i], v[i], a[i]);
  }

  template <class StateIn>
  void adjust_size(const StateIn& x) {
    if (resize_impl(x)) first_call_ = true;
  }

  /// Forget the stored acceleration: the next do_step evaluates it afresh.
  void reset() noexcept { first_call_ = true; }

  /// Take `ain` as the acceleration of the state the next do_step starts from.
  template <class AccelerationIn>
  void initialize(const AccelerationIn& ain) {
    resizer_.adjust_size(ain, odeint::detail::bind(
                                  &HalfStepVerlet::template resize_impl<AccelerationIn>,
                                  odeint::detail::ref(*this), odeint::detail::_1));
    odeint::copy(ain, a_.m_v);
    first_call_ = false;
  }

  /// Evaluate the acceleration sys(qin, vin, a, t) of the state the next do_step starts from.
  template <class System, class CoorIn, class VelocityIn>
  void initialize(System system, const CoorIn& qin, const VelocityIn& vin, time_type t) {
    resizer_.adjust_size(qin, odeint::detail::bind(&HalfStepVerlet::template resize_impl<CoorIn>,
                                                   odeint::detail::ref(*this),
                                                   odeint::detail::_1));
    initialize_acc(system, qin, vin, t);
  }

  [[nodiscard]] bool is_initialized() const noexcept { return !first_call_; }
  /// The stored acceleration of the state the next do_step starts from (when initialized).
  [[nodiscard]] const acceleration_type& acceleration() const noexcept { return a_.m_v; }

 private:
  template <class System, class CoorIn, class VelocityIn>
  void initialize_acc(System system, const CoorIn& qin, const VelocityIn& vin, time_type t) {
    typename odeint::unwrap_reference<System>::type& sys = system;
    sys(qin, vin, a_.m_v, t);
    first_call_ = false;
  }

  template <class System, class StateInOut>
  void do_step_in_place(System system, StateInOut& x, time_type t, time_type dt) {
    using state_in_type = typename odeint::unwrap_reference<StateInOut>::type;
    using coor_in_type =
        typename odeint::unwrap_reference<typename state_in_type::first_type>::type;
    using velocity_in_type =
        typename odeint::unwrap_reference<typename state_in_type::second_type>::type;
    using xyz_type = std::remove_reference_t<coor_in_type>;

    state_in_type& state = x;
    coor_in_type& q = state.first;
    velocity_in_type& v = state.second;

    const bool resized = resizer_.adjust_size(
        q, odeint::detail::bind(&HalfStepVerlet::template resize_impl<xyz_type>,
                                odeint::detail::ref(*this), odeint::detail::_1));
    if (resized || first_call_) {
      initialize_acc(system, q, v, t);
    }
    // One acceleration buffer is enough: a(t) is last read to form v_half, before a(t+dt) is
    // written (velocity_verlet keeps two because it needs both for its velocity update).
    do_step(system, q, v, a_.m_v, q, v, a_.m_v, t, dt);
  }

  template <class State>
  [[nodiscard]] bool on_team(const State& x) const noexcept {
    return team_ != nullptr && team_->size() > 1 && 2 * block_ <= x.size();
  }

  /// op(x_0[i], x_1[i], …) for every element i, in the team's chunks; then after(chunk, its
  /// grains) in each chunk, when given.
  template <class Op, class First, class... Rest>
  void for_each_on_team(AfterKick after, const Op& op, First& first, Rest&... rest) const {
    const std::size_t block = block_, chunks = team_->size();
    void* const context = after_kick_context_;
    team_->run(chunks, [&](std::size_t c) {
      const auto [begin, end] = parallel::grains_of(grain_cut_, block, chunks, c);
      update_grains(op, begin, end, first, rest...);
      if (c + 1 == chunks) update_rest(op, first, rest...);
      if (after != nullptr) after(context, c, begin, end);
    });
  }

  /// op(x_0[i], x_1[i], …) for the grains [begin, end): their entries in the x block and in the
  /// y block of the layout (one team chunk's grains).
  template <class Op, class First, class... Rest>
  void update_grains(const Op& op, std::size_t begin, std::size_t end, First& first, Rest&... rest) const {
    for (std::size_t i = begin; i < end; ++i) op(first[i], rest[i]...);
    for (std::size_t i = block_ + begin; i < block_ + end; ++i) op(first[i], rest[i]...);
  }

  /// op(x_0[i], x_1[i], …) for the entries after the two grain blocks (the piston's).
  template <class Op, class First, class... Rest>
  void update_rest(const Op& op, First& first, Rest&... rest) const {
    for (std::size_t i = 2 * block_; i < first.size(); ++i) op(first[i], rest[i]...);
  }

  template <class StateIn>
  bool resize_impl(const StateIn& x) {
    return odeint::adjust_size_by_resizeability(
        a_, x, typename odeint::is_resizeable<acceleration_type>::type());
  }

  resizer_type resizer_;
  parallel::ThreadTeam* team_ = nullptr;  // not owned; nullptr: one thread
  std::size_t block_ = 0;                 // the grain count of the state's layout
  const std::vector<std::uint32_t>* grain_cut_ = nullptr;  // not owned: the chunks' grains
  AfterKick after_kick_ = nullptr;
  void* after_kick_context_ = nullptr;  // not owned
  bool first_call_ = true;
  wrapped_acceleration_type a_;
  odeint::state_wrapper<velocity_type> v_half_;  // team runs whose system kicks in its chunks only
};

}  // namespace dilatancy::dynamics
