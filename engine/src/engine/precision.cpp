#include "dilatancy/dynamics/precision.hpp"

#include <algorithm>
#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <boost/numeric/odeint/stepper/symplectic_rkn_sb3a_mclachlan.hpp>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <chrono>
#include <cmath>
#include <ctime>
#include <functional>
#include <optional>
#include <random>
#include <variant>

#include "dilatancy/contact/any_law.hpp"
#include "dilatancy/contact/pair_class.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/precision_systems.hpp"
#include "dilatancy/dynamics/prepare.hpp"
#include "dilatancy/dynamics/run.hpp"
#include "dilatancy/dynamics/simulation.hpp"
#include "dilatancy/io/h5_file.hpp"
#include "dilatancy/piston/cvode_piston.hpp"

namespace dilatancy::dynamics {

namespace {

namespace odeint = boost::numeric::odeint;
using clock = std::chrono::steady_clock;
using core::format_double;
using state::Coords;

using HalfStep = HalfStepVerlet<Coords>;
using OdeintVerlet = odeint::velocity_verlet<Coords>;
using RungeKutta4 = odeint::runge_kutta4<Coords>;
using Dopri5 = odeint::runge_kutta_dopri5<Coords>;
using McLachlan = odeint::symplectic_rkn_sb3a_mclachlan<Coords>;

constexpr const char* kHalfStep = "half_step_verlet";
constexpr const char* kVelocityVerlet = "velocity_verlet";
constexpr const char* kRungeKutta4 = "runge_kutta4";
constexpr const char* kDopri5 = "dopri5";
constexpr const char* kMcLachlan = "mclachlan";

double seconds_since(clock::time_point start) {
  return std::chrono::duration<double>(clock::now() - start).count();
}

/// Process CPU time since `start` [s]: beside the wall time, because the machine may be shared.
double cpu_seconds_since(std::clock_t start) {
  return static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
}

/// Steps of length dt in a time T that is a whole number of them (the plans make it so).
std::int64_t steps_in(double T, double dt) { return std::max<std::int64_t>(1, std::llround(T / dt)); }

/// The least-squares slope of y against x; 0 with fewer than two distinct x.
double least_squares_slope(std::span<const double> x, std::span<const double> y) {
  const std::size_t m = std::min(x.size(), y.size());
  if (m < 2) return 0.0;
  double sx = 0.0, sy = 0.0;
  for (std::size_t k = 0; k < m; ++k) {
    sx += x[k];
    sy += y[k];
  }
  const double mx = sx / static_cast<double>(m), my = sy / static_cast<double>(m);
  double sxx = 0.0, sxy = 0.0;
  for (std::size_t k = 0; k < m; ++k) {
    sxx += (x[k] - mx) * (x[k] - mx);
    sxy += (x[k] - mx) * (y[k] - my);
  }
  return sxx > 0.0 ? sxy / sxx : 0.0;
}

/// sqrt(⟨|r_i(a) − r_i(b)|²⟩) over the grains, minimum image in x [σ1].
double rms_position_difference(const SceneGeometry& g, const Coords& a, const Coords& b) {
  const std::size_t n = g.grain_count();
  if (n == 0) return 0.0;
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = g.box.dx(a[i], b[i]), dy = a[n + i] - b[n + i];
    sum += dx * dx + dy * dy;
  }
  return std::sqrt(sum / static_cast<double>(n));
}

/// max_i |r_i(a) − r_i(b)| over the grains, minimum image in x [σ1].
double position_difference(const SceneGeometry& g, const Coords& a, const Coords& b) {
  const std::size_t n = g.grain_count();
  double worst = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    worst = std::max(worst, std::hypot(g.box.dx(a[i], b[i]), a[n + i] - b[n + i]));
  return worst;
}

double piston_difference(const SceneGeometry& g, const Coords& a, const Coords& b) {
  if (!g.has_piston()) return 0.0;
  return std::abs(a[g.piston_y_index()] - b[g.piston_y_index()]);
}

void require_finite(const Coords& x, const std::string& what) {
  for (const double value : x)
    if (!std::isfinite(value))
      throw core::NumericalError("precision: " + what + " became non-finite (unstable at this step)");
}

/// dopri5 under an absolute tolerance alone (relative 0), built explicitly. Not through
/// odeint's make_controlled(abs, rel, stepper): unless generation_controlled_runge_kutta.hpp is
/// also included, that falls back to a generic factory which calls Controller(abs, rel, stepper)
/// and so builds error_checker(abs) with its default eps_rel = 1e-6 and max_dt = rel, silently;
/// measured here, it capped the two-disk error at ~1e-4 whatever the tolerance.
using ControlledDopri5 = odeint::controlled_runge_kutta<Dopri5>;
ControlledDopri5 controlled_dopri5(double tolerance) {
  return ControlledDopri5(ControlledDopri5::error_checker_type(tolerance, 0.0),
                          ControlledDopri5::step_adjuster_type(), Dopri5{});
}

/// The velocity bound on a dopri5 step: a step moves no grain by more than a quarter of the
/// skin (ensure_neighbors then always finds lists valid for 2 steps after a rebuild).
double step_cap(const Coords& v, std::size_t grains, double skin) {
  double v_max = 0.0;
  for (std::size_t i = 0; i < grains; ++i) v_max = std::max(v_max, std::hypot(v[i], v[grains + i]));
  return v_max > 0.0 ? 0.125 * skin / v_max : 1.0;
}

// ---------------------------------------------------------------------------------------------
// Drivers: one run of one family from (q0, v0) over n steps (or to time T for dopri5). Each
// returns the final positions and its cost; the clock covers the list build and every step.

template <contact::NormalLaw Law>
class Drivers {
 public:
  Drivers(const SceneGeometry& geometry, Law law, double gamma, double skin)
      : geometry_(geometry), law_(law), gamma_(gamma), skin_(skin) {}

  /// HalfStepVerlet or velocity_verlet inside the engine's Simulation (as in a run), with the
  /// SUNDIALS piston when `cvode` is given.
  template <class Stepper>
  TrajectoryResult verlet(const Coords& q0, const Coords& v0, double dt, std::int64_t steps,
                          const piston::CvodeOptions* cvode = nullptr) const {
    TrajectoryResult r;
    const auto start = clock::now();
    const std::clock_t cpu_start = std::clock();
    Simulation<Law, Stepper, StepTiming> sim(geometry_, law_, dt, skin_, q0, v0);
    sim.rebuild_neighbors();
    if (cvode != nullptr) sim.use_cvode_piston(*cvode);
    for (std::int64_t k = 0; k < steps; ++k) sim.step();
    r.wall_seconds = seconds_since(start);
    r.cpu_seconds = cpu_seconds_since(cpu_start);
    r.q = sim.positions();
    require_finite(r.q, "the state");
    r.steps = steps;
    r.force_evaluations = sim.timing().force_evaluations;
    r.rebuilds = static_cast<std::int64_t>(sim.neighbors().rebuild_count());
    r.dt = dt;
    return r;
  }

  TrajectoryResult runge_kutta4(const Coords& q0, const Coords& v0, double dt, std::int64_t steps) const {
    TrajectoryResult r;
    const auto start = clock::now();
    const std::clock_t cpu_start = std::clock();
    StandaloneForces<Law> forces(geometry_, law_, skin_);
    Coords q = q0, v = v0;
    forces.rebuild(q);
    const FirstOrderSystem<Law> system(forces.system(), q.size());
    Coords x = FirstOrderSystem<Law>::join(q, v);
    RungeKutta4 stepper;
    for (std::int64_t k = 0; k < steps; ++k) {
      system.split(x, q, v);
      if (forces.ensure_neighbors(q, v, 2.0 * dt)) std::copy(q.begin(), q.end(), x.begin());
      stepper.do_step(std::ref(system), x, static_cast<double>(k) * dt, dt);
    }
    r.wall_seconds = seconds_since(start);
    r.cpu_seconds = cpu_seconds_since(cpu_start);
    system.split(x, q, v);
    require_finite(q, "the state");
    r.q = q;
    r.steps = steps;
    r.force_evaluations = system.evaluations();
    r.rebuilds = static_cast<std::int64_t>(forces.rebuilds());
    r.dt = dt;
    return r;
  }

  /// Controlled dopri5 (FSAL), stepped like integrate_adaptive with the neighbour check before
  /// each trial step, landing on T exactly; the first trial step is `dt0`.
  TrajectoryResult dopri5(const Coords& q0, const Coords& v0, double tolerance, double T, double dt0) const {
    TrajectoryResult r;
    const auto start = clock::now();
    const std::clock_t cpu_start = std::clock();
    StandaloneForces<Law> forces(geometry_, law_, skin_);
    Coords q = q0, v = v0;
    forces.rebuild(q);
    const FirstOrderSystem<Law> system(forces.system(), q.size());
    Coords x = FirstOrderSystem<Law>::join(q, v);
    auto stepper = controlled_dopri5(tolerance);
    double t = 0.0, h = dt0;
    const std::size_t n = geometry_.grain_count();
    while (T - t > 1e-12 * T) {
      system.split(x, q, v);
      h = std::min({h, T - t, step_cap(v, n, skin_)});
      if (forces.ensure_neighbors(q, v, 2.0 * h)) std::copy(q.begin(), q.end(), x.begin());
      if (stepper.try_step(std::ref(system), x, t, h) == odeint::success)
        ++r.steps;
      else
        ++r.rejected_steps;
      if (r.steps + r.rejected_steps > 50'000'000)
        throw core::NumericalError("precision: dopri5 at tolerance " + format_double(tolerance) +
                                   " took more than 5e7 steps");
    }
    r.wall_seconds = seconds_since(start);
    r.cpu_seconds = cpu_seconds_since(cpu_start);
    system.split(x, q, v);
    require_finite(q, "the state");
    r.q = q;
    r.force_evaluations = system.evaluations();
    r.rebuilds = static_cast<std::int64_t>(forces.rebuilds());
    r.dt = r.steps > 0 ? T / static_cast<double>(r.steps) : 0.0;
    r.tolerance = tolerance;
    return r;
  }

  /// symplectic_rkn_sb3a_mclachlan with the position-only force (γ' = 0 only).
  TrajectoryResult mclachlan(const Coords& q0, const Coords& v0, double dt, std::int64_t steps) const {
    TrajectoryResult r;
    const auto start = clock::now();
    const std::clock_t cpu_start = std::clock();
    StandaloneForces<Law> forces(geometry_, law_, skin_);
    Coords q = q0, v = v0;
    forces.rebuild(q);
    const PositionOnlyForce<Law> force(forces.system(), geometry_, v0, gamma_);
    McLachlan stepper;
    for (std::int64_t k = 0; k < steps; ++k) {
      forces.ensure_neighbors(q, v, 2.0 * dt);
      stepper.do_step(std::ref(force), std::make_pair(std::ref(q), std::ref(v)),
                      static_cast<double>(k) * dt, dt);
    }
    r.wall_seconds = seconds_since(start);
    r.cpu_seconds = cpu_seconds_since(cpu_start);
    require_finite(q, "the state");
    r.q = q;
    r.steps = steps;
    r.force_evaluations = force.evaluations();
    r.rebuilds = static_cast<std::int64_t>(forces.rebuilds());
    r.dt = dt;
    return r;
  }

 private:
  const SceneGeometry& geometry_;
  Law law_;
  double gamma_;
  double skin_;
};

// ---------------------------------------------------------------------------------------------
// Tier 1: two disks head-on.

/// One collision: disks of diameter 1 at x = 5 and 5 + 1 + s0 (touching when the gap s0 has
/// closed), relative speed 1, no gravity or walls. Returns e = (v_2 − v_1) after separation.
struct Collision {
  double restitution = 0.0;
  std::int64_t evaluations = 0;
  std::int64_t steps_in_contact = 0;
  double seconds = 0.0;
};

Collision collide(const std::string& stepper, const contact::Hooke& law, double step, double gap,
                  double t_end, double t_contact) {
  SceneGeometry g;
  g.box = scene::Box{20.0};
  g.grains.radius = {0.5, 0.5};
  g.grains.species = {0, 0};
  g.grains.mass = 1.0;
  g.g = 0.0;
  // One pair, always listed (skin > the largest gap): built once, never stale for this test.
  StandaloneForces<contact::Hooke> forces(g, law, 1.0);
  Coords q{5.0, 6.0 + gap, 1.0, 1.0}, v{0.5, -0.5, 0.0, 0.0};
  forces.rebuild(q);
  Collision c;
  const auto start = clock::now();
  const auto in_contact = [&](double t) { return t >= gap && t <= gap + t_contact; };
  if (stepper == kHalfStep || stepper == kVelocityVerlet || stepper == kRungeKutta4 || stepper == kMcLachlan) {
    const double dt = step;
    const std::int64_t n = static_cast<std::int64_t>(std::ceil(t_end / dt));
    const CountingSystem<GranularSystem<contact::Hooke>> counted(forces.system());
    const FirstOrderSystem<contact::Hooke> first_order(forces.system(), q.size());
    std::optional<PositionOnlyForce<contact::Hooke>> position_force;
    if (stepper == kMcLachlan) position_force.emplace(forces.system(), g, v, law.gamma);
    HalfStep hs;
    OdeintVerlet vv;
    RungeKutta4 rk;
    McLachlan mc;
    Coords x = FirstOrderSystem<contact::Hooke>::join(q, v);
    for (std::int64_t k = 0; k < n; ++k) {
      const double t = static_cast<double>(k) * dt;
      if (stepper == kHalfStep)
        hs.do_step(std::ref(counted), std::make_pair(std::ref(q), std::ref(v)), t, dt);
      else if (stepper == kVelocityVerlet)
        vv.do_step(std::ref(counted), std::make_pair(std::ref(q), std::ref(v)), t, dt);
      else if (stepper == kRungeKutta4)
        rk.do_step(std::ref(first_order), x, t, dt);
      else
        mc.do_step(std::ref(*position_force), std::make_pair(std::ref(q), std::ref(v)), t, dt);
      if (in_contact(t)) ++c.steps_in_contact;
    }
    if (stepper == kRungeKutta4) first_order.split(x, q, v);
    c.evaluations = counted.evaluations() + first_order.evaluations() +
                    (position_force ? position_force->evaluations() : 0);
  } else {  // dopri5, absolute tolerance `step`
    const FirstOrderSystem<contact::Hooke> system(forces.system(), q.size());
    Coords x = FirstOrderSystem<contact::Hooke>::join(q, v);
    auto controlled = controlled_dopri5(step);
    double t = 0.0, h = 1e-4;
    while (t_end - t > 1e-12 * t_end) {
      h = std::min(h, t_end - t);
      const double t_before = t;
      if (controlled.try_step(std::ref(system), x, t, h) == odeint::success && in_contact(t_before))
        ++c.steps_in_contact;
    }
    system.split(x, q, v);
    c.evaluations = system.evaluations();
  }
  c.seconds = seconds_since(start);
  c.restitution = v[1] - v[0];
  return c;
}

// ---------------------------------------------------------------------------------------------
// Tier 3: long runs through run_scene, from one prepared state.

/// The packing every long run starts from. The preparation's cache key holds the integrator
/// (stepper, Δt, piston integrator), so a run with another integrator would prepare a packing
/// of its own; instead the one prepared state is filed under each variant's key in the study's
/// own folder DIR/prepared (save_prepared), and every run shears the same packing. (Explicit
/// grain lists would do the same, but a scene of ~1000 listed grains exceeds the 64 KiB an
/// HDF5 attribute may hold, where run files keep the scene's TOML.)
struct LongRunBase {
  scene::SceneConfig scene;
  std::optional<PreparedState> prepared;  // none: the scene has no preparation
  std::filesystem::path variant_folder;   // DIR/prepared
  double prepare_seconds = 0.0;
};

LongRunBase long_run_base(const scene::SceneConfig& original, const PrecisionContext& ctx) {
  LongRunBase base{original, std::nullopt, ctx.out_dir / "prepared", 0.0};
  if (!original.prepare.enabled || !original.grains.x.empty()) return base;
  scene::SceneConfig prep = original;
  if (prep.prepare.cache_dir.empty()) prep.prepare.cache_dir = base.variant_folder.string();
  prep.run.duration = prep.run.sample_dt;  // one sample: this run only makes the prepared state
  prep.run.snapshot_dt = prep.run.duration;
  prep.run.checkpoint_interval = prep.run.duration;
  RunOptions options;
  options.out = ctx.out_dir / "runs" / "prepare.h5";
  options.command_line = ctx.command_line;
  if (ctx.log) ctx.log("preparing the packing (SPEC §2), or reading it from " + prep.prepare.cache_dir);
  const RunSummary summary = run_scene(prep, options);
  base.prepare_seconds = summary.prepare_seconds;
  SceneRandom random(static_cast<std::uint64_t>(prep.run.seed));
  const SceneGeometry geometry = build_geometry(prep, random);
  base.prepared = load_prepared(summary.prepared_file, preparation_key(prep), geometry);
  if (!base.prepared)
    throw core::IoError(summary.prepared_file.string() + ": the prepared state just written cannot be read back");
  std::error_code ec;
  std::filesystem::remove(options.out, ec);
  return base;
}

/// Files the common prepared state under the key of `variant` (if not there already).
void share_prepared_state(const LongRunBase& base, scene::SceneConfig& variant) {
  if (!base.prepared) return;
  variant.prepare.cache_dir = base.variant_folder.string();
  const std::string key = preparation_key(variant);
  const std::filesystem::path file = preparation_file(base.variant_folder, key);
  SceneRandom random(static_cast<std::uint64_t>(variant.run.seed));
  const SceneGeometry geometry = build_geometry(variant, random);
  if (!load_prepared(file, key, geometry)) save_prepared(file, key, *base.prepared, geometry);
}

/// The final state of a run file: grains from the last snapshot, the piston's Y and Ẏ from the
/// last samples, X = X0 + U t (the row's offset grows at U from the prepared X0).
struct FinalState {
  Coords q, v;
  double time = 0.0;
};

FinalState read_final_state(const std::filesystem::path& file, const SceneGeometry& g, double X0, double U) {
  const io::H5File h5 = io::H5File::open_read(file);
  const io::H5Group root = h5.root();
  const io::H5Group grains = root.open_group("particles").open_group("grains");
  const std::vector<double> position = grains.open_group("position").read_doubles("value");
  const std::vector<double> velocity = grains.open_group("velocity").read_doubles("value");
  const std::vector<double> times = grains.open_group("position").read_doubles("time");
  const std::size_t n = g.grain_count();
  if (times.empty() || position.size() != times.size() * 2 * n || velocity.size() != position.size())
    throw core::IoError(file.string() + ": unexpected snapshot shape");
  const std::size_t last = (times.size() - 1) * 2 * n;
  FinalState f;
  f.q.assign(g.state_size(), 0.0);
  f.v.assign(g.state_size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    f.q[i] = position[last + 2 * i];
    f.q[n + i] = position[last + 2 * i + 1];
    f.v[i] = velocity[last + 2 * i];
    f.v[n + i] = velocity[last + 2 * i + 1];
  }
  f.time = times.back();
  const io::H5Group obs = root.open_group("observables");
  const std::vector<double> y = obs.open_group("piston_y").read_doubles("value");
  const std::vector<double> y_dot = obs.open_group("piston_vy").read_doubles("value");
  const std::vector<double> y_time = obs.open_group("piston_y").read_doubles("time");
  if (y.empty() || y_time.back() != f.time)
    throw core::IoError(file.string() + ": the last piston sample is not at the last snapshot");
  f.q[g.piston_x_index()] = X0 + U * f.time;
  f.q[g.piston_y_index()] = y.back();
  f.v[g.piston_x_index()] = U;
  f.v[g.piston_y_index()] = y_dot.back();
  return f;
}

std::string dt_label(double dt) { return format_double(dt); }

LongRunResult long_run(const LongRunBase& base, const std::string& stepper, const std::string& piston_integrator,
                       double dt, double duration, const PrecisionContext& ctx) {
  scene::SceneConfig s = base.scene;
  s.integrator.stepper = stepper;
  s.integrator.dt = dt;
  s.integrator.substeps = 1;  // the Δt under study, not a sub-step the stability check picks
  s.piston.integrator = piston_integrator;
  s.run.duration = duration;
  s.run.snapshot_dt = duration;
  s.run.checkpoint_interval = duration;
  scene::validate(s);
  share_prepared_state(base, s);
  RunOptions options;
  options.out = ctx.out_dir / "runs" / ("long_" + stepper + "_" + piston_integrator + "_dt" + dt_label(dt) + ".h5");
  options.command_line = ctx.command_line;
  if (ctx.log)
    ctx.log("tier 3: " + stepper + ", piston " + piston_integrator + ", dt = " + format_double(dt) + ", " +
            format_double(duration) + " time units");
  const std::clock_t cpu_start = std::clock();
  const RunSummary summary = run_scene(s, options);
  LongRunResult r;
  r.cpu_seconds = cpu_seconds_since(cpu_start);
  r.stepper = stepper;
  r.piston = piston_integrator;
  r.dt = dt;
  r.duration = duration;
  r.sample_dt = s.run.sample_dt;
  r.rest_height = summary.rest_height;
  r.energy_residual = summary.energy_residual;
  r.dissipated = summary.dissipated;
  r.wall_seconds = summary.wall_seconds;
  r.steps_per_second = summary.steps_per_second;
  r.file = summary.file;
  const io::H5File h5 = io::H5File::open_read(summary.file);
  const io::H5Group observables = h5.root().open_group("observables");
  r.delta = observables.open_group("delta").read_doubles("value");
  r.energy_residual_series = observables.open_group("energy_residual").read_doubles("value");
  r.dissipated_series = observables.open_group("dissipated").read_doubles("value");
  if (ctx.log)
    ctx.log("  " + format_double(summary.wall_seconds) + " s, energy residual " +
            format_double(summary.energy_residual) + " of " + format_double(summary.dissipated) + " dissipated");
  return r;
}

// ---------------------------------------------------------------------------------------------
// Tier 2 and the chaos check, for one law type.

template <contact::NormalLaw Law>
class ShortHorizon {
 public:
  ShortHorizon(const PrecisionPlan& plan, const PrecisionContext& ctx, const SceneGeometry& geometry,
               double skin, double scene_dt, const Coords& q0, const Coords& v0)
      : plan_(plan), ctx_(ctx), geometry_(geometry), skin_(skin), scene_dt_(scene_dt), q0_(q0), v0_(v0) {}

  /// Divergence of two half-step runs at the scene's Δt, one started with every grain moved by a
  /// random displacement of size ≤ ε in x and y; the horizon is the largest candidate at which
  /// the amplification stays ≤ plan.chaos_limit.
  ChaosCheck chaos(const Law& law) const {
    ChaosCheck c;
    constexpr double kEpsilon = 1e-9;  // [σ1]: ≫ round-off of positions ~100 (1e-14), ≪ overlaps
    Coords q1 = q0_;
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> uniform(-kEpsilon, kEpsilon);
    for (std::size_t i = 0; i < 2 * geometry_.grain_count(); ++i) q1[i] += uniform(rng);
    const double dt = scene_dt_;
    Simulation<Law, HalfStep> a(geometry_, law, dt, skin_, q0_, v0_), b(geometry_, law, dt, skin_, q1, v0_);
    a.rebuild_neighbors();
    b.rebuild_neighbors();
    const double T_max = std::max(plan_.chaos_duration, *std::max_element(plan_.horizon_candidates.begin(),
                                                                           plan_.horizon_candidates.end()));
    const std::int64_t every = std::max<std::int64_t>(1, std::llround(0.005 / dt));
    const std::int64_t total = steps_in(T_max, dt);
    c.perturbation = position_difference(geometry_, a.positions(), b.positions());
    c.time.push_back(0.0);
    c.divergence.push_back(c.perturbation);
    for (std::int64_t k = 1; k <= total; ++k) {
      a.step();
      b.step();
      if (k % every == 0 || k == total) {
        c.time.push_back(static_cast<double>(k) * dt);
        c.divergence.push_back(position_difference(geometry_, a.positions(), b.positions()));
      }
    }
    // Each candidate rounded to a whole number of the longest step, so that every Δt of the
    // study (the longest divided by powers of two) lands on T2 exactly.
    const double dt_max =
        scene_dt_ * *std::max_element(plan_.trajectory_dt_factors.begin(), plan_.trajectory_dt_factors.end());
    std::vector<double> candidates;
    for (const double T : plan_.horizon_candidates)
      candidates.push_back(std::max<double>(1.0, std::round(T / dt_max)) * dt_max);
    std::sort(candidates.begin(), candidates.end(), std::greater<>());
    c.within_limit = false;
    for (const double T : candidates) {
      const double amplification = divergence_at(c, T) / c.perturbation;
      c.horizon = T;
      c.amplification = amplification;
      if (amplification <= plan_.chaos_limit) {
        c.within_limit = true;
        break;
      }
    }
    // The e-folding time just past the horizon: ln D over [T2, T2 + kFoldWindow], least squares.
    constexpr double kFoldWindow = 0.1;  // [τ]
    std::vector<double> t_fit, log_d;
    for (std::size_t k = 0; k < c.time.size(); ++k)
      if (c.time[k] >= c.horizon - 1e-12 && c.time[k] <= c.horizon + kFoldWindow + 1e-12 && c.divergence[k] > 0.0) {
        t_fit.push_back(c.time[k]);
        log_d.push_back(std::log(c.divergence[k]));
      }
    const double rate = least_squares_slope(t_fit, log_d);  // d ln D / dt [1/τ]
    c.e_folding_time = rate > 0.0 ? 1.0 / rate : 0.0;
    return c;
  }

  /// Every family of one group over the horizon T, the references first.
  void measure(const std::string& group, const Law& law, double gamma, double T, bool with_sundials,
               std::vector<TrajectoryResult>& rows, std::vector<ReferenceComparison>& comparisons) const {
    const Drivers<Law> drivers(geometry_, law, gamma, skin_);
    const bool elastic = gamma == 0.0;
    std::vector<double> dts;
    for (const double f : plan_.trajectory_dt_factors) dts.push_back(f * scene_dt_);
    const double dt_min = *std::min_element(dts.begin(), dts.end());
    const double dt_ref = dt_min / plan_.reference_divisor;

    std::vector<std::string> families{kHalfStep, kVelocityVerlet, kRungeKutta4, kDopri5};
    if (elastic) families.push_back(kMcLachlan);
    std::vector<TrajectoryResult> references;
    for (const std::string& family : families) {
      // The reference of this family.
      TrajectoryResult ref;
      double ref_tolerance = 0.0;
      if (family == kDopri5) {
        ref_tolerance = *std::min_element(plan_.trajectory_tolerances.begin(), plan_.trajectory_tolerances.end()) *
                        plan_.dopri5_reference_factor;
        log(group + ": " + family + " reference, tolerance " + format_double(ref_tolerance));
        ref = timed([&] { return drivers.dopri5(q0_, v0_, ref_tolerance, T, dt_ref); });
      } else {
        log(group + ": " + family + " reference, dt = " + format_double(dt_ref));
        ref = timed([&] { return run_fixed(drivers, family, dt_ref, steps_in(T, dt_ref)); });
      }
      ref.group = group;
      ref.stepper = family;
      ref.piston = "explicit";
      ref.is_reference = true;
      ref.reference = "itself";
      log("  " + format_double(ref.wall_seconds) + " s, " + std::to_string(ref.force_evaluations) + " force evaluations");
      references.push_back(ref);
      const std::string ref_name = family + (family == kDopri5 ? " tol " + format_double(ref_tolerance)
                                                                : " dt " + format_double(dt_ref));
      rows.push_back(ref);

      if (family == kDopri5) {
        for (const double tol : plan_.trajectory_tolerances) {
          log(group + ": dopri5, tolerance " + format_double(tol));
          TrajectoryResult r = timed([&] { return drivers.dopri5(q0_, v0_, tol, T, scene_dt_); });
          finish(r, group, family, "explicit", ref, ref_name);
          rows.push_back(std::move(r));
        }
      } else {
        for (const double dt : dts) {
          log(group + ": " + family + ", dt = " + format_double(dt));
          TrajectoryResult r = timed([&] { return run_fixed(drivers, family, dt, steps_in(T, dt)); });
          finish(r, group, family, "explicit", ref, ref_name);
          rows.push_back(std::move(r));
        }
      }
    }
    // The references approximate one trajectory: how far apart are they?
    for (std::size_t k = 1; k < references.size(); ++k) {
      comparisons.push_back({group, references[0].stepper, references[k].stepper,
                             position_difference(geometry_, references[0].q, references[k].q),
                             piston_difference(geometry_, references[0].q, references[k].q)});
    }

    // The SUNDIALS piston with half-step grains, against the half-step reference (explicit
    // piston): at the scene's Δt over the CVODE tolerances, and at the defaults over Δt.
    if (!with_sundials || !geometry_.has_piston() || !geometry_.piston_free) return;
    const TrajectoryResult& hs_ref = references[0];
    const std::string hs_ref_name = std::string(kHalfStep) + " dt " + format_double(dt_ref);
    for (const double rtol : plan_.cvode_rtols) {
      piston::CvodeOptions options;
      options.rtol = rtol;
      options.atol_y = 1e-4 * rtol;      // the defaults' ratios (1e-8, 1e-12, 1e-10)
      options.atol_y_dot = 1e-2 * rtol;
      log(group + ": half_step_verlet + SUNDIALS piston, rtol " + format_double(rtol));
      TrajectoryResult r = timed(
          [&] { return drivers.template verlet<HalfStep>(q0_, v0_, scene_dt_, steps_in(T, scene_dt_), &options); });
      r.tolerance = rtol;
      finish(r, group, kHalfStep, "sundials", hs_ref, hs_ref_name);
      rows.push_back(std::move(r));
    }
    const piston::CvodeOptions defaults;
    for (const double dt : dts) {
      if (dt == scene_dt_ && std::find(plan_.cvode_rtols.begin(), plan_.cvode_rtols.end(), defaults.rtol) !=
                                 plan_.cvode_rtols.end())
        continue;  // already measured above
      log(group + ": half_step_verlet + SUNDIALS piston (defaults), dt = " + format_double(dt));
      TrajectoryResult r =
          timed([&] { return drivers.template verlet<HalfStep>(q0_, v0_, dt, steps_in(T, dt), &defaults); });
      r.tolerance = defaults.rtol;
      finish(r, group, kHalfStep, "sundials", hs_ref, hs_ref_name);
      rows.push_back(std::move(r));
    }
  }

 private:
  /// One run, repeated while its runs add up to less than kTimingTotal (at most kTimingRepeats
  /// times): a run of a few milliseconds is timed by the best of its repeats, as a benchmark
  /// would, since one scheduler hiccup on a shared machine is as long as the run itself. The
  /// runs are deterministic, so every repeat ends in the same state.
  template <class Run>
  TrajectoryResult timed(Run&& run) const {
    constexpr double kTimingTotal = 0.2;  // [s]
    constexpr int kTimingRepeats = 50;
    TrajectoryResult r = run();
    double total = r.wall_seconds;
    while (total < kTimingTotal && r.timing_repeats < kTimingRepeats) {
      const TrajectoryResult again = run();
      total += again.wall_seconds;
      r.wall_seconds = std::min(r.wall_seconds, again.wall_seconds);
      r.cpu_seconds = std::min(r.cpu_seconds, again.cpu_seconds);
      ++r.timing_repeats;
    }
    return r;
  }

  TrajectoryResult run_fixed(const Drivers<Law>& drivers, const std::string& family, double dt,
                             std::int64_t steps) const {
    if (family == kHalfStep) return drivers.template verlet<HalfStep>(q0_, v0_, dt, steps);
    if (family == kVelocityVerlet) return drivers.template verlet<OdeintVerlet>(q0_, v0_, dt, steps);
    if (family == kRungeKutta4) return drivers.runge_kutta4(q0_, v0_, dt, steps);
    return drivers.mclachlan(q0_, v0_, dt, steps);
  }

  void finish(TrajectoryResult& r, const std::string& group, const std::string& family, const std::string& piston,
              const TrajectoryResult& ref, const std::string& ref_name) const {
    r.group = group;
    r.stepper = family;
    r.piston = piston;
    r.reference = ref_name;
    r.position_error = position_difference(geometry_, r.q, ref.q);
    r.position_error_rms = rms_position_difference(geometry_, r.q, ref.q);
    r.piston_error = piston_difference(geometry_, r.q, ref.q);
    log("  " + format_double(r.wall_seconds) + " s, position error " + format_double(r.position_error) +
        ", piston error " + format_double(r.piston_error));
  }

  static double divergence_at(const ChaosCheck& c, double T) {
    for (std::size_t k = 0; k < c.time.size(); ++k)
      if (c.time[k] >= T - 1e-12) return c.divergence[k];
    return c.divergence.back();
  }

  void log(const std::string& line) const {
    if (ctx_.log) ctx_.log(line);
  }

  const PrecisionPlan& plan_;
  const PrecisionContext& ctx_;
  const SceneGeometry& geometry_;
  double skin_;
  double scene_dt_;
  const Coords& q0_;
  const Coords& v0_;
};

/// The same law type with γ' = 0 (the elastic group of tier 2).
contact::Hooke elastic(const contact::Hooke& l) { return {l.k, 0.0}; }
contact::Hertz elastic(const contact::Hertz& l) { return {l.k, 0.0}; }
template <class L>
contact::NoTension<L> elastic(const contact::NoTension<L>& l) {
  return {elastic(l.law)};
}

}  // namespace

// ---------------------------------------------------------------------------------------------

PrecisionPlan full_precision_plan() { return PrecisionPlan{}; }

PrecisionPlan quick_precision_plan() {
  PrecisionPlan p;
  p.quick = true;
  // Tier 1 costs well under a second: the same as the full plan, so the CI checks its orders.
  p.trajectory_dt_factors = {2.0, 1.0, 0.5};
  p.trajectory_tolerances = {1e-5, 1e-7};
  p.horizon_candidates = {0.05, 0.025};
  p.cvode_rtols = {1e-6, 1e-8};
  p.statistics_duration = 3.0;
  p.long_duration = 3.0;
  p.long_half_step_factors = {2.0};
  p.long_velocity_verlet_factors = {1.0};
  p.long_sundials_factors = {1.0};
  return p;
}

const std::vector<std::string>& stepper_families() {
  static const std::vector<std::string> families{kHalfStep, kVelocityVerlet, kRungeKutta4, kDopri5, kMcLachlan};
  return families;
}

int nominal_order(const std::string& stepper) {
  if (stepper == kHalfStep || stepper == kVelocityVerlet) return 2;
  if (stepper == kRungeKutta4 || stepper == kMcLachlan) return 4;
  if (stepper == kDopri5) return 5;
  throw core::ConfigError("precision: unknown stepper \"" + stepper + "\"");
}

double observed_order(std::span<const double> h, std::span<const double> error) {
  std::vector<double> x, y;
  for (std::size_t k = 0; k < std::min(h.size(), error.size()); ++k) {
    if (!(error[k] > 0.0) || !(h[k] > 0.0)) continue;
    x.push_back(std::log(h[k]));
    y.push_back(std::log(error[k]));
  }
  return least_squares_slope(x, y);
}

RestitutionResult measure_restitution(const std::string& stepper, double k, double gamma, double step, int phases) {
  (void)nominal_order(stepper);  // validates the name
  RestitutionResult r;
  r.stepper = stepper;
  r.gamma = gamma;
  const bool adaptive = stepper == kDopri5;
  r.dt = adaptive ? 0.0 : step;
  r.tolerance = adaptive ? step : 0.0;
  const contact::PairClass pair{0.5, k, gamma};
  r.e_exact = pair.restitution();
  if (stepper == kMcLachlan && gamma != 0.0) {
    r.applicable = false;
    return r;
  }
  const double t_c = pair.contact_time();
  const double step_scale = adaptive ? 1e-4 : step;
  for (int p = 0; p < phases; ++p) {
    // Contact begins at (10 + φ) steps, φ spread over (0, 1): the error depends on the phase.
    const double phase = (static_cast<double>(p) + 0.5) / static_cast<double>(phases);
    const double gap = (10.0 + phase) * step_scale;
    const double t_end = gap + t_c + std::max(20.0 * step_scale, 0.2 * t_c);
    const Collision c = collide(stepper, contact::Hooke{k, gamma}, step, gap, t_end, t_c);
    const double error = c.restitution - r.e_exact;
    r.error_max = std::max(r.error_max, std::abs(error));
    r.error_mean += error / phases;
    r.force_evaluations += static_cast<double>(c.evaluations) / phases;
    r.wall_seconds += c.seconds / phases;
    r.steps_per_contact += static_cast<double>(c.steps_in_contact) / phases;
  }
  return r;
}

PrecisionMeasurements measure_precision(const scene::SceneConfig& scene, const PrecisionPlan& plan,
                                        const PrecisionContext& ctx) {
  if (!scene.walls.top || scene.piston.motion != "free")
    throw core::ConfigError("precision: the study needs a sheared scene with a free piston (walls.top = true, "
                            "piston.motion = \"free\"); this scene has " +
                            std::string(scene.walls.top ? "piston.motion = \"" + scene.piston.motion + "\""
                                                        : "walls.top = false"));
  const auto log = [&](const std::string& line) {
    if (ctx.log) ctx.log(line);
  };
  PrecisionMeasurements m;
  m.scene_dt = scene.integrator.dt;
  m.gamma = scene::resolved_gamma(scene);
  m.k = scene.contact.k;
  m.law = scene.contact.law;
  std::filesystem::create_directories(ctx.out_dir / "runs");

  // Tier 1: cheap, first.
  log("tier 1: two-disk restitution");
  for (const double gamma : plan.restitution_gammas) {
    for (const std::string& family : stepper_families()) {
      if (family == kDopri5) {
        for (const double tol : plan.restitution_tolerances)
          m.restitution.push_back(measure_restitution(family, m.k, gamma, tol, plan.contact_phases));
      } else {
        for (const double f : plan.restitution_dt_factors)
          m.restitution.push_back(measure_restitution(family, m.k, gamma, f * m.scene_dt, plan.contact_phases));
      }
    }
  }

  // Tier 3: the long runs; the first (half-step at the scene's Δt) also gives tier 2's state.
  const LongRunBase base = long_run_base(scene, ctx);
  m.prepare_seconds = base.prepare_seconds;
  const auto run_all = [&](const std::string& stepper, const std::string& piston_integrator,
                           const std::vector<double>& factors) {
    for (const double f : factors)
      m.long_runs.push_back(long_run(base, stepper, piston_integrator, f * m.scene_dt, plan.long_duration, ctx));
  };
  m.long_runs.push_back(long_run(base, kHalfStep, "explicit", m.scene_dt, plan.statistics_duration, ctx));
  run_all(kHalfStep, "explicit", plan.long_half_step_factors);
  run_all(kVelocityVerlet, "explicit", plan.long_velocity_verlet_factors);
  run_all(kHalfStep, "sundials", plan.long_sundials_factors);

  // Tier 2 from the end of the first long run: sheared, past the transient for the full plan.
  SceneRandom random(static_cast<std::uint64_t>(base.scene.run.seed));
  const SceneGeometry geometry = build_geometry(base.scene, random);
  m.grains = geometry.grain_count();
  const double X0 = base.prepared ? base.prepared->q[geometry.piston_x_index()] : 0.0;
  const FinalState state = read_final_state(m.long_runs.front().file, geometry, X0, scene.shear.U);
  m.state_time = state.time;
  const contact::AnyLaw any_law =
      contact::make_law(scene.contact.law, scene.contact.k, m.gamma, scene.contact.clip_attraction);
  std::visit(
      [&](const auto& law) {
        using Law = std::decay_t<decltype(law)>;
        const ShortHorizon<Law> tier2(plan, ctx, geometry, scene.integrator.skin, m.scene_dt, state.q, state.v);
        log("tier 2: divergence of a perturbed copy (chaos check)");
        m.chaos = tier2.chaos(law);
        m.horizon = m.chaos.horizon;
        log("  horizon T2 = " + format_double(m.horizon) + ", amplification " + format_double(m.chaos.amplification) +
            ", then e-folding in " + format_double(m.chaos.e_folding_time));
        if (m.gamma > 0.0) tier2.measure("damped", law, m.gamma, m.horizon, true, m.trajectory, m.references);
        tier2.measure("elastic", elastic(law), 0.0, m.horizon, m.gamma == 0.0, m.trajectory, m.references);
      },
      any_law);
  return m;
}

}  // namespace dilatancy::dynamics
