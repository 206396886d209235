#pragma once
/// One readable loop step (STYLE P5) over grains and piston: neighbour check, one stepper
/// step, and the energy account the balance needs. Phases (preparation, shear) change the
/// scene's constants between steps and call forces_changed().
///
/// Threads (integrator.threads): set_threads(T) gives the step a persistent team of T threads,
/// shared by the force evaluation (granular_system.hpp), the staleness check and the
/// neighbour search at a list rebuild (verlet_list.hpp), and HalfStepVerlet's element-wise
/// updates. The force evaluation cuts the grains into index blocks balanced by work, one per
/// thread, and the element-wise loops follow that cut (parallel::grains_of); with the grains in
/// cell order (below) a block is a slab of the layer, so each thread mostly touches its own
/// cache lines. The piston, the CVODE sub-steps, the energy account and
/// odeint's velocity_verlet stay on the calling thread. Each part keeps the order of its sums,
/// so a run is the same bit for bit with any T (docs/performance.md, "Two threads").
/// On a team with HalfStepVerlet, the staleness check's pass over the grains is made ahead:
/// each chunk of the closing kick computes, for the grains it has just kicked, their largest
/// look-ahead displacement (VerletList::plain_lookahead), and the next step's check merges
/// those instead of making a team run of its own (a hand-off between the cores costs about
/// as much as the pass, docs/performance.md, "Session 9"). The merge gives the pass's answer
/// exactly, for any cut. It is used only by the step right after, and only if nothing was
/// changed in between: positions() and velocities() (non-const), restore_order,
/// rebuild_neighbors_at and set_threads drop it (it depends on the grains' q and v and the
/// lists alone, not on the forces or the box). A reference taken from positions() or
/// velocities() is therefore good until the next step() (a sort renumbers the grains then
/// too): write through a fresh one.
///
/// Spatial order (integrator.sort_every = K, set_sort_every): at the first list rebuild and
/// then at every K-th, the grains are renumbered in the order the cell list walks its cells
/// (counting sort by cell, ascending index within a cell), so that the grains of neighbouring
/// cells are neighbours in q, v, a and the radii, and a sweep of the force loop touches a few
/// cache lines instead of every one (docs/performance.md, "Spatial order"). Everything per
/// grain is permuted together: both blocks of q and v (the piston's entries stay last), the
/// stepper's stored acceleration, and geometry().grains; original_id(k) gives the grain id,
/// in the order the Simulation was constructed with, of internal index k. Positions(),
/// velocities() and geometry() are in internal order (what the loop and the observers sum
/// over: sums over grains change in their last bits with the order, the physics does not);
/// anything a user sees per grain goes through original_order() (files, snapshots, prepared
/// states). Only a stepper whose stored acceleration can be read and set (HalfStepVerlet) is
/// sorted; for odeint's velocity_verlet set_sort_every is ignored, since a reset() would
/// re-evaluate its lagged acceleration at the current velocity and change the trajectory.
/// The order is a function of the positions only, so the run stays bitwise independent of
/// the thread count; a checkpoint stores the internal state with original_ids() and
/// rebuilds_until_sort(), and restore_order() puts a fresh Simulation back in that order.
///
/// Timing (for `dilatancy-sim bench` only): the third template parameter is NoStepTiming for
/// every real run, which compiles to the plain step; StepTiming adds clock reads around the
/// neighbour check, the rebuild, and each force evaluation (a wrapper around the system handed
/// to the stepper), so the bench can split a step into forces / neighbours / integration.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/dynamics/granular_system.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"
#include "dilatancy/parallel/thread_team.hpp"
#include "dilatancy/piston/cvode_piston.hpp"

namespace dilatancy::dynamics {

/// ∫ power dt since the account was opened, accumulated once per step from the force
/// evaluation of that step (SPEC §3 energy balance).
struct EnergyAccount {
  double work_drive = 0.0;               // ∫ −U F_x dt
  double work_load = 0.0;                // ∫ −P Lx Ẏ dt
  double dissipated_grain_grain = 0.0;   // ∫ Σ (γ/2) v_n² dt, grain pairs
  double dissipated_grain_wall = 0.0;    // … grain–wall-disk pairs
  double dissipated_drag = 0.0;          // ∫ η m v² dt (preparation only)
  [[nodiscard]] double net_input() const noexcept {
    return work_drive + work_load - dissipated_grain_grain - dissipated_grain_wall -
           dissipated_drag;
  }
};

/// The default: no timing, no clock reads, the step as it always was.
struct NoStepTiming {
  static constexpr bool enabled = false;
};

/// Accumulated wall time of the parts of Simulation::step [s], since construction or reset().
/// stepping is the whole do_step (forces included); integration = stepping − forces.
struct StepTiming {
  static constexpr bool enabled = true;
  using clock = std::chrono::steady_clock;
  double neighbor_check = 0.0;    // is_stale_for_next_step
  double neighbor_rebuild = 0.0;  // wrap + rebuild when stale
  double stepping = 0.0;          // stepper do_step, force evaluations included
  double forces = 0.0;            // inside GranularSystem::operator()
  double bookkeeping = 0.0;       // step count, time, energy account
  std::int64_t steps = 0, rebuilds = 0, force_evaluations = 0;
  void reset() noexcept { *this = StepTiming{}; }
  [[nodiscard]] static double seconds(clock::time_point a, clock::time_point b) noexcept {
    return std::chrono::duration<double>(b - a).count();
  }
};

/// The system as the stepper sees it, with a clock around each evaluation (StepTiming only).
template <class System>
struct TimedSystem {
  const System* system;
  StepTiming* timing;
  template <class Q, class V, class A>
  void operator()(const Q& q, const V& v, A& a, double t) const {
    timed([&] {
      (*system)(q, v, a, t);
      return true;
    });
  }
  /// The same for System::evaluate_then: on a team the forces' time includes the work made in
  /// the members' chunks before and after them (the kick-drift and the closing kick).
  template <class Q, class V, class A, class... Hooks>
  bool evaluate_then(const Q& q, const V& v, A& a, double t, Hooks... hooks) const
    requires requires { system->evaluate_then(q, v, a, t, hooks...); }
  {
    return timed([&] { return system->evaluate_then(q, v, a, t, hooks...); });
  }
  /// The same for System::evaluate_in_place (on a team, both kicks in place).
  template <class Q, class V, class A, class... Hooks>
  bool evaluate_in_place(const Q& q, const V& v, A& a, double t, Hooks... hooks) const
    requires requires { system->evaluate_in_place(q, v, a, t, hooks...); }
  {
    return timed([&] { return system->evaluate_in_place(q, v, a, t, hooks...); });
  }
  /// The same for System::evaluate_drifted (one thread): the forces' time includes the kick-drift.
  template <class Q, class V, class A, class... Hooks>
  bool evaluate_drifted(const Q& q, const V& v, A& a, double t, Hooks... hooks) const
    requires requires { system->evaluate_drifted(q, v, a, t, hooks...); }
  {
    return timed([&] { return system->evaluate_drifted(q, v, a, t, hooks...); });
  }

 private:
  /// evaluation() timed as one force evaluation when it made one (returned true).
  template <class Evaluation>
  bool timed(Evaluation evaluation) const {
    const auto start = StepTiming::clock::now();
    if (!evaluation()) return false;
    timing->forces += StepTiming::seconds(start, StepTiming::clock::now());
    ++timing->force_evaluations;
    return true;
  }
};

template <contact::NormalLaw Law, class Stepper, class Timing = NoStepTiming>
class Simulation {
 public:
  /// q, v of length geometry.state_size(); t0 the time of that state, step0 its step number.
  Simulation(SceneGeometry geometry, Law law, double dt, double skin, state::Coords q,
             state::Coords v, double t0 = 0.0, std::int64_t step0 = 0)
      : geometry_(std::move(geometry)),
        neighbors_(skin),
        system_(geometry_, law, neighbors_, 0.0),
        q_(std::move(q)),
        v_(std::move(v)),
        dt_(dt),
        t0_(t0),
        step0_(step0),
        step_(step0),
        t_(t0) {}
  Simulation(const Simulation&) = delete;  // the system refers to our geometry and lists
  Simulation& operator=(const Simulation&) = delete;

  void step() {
    [[maybe_unused]] const auto t_start = stamp();
    const bool piston = geometry_.has_piston();
    const double X = piston ? q_[geometry_.piston_x_index()] : 0.0;
    const double Y = piston ? q_[geometry_.piston_y_index()] : 0.0;
    const double X_next = piston ? X + v_[geometry_.piston_x_index()] * dt_ : 0.0;
    const double Y_next = piston ? Y + v_[geometry_.piston_y_index()] * dt_ : 0.0;
    const std::optional<neighbor::VerletList::PlainLookahead> ahead = take_lookahead();
    if (neighbors_.is_stale_for_next_step(q_, v_, dt_, X_next, Y_next, ahead ? &*ahead : nullptr)) {
      [[maybe_unused]] const auto t_stale = stamp();
      rebuild_neighbors();
      if constexpr (Timing::enabled) {
        const auto t_built = StepTiming::clock::now();
        timing_.neighbor_check += StepTiming::seconds(t_start, t_stale);
        timing_.neighbor_rebuild += StepTiming::seconds(t_stale, t_built);
        ++timing_.rebuilds;
      }
    } else if constexpr (Timing::enabled) {
      timing_.neighbor_check += StepTiming::seconds(t_start, StepTiming::clock::now());
    }
    // SUNDIALS piston (partitioned, docs/numerics.md): CVODE takes Y over the step with the
    // grains moving on the straight path of this grain step (cvode_piston.hpp); the stepper
    // then drifts Y at exactly (Y_{n+1} − Y_n)/Δt, so the grains see the new piston line and
    // the load's work is exact, and Ẏ is CVODE's.
    std::optional<piston::PistonState> piston_next;
    if (cvode_) {
      // Each sub-step starts from the engine's own (t, Y, Ẏ): t from the step count, not from
      // CVODE's previous stop time (t + Δt summed), so a resumed run, whose t comes from the
      // step count too, repeats the same sub-steps bit for bit.
      cvode_->set_state({t_, Y, v_[geometry_.piston_y_index()]});
      const piston::TopRowForce<Law> force(geometry_, system_.law(), neighbors_, q_, grain_path_velocity(), t_);
      piston_next = cvode_->advance(t_ + dt_, force);
      v_[geometry_.piston_y_index()] = (piston_next->y - Y) / dt_;
    }
    [[maybe_unused]] const auto t_step = stamp();
    ++kick_token_;  // the closing kick's chunks stamp their look-ahead with it
    if constexpr (Timing::enabled) {
      stepper_.do_step(TimedSystem<GranularSystem<Law>>{&system_, &timing_},
                       std::make_pair(std::ref(q_), std::ref(v_)), t_, dt_);
    } else {
      stepper_.do_step(std::ref(system_), std::make_pair(std::ref(q_), std::ref(v_)), t_, dt_);
    }
    [[maybe_unused]] const auto t_stepped = stamp();
    lookahead_ready_ = true;  // the grains' q and v are the ones the chunks looked at
    if (piston_next) {
      q_[geometry_.piston_y_index()] = piston_next->y;
      v_[geometry_.piston_y_index()] = piston_next->y_dot;
    }
    ++step_;
    // From the step count, not by summing dt: no drift, and the same t after a resume.
    t_ = t0_ + static_cast<double>(step_ - step0_) * dt_;
    const ForceTotals& f = system_.last_totals();
    account_.work_drive += f.power_drive * dt_;
    account_.work_load += f.power_load * dt_;
    account_.dissipated_grain_grain += f.dissipation_grain_grain * dt_;
    account_.dissipated_grain_wall += f.dissipation_grain_wall * dt_;
    account_.dissipated_drag += f.drag_power * dt_;
    if constexpr (Timing::enabled) {
      timing_.stepping += StepTiming::seconds(t_step, t_stepped);
      timing_.bookkeeping += StepTiming::seconds(t_stepped, StepTiming::clock::now());
      ++timing_.steps;
    }
  }

  /// Wraps the grains into [0, Lx), puts them in cell order when a sort is due (see the
  /// header comment), and rebuilds the lists at the current positions.
  void rebuild_neighbors() {
    const std::size_t n = geometry_.grain_count();
    // Only what moves is stored: a store to every x would make each line of them this core's
    // (on a team, the other member's grains' lines too; 131 → 29 µs a build at N = 64,000).
    // wrap returns x itself when it is in [0, Lx), so the bits are those of storing all.
    for (std::size_t i = 0; i < n; ++i) {
      const double wrapped = geometry_.box.wrap(q_[i]);
      if (!(wrapped == q_[i])) q_[i] = wrapped;
    }
    if (sort_every_ > 0) {
      if (rebuilds_until_sort_ == 0) {
        sort_by_cell();
        rebuilds_until_sort_ = sort_every_ - 1;
      } else {
        --rebuilds_until_sort_;
      }
    }
    const bool piston = geometry_.has_piston();
    neighbors_.rebuild(q_, geometry_.grains, geometry_.box, geometry_.bottom, geometry_.top,
                       piston ? q_[geometry_.piston_x_index()] : 0.0,
                       piston ? q_[geometry_.piston_y_index()] : 0.0);
  }

  /// Rebuilds the lists exactly as they were built at `positions` (a checkpoint's), so that a
  /// resumed run sums its forces in the same order as the uninterrupted one.
  void rebuild_neighbors_at(const state::Coords& positions, double piston_x, double piston_y) {
    lookahead_ready_ = false;
    neighbors_.rebuild(positions, geometry_.grains, geometry_.box, geometry_.bottom,
                       geometry_.top, piston_x, piston_y);
  }

  /// Renumber the grains into cell order at the first list rebuild from now on and at every
  /// `every`-th after it (0: never; the order reached so far stays). Ignored (sorting stays off)
  /// for a stepper without a readable stored acceleration (see the header comment).
  void set_sort_every(std::int64_t every) {
    if (every < 0) throw core::ConfigError("integrator.sort_every = " + std::to_string(every) + ": expected an integer >= 0");
    if constexpr (kCanSort) {
      sort_every_ = every;
      rebuilds_until_sort_ = 0;
    }
  }
  [[nodiscard]] std::int64_t sort_every() const noexcept { return sort_every_; }
  /// Rebuilds left before the next sort (0: the next rebuild sorts): for the checkpoint.
  [[nodiscard]] std::int64_t rebuilds_until_sort() const noexcept { return rebuilds_until_sort_; }

  /// Internal index k holds the grain constructed as original_id(k).
  [[nodiscard]] std::size_t original_id(std::size_t k) const noexcept {
    return original_id_.empty() ? k : original_id_[k];
  }
  /// original_id(k) for every k (empty: never sorted, the identity).
  [[nodiscard]] const std::vector<std::uint32_t>& original_ids() const noexcept { return original_id_; }

  /// A copy of a per-grain state vector (q, v, a: x block, y block, then the piston's
  /// entries) in original grain order.
  [[nodiscard]] state::Coords original_order(const state::Coords& internal) const {
    if (original_id_.empty()) return internal;
    const std::size_t n = geometry_.grain_count();
    state::Coords out = internal;
    for (std::size_t k = 0; k < n; ++k) {
      out[original_id_[k]] = internal[k];
      out[n + original_id_[k]] = internal[n + k];
    }
    return out;
  }
  [[nodiscard]] state::Coords original_positions() const { return original_order(q_); }
  [[nodiscard]] state::Coords original_velocities() const { return original_order(v_); }

  /// Resume: put a Simulation that was constructed in original order into the internal order
  /// a checkpoint recorded (ids = its original_ids(), empty: never sorted), with that many
  /// rebuilds left before the next sort. Permutes the grains' constants (and q, v, which the
  /// caller then overwrites with the checkpoint's); call before restore_acceleration().
  void restore_order(const std::vector<std::uint32_t>& ids, std::int64_t rebuilds_until_sort) {
    lookahead_ready_ = false;
    const std::size_t n = geometry_.grain_count();
    if (!original_id_.empty())
      throw core::ConfigError("restore_order: the grains were already renumbered");
    if (!ids.empty()) {
      if (ids.size() != n)
        throw core::ConfigError("grain order holds " + std::to_string(ids.size()) + " ids: expected " +
                                std::to_string(n) + " (one per grain)");
      std::vector<bool> seen(n, false);
      for (const std::uint32_t id : ids) {
        if (id >= n || seen[id])
          throw core::ConfigError("grain order: id " + std::to_string(id) + " is out of range or repeated: "
                                  "expected a permutation of 0 … " + std::to_string(n - 1));
        seen[id] = true;
      }
      permute(ids);
    }
    if (rebuilds_until_sort < 0 || (sort_every_ > 0 && rebuilds_until_sort >= sort_every_))
      throw core::ConfigError("rebuilds until the next sort = " + std::to_string(rebuilds_until_sort) +
                              ": expected an integer in [0, integrator.sort_every)");
    rebuilds_until_sort_ = sort_every_ > 0 ? rebuilds_until_sort : 0;
  }

  /// Resume: continue counting from a checkpoint's step (t follows from it).
  void set_step(std::int64_t step) noexcept {
    step_ = step;
    t_ = t0_ + static_cast<double>(step_ - step0_) * dt_;
  }

  /// Integrates the piston's Y with SUNDIALS CVODE from now on (piston.integrator = "sundials").
  /// Needs a free piston; the solver is created once, here, from the current (t, Y, Ẏ). With
  /// the restart-per-step policy that state is all a checkpoint needs, so after a resume call
  /// this again and the run continues bitwise as it would have.
  void use_cvode_piston(const piston::CvodeOptions& options = {}) {
    if (!geometry_.has_piston() || !geometry_.piston_free)
      throw core::ConfigError("piston.integrator = \"sundials\" needs a free piston "
                              "(walls.top = true, piston.motion = \"free\")");
    geometry_.piston_external = true;
    const std::size_t iy = geometry_.piston_y_index();
    cvode_ = std::make_unique<piston::CvodePiston>(
        piston::PistonParameters{geometry_.piston_mass, geometry_.piston_load, geometry_.g,
                                 system_.drag()},
        piston::PistonState{t_, q_[iy], v_[iy]}, options);
    // No stepper reset: after a resume the stepper holds the checkpoint's acceleration, whose
    // piston entry is already 0 (the system leaves an external piston alone); a phase change
    // that needs a reset makes it itself (set_drag, forces_changed).
  }
  [[nodiscard]] bool uses_cvode_piston() const noexcept { return cvode_ != nullptr; }

  /// The global drag η on grains and piston (preparation), kept in step with the CVODE piston.
  void set_drag(double drag) {
    system_.set_drag(drag);
    if (cvode_)
      cvode_->set_parameters({geometry_.piston_mass, geometry_.piston_load, geometry_.g, drag});
    stepper_.reset();
  }

  /// The step on `threads` threads from now on (1 … ThreadTeam::kMaxSize, core::ConfigError
  /// otherwise); the team is made here, once, not per step. The results do not change.
  void set_threads(std::size_t threads) {
    std::unique_ptr<parallel::ThreadTeam> team =
        threads == 1 ? nullptr : std::make_unique<parallel::ThreadTeam>(threads);
    system_.set_team(team.get());
    // The element-wise passes follow the force evaluation's cut of the grains.
    const std::vector<std::uint32_t>* cut = &system_.grain_cut();
    neighbors_.set_team(team.get(), cut);
    if constexpr (requires { stepper_.set_team(team.get(), std::size_t{0}, cut); })
      stepper_.set_team(team.get(), geometry_.grain_count(), cut);
    // On a team, the next step's staleness check makes its pass over the grains in the
    // closing kick's chunks (lookahead_after_kick); one thread has no hand-off to save.
    if constexpr (requires { stepper_.set_after_kick(nullptr, nullptr); })
      stepper_.set_after_kick(team ? &Simulation::lookahead_after_kick : nullptr, this);
    lookahead_ready_ = false;
    team_ = std::move(team);  // the old team ends here, after nobody refers to it
  }
  [[nodiscard]] std::size_t threads() const noexcept { return team_ ? team_->size() : 1; }

  /// here() on the calling thread and, on a team, there() on another thread at the same time
  /// (one team run of two chunks); on one thread one after the other. For the independent parts
  /// of a sample, which only read the state: each part computes what it computes on one thread,
  /// in the same order, so the bits do not depend on the team. An exception from either is
  /// rethrown here once both have finished.
  template <class Here, class There>
  void at_once(Here&& here, There&& there) {
    if (!team_) {
      here();
      there();
      return;
    }
    team_->run(2, [&](std::size_t c) {
      if (c == 0) {
        here();
      } else {
        there();
      }
    });
  }

  /// After changing gravity, load, drag, piston motion or velocities outside the stepper.
  void forces_changed() { stepper_.reset(); }
  /// Resume: the stepper's stored acceleration from a checkpoint.
  void restore_acceleration(const state::Coords& a) { stepper_.initialize(a); }

  [[nodiscard]] SceneGeometry& geometry() noexcept { return geometry_; }
  [[nodiscard]] const SceneGeometry& geometry() const noexcept { return geometry_; }
  [[nodiscard]] GranularSystem<Law>& system() noexcept { return system_; }
  [[nodiscard]] const GranularSystem<Law>& system() const noexcept { return system_; }
  [[nodiscard]] const neighbor::VerletList& neighbors() const noexcept { return neighbors_; }
  // The grains' q and v are what the last step's look-ahead looked at (a function of them and
  // of the lists alone): their non-const accessors drop it, and the next check makes its own pass.
  [[nodiscard]] state::Coords& positions() noexcept {
    lookahead_ready_ = false;
    return q_;
  }
  [[nodiscard]] state::Coords& velocities() noexcept {
    lookahead_ready_ = false;
    return v_;
  }
  [[nodiscard]] const state::Coords& positions() const noexcept { return q_; }
  [[nodiscard]] const state::Coords& velocities() const noexcept { return v_; }
  [[nodiscard]] double time() const noexcept { return t_; }
  [[nodiscard]] double dt() const noexcept { return dt_; }
  [[nodiscard]] std::int64_t step_count() const noexcept { return step_; }
  [[nodiscard]] EnergyAccount& account() noexcept { return account_; }
  [[nodiscard]] const EnergyAccount& account() const noexcept { return account_; }
  /// The accumulated times (StepTiming) or an empty tag (NoStepTiming).
  [[nodiscard]] Timing& timing() noexcept { return timing_; }
  [[nodiscard]] const Timing& timing() const noexcept { return timing_; }

 private:
  /// Spatial sorting needs the stepper's stored acceleration (HalfStepVerlet).
  static constexpr bool kCanSort = requires(Stepper& s, const state::Coords& a) {
    s.acceleration();
    s.initialize(a);
  };

  /// Bins the (wrapped) grains with the range the Verlet list uses, so that its own binning
  /// right after finds each cell's grains consecutive and ascending, and renumbers them in
  /// that order.
  void sort_by_cell() {
    const std::size_t n = geometry_.grain_count();
    if (n < 2) return;
    double r_max = 0.0;
    for (const double r : geometry_.grains.radius) r_max = std::max(r_max, r);
    sort_cells_.rebuild(q_, n, geometry_.box, 2.0 * r_max + neighbors_.skin());
    order_.clear();
    for (std::size_t c = 0; c < sort_cells_.cell_count(); ++c) {
      const auto grains = sort_cells_.grains_in(c);
      order_.insert(order_.end(), grains.begin(), grains.end());
    }
    permute(order_);
  }

  /// New index k takes what was at index from[k], for every per-grain array. The old values
  /// are copied to scratch buffers kept between sorts (a vector's copy assignment reuses its
  /// capacity), so only the first sort allocates.
  void permute(const std::vector<std::uint32_t>& from) {
    const std::size_t n = geometry_.grain_count();
    for (state::Coords* x : {&q_, &v_}) {
      scratch_ = *x;
      gather(*x, scratch_, 0, from);
      gather(*x, scratch_, n, from);
    }
    if constexpr (kCanSort) {
      if (stepper_.is_initialized()) {
        const state::Coords& a = stepper_.acceleration();
        scratch_ = a;  // the piston's entries as they are
        gather(scratch_, a, 0, from);
        gather(scratch_, a, n, from);
        stepper_.initialize(scratch_);  // copies into the stepper's own (same-size) buffer
      }
    }
    scratch_ = geometry_.grains.radius;
    gather(geometry_.grains.radius, scratch_, 0, from);
    if (geometry_.grains.species.size() == n) {
      species_scratch_ = geometry_.grains.species;
      gather(geometry_.grains.species, species_scratch_, 0, from);
    }
    if (original_id_.empty()) {
      original_id_.resize(n);
      std::iota(original_id_.begin(), original_id_.end(), 0u);
    }
    id_scratch_ = original_id_;
    gather(original_id_, id_scratch_, 0, from);
  }

  /// values[offset + k] = old[offset + from[k]] for k < from.size(); `old` is not `values`.
  template <class T>
  static void gather(std::vector<T>& values, const std::vector<T>& old, std::size_t offset,
                     const std::vector<std::uint32_t>& from) {
    for (std::size_t k = 0; k < from.size(); ++k) values[offset + k] = old[offset + from[k]];
  }

  /// The grains' velocity along this step's straight path, q_{n+1} = q_n + Δt v_half: the
  /// half-step velocity v_n + ½ a_n Δt of both Verlet schemes. It needs a_n, which only our
  /// HalfStepVerlet exposes; for another stepper the path is q_n + (t − t_n) v_n (first order,
  /// docs/numerics.md).
  const state::Coords& grain_path_velocity() {
    if constexpr (requires { stepper_.acceleration(); }) {
      if (!stepper_.is_initialized()) {
        if constexpr (Timing::enabled)
          stepper_.initialize(TimedSystem<GranularSystem<Law>>{&system_, &timing_}, q_, v_, t_);
        else
          stepper_.initialize(std::ref(system_), q_, v_, t_);
      }
      const auto& a = stepper_.acceleration();
      path_velocity_.resize(v_.size());
      for (std::size_t k = 0; k < v_.size(); ++k) path_velocity_[k] = v_[k] + 0.5 * dt_ * a[k];
      return path_velocity_;
    } else {
      return v_;
    }
  }

  /// HalfStepVerlet::AfterKick: chunk c's part of the next step's staleness check, over the
  /// grains whose q and v it has just written (their lines are in its core's cache).
  static void lookahead_after_kick(void* context, std::size_t chunk, std::size_t begin, std::size_t end) noexcept {
    auto& self = *static_cast<Simulation*>(context);
    self.lookahead_[chunk] = {self.kick_token_, self.neighbors_.plain_lookahead(self.q_, self.v_, self.dt_, begin, end)};
  }

  /// The merged look-ahead of the last step's closing kick, if every chunk of this team made
  /// its part in that kick and nothing has changed the state since (otherwise none); once.
  std::optional<neighbor::VerletList::PlainLookahead> take_lookahead() noexcept {
    const bool ready = lookahead_ready_;
    lookahead_ready_ = false;
    if (!ready || !team_) return std::nullopt;
    neighbor::VerletList::PlainLookahead merged;
    for (std::size_t c = 0; c < team_->size(); ++c) {
      if (lookahead_[c].token != kick_token_) return std::nullopt;  // that kick took another path
      merged.merge(lookahead_[c].part);
    }
    return merged;
  }

  /// A clock reading when timed; nothing (an int the optimiser drops) otherwise.
  static auto stamp() noexcept {
    if constexpr (Timing::enabled)
      return StepTiming::clock::now();
    else
      return 0;
  }

  /// One chunk's look-ahead, on a line of its own (each chunk's thread writes its slot).
  struct alignas(64) LookaheadSlot {
    std::uint64_t token = 0;  // the kick_token_ of the kick that made it
    neighbor::VerletList::PlainLookahead part;
  };

  std::unique_ptr<parallel::ThreadTeam> team_;  // nullptr: one thread
  std::array<LookaheadSlot, parallel::ThreadTeam::kMaxSize> lookahead_{};
  std::uint64_t kick_token_ = 0;  // one more per step
  bool lookahead_ready_ = false;  // lookahead_ describes q_, v_ as they are
  SceneGeometry geometry_;
  neighbor::VerletList neighbors_;
  GranularSystem<Law> system_;
  Stepper stepper_;
  state::Coords q_, v_;
  std::unique_ptr<piston::CvodePiston> cvode_;  // only for piston.integrator = "sundials"
  state::Coords path_velocity_;                 // grain_path_velocity()'s buffer
  std::int64_t sort_every_ = 0;                 // list rebuilds between sorts; 0: off
  std::int64_t rebuilds_until_sort_ = 0;        // 0: the next rebuild sorts
  std::vector<std::uint32_t> original_id_;      // internal index → original grain id (empty: identity)
  neighbor::CellList sort_cells_;               // the binning of the last sort
  std::vector<std::uint32_t> order_;            // its cell order, reused
  std::vector<double> scratch_;                 // permute()'s copy of q, v, a or the radii
  std::vector<std::uint8_t> species_scratch_;   // permute()'s copy of the species
  std::vector<std::uint32_t> id_scratch_;       // permute()'s copy of original_id_
  double dt_;
  double t0_;
  std::int64_t step0_;
  std::int64_t step_;
  double t_;
  EnergyAccount account_;
  [[no_unique_address]] Timing timing_;
};

}  // namespace dilatancy::dynamics
