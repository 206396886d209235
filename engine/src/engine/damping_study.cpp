#include "dilatancy/dynamics/damping_study.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <optional>
#include <utility>
#include <vector>

#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/contact/pair_class.hpp"
#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/imex_grains.hpp"
#include "dilatancy/dynamics/prepare.hpp"
#include "dilatancy/dynamics/prepare_protocol.hpp"
#include "dilatancy/dynamics/stability.hpp"
#include "dilatancy/dynamics/simulation.hpp"
#include "dilatancy/io/atomic_output.hpp"
#include "dilatancy/io/h5_file.hpp"
#include "dilatancy/io/plot.hpp"
#include "dilatancy/observe/energy.hpp"
#include "dilatancy/scene/scene_config.hpp"

namespace dilatancy::dynamics {

namespace {

using clock = std::chrono::steady_clock;
using core::format_double;
using contact::Hooke;
using HalfStep = HalfStepVerlet<state::Coords>;

double seconds_since(clock::time_point start) {
  return std::chrono::duration<double>(clock::now() - start).count();
}

/// CPU time of this thread [s]: the cost on one core, unaffected by other processes on a
/// shared machine (wall time is recorded too).
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

std::string printf_text(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, value);
  return buffer;
}

/// The studied damping parameters: γ' = 2e4 (ζ_gg ≈ 16: the single-contact limit Δt_crit is
/// about SPEC's Δt = 1e-4, so the explicit scheme is at or over it with several contacts) and
/// γ' = 1e5 (ζ_gg ≈ 79, Δt_crit ≈ Δt/5).
constexpr double kStudiedGammas[] = {2e4, 1e5};

/// Gershgorin bound on the damping operator: a grain with z contacts has
/// λ_max(C/m) ≤ γ z / m, and the half-step Verlet's pure-damping limit is Δt < 2/λ_max, so
/// n ≥ Δt γ z_max / (2 m) sub-steps are stable for any packing with at most z_max contacts
/// per grain. z_max = 8 bounds a 2D bidisperse packing (measured ≤ 6 here) with a margin.
constexpr double kWarmupCoordinationBound = 8.0;

/// ceil(ratio) sub-steps of dt, refused as the stability check refuses its own count
/// (scene::substeps_within_limit); this covers the study's own γ' values.
std::int64_t substep_count(double ratio, const std::string& what, const std::string& remedy) {
  const std::optional<std::int64_t> within = scene::substeps_within_limit(ratio);
  if (!within)
    throw core::ConfigError("damping-study: " + what + " would need " + format_double(ratio) +
                            " sub-steps of integrator.dt, more than the limit of " +
                            std::to_string(scene::kMaxSubsteps) + ": lower " + remedy);
  return *within;
}

struct StudySubsteps {
  std::int64_t single_contact;  // ceil(dt / dt_crit) of one grain-grain contact
  std::int64_t warmup;          // the warm-up's: stable for any packing (kWarmupCoordinationBound)
};
StudySubsteps study_substeps(double gamma, double k, double dt, double mass) {
  const contact::PairClass gg{contact::effective_mass(mass, mass), k, gamma};
  const std::string at = "gamma' = " + format_double(gamma);
  return {substep_count(dt / gg.critical_time_step(), "one grain-grain contact at " + at,
                        "integrator.dt or contact.k"),
          substep_count(dt * gamma * kWarmupCoordinationBound / (2.0 * mass), "the warm-up at " + at,
                        "integrator.dt")};
}
/// A sub-stepped run whose speeds pass this has diverged (the scene's speeds are ≲ U = 14).
constexpr double kRunawaySpeed = 1e3;  // [σ1/τ]
/// A run that ends with a grain this far from the reference has not integrated the scene, it
/// has survived an instability (the explicit scheme at the edge of its limit: errors of
/// 0.3 σ1 measured, against ≤ 0.02 σ1 for every stable setting).
constexpr double kUnstableError = 0.1;  // [σ1]

struct Settings {
  double horizon = 0.1;  // T [τ]
  double warmup = 0.2;   // [τ]
  std::vector<std::int64_t> substeps;
  std::int64_t reference_substeps = 256;
  std::vector<std::pair<std::string, ImexOptions>> imex;
  double time_budget = 120.0;  // [s] per run; beyond it the run is stopped and reported
};

ImexOptions adaptive(ImexMethod method, double rtol, ImexPartition partition) {
  ImexOptions o;
  o.method = method;
  o.partition = partition;
  o.rtol = rtol;
  // Floors for the displacement since the last rebuild and for the velocities: 1e-3 σ1 × rtol,
  // against overlaps of ~1e-4 σ1 and speeds of O(1).
  o.atol_position = 1e-3 * rtol;
  o.atol_velocity = 1e-3 * rtol;
  o.max_steps_per_interval = 5000;
  return o;
}

/// A fixed step cannot shrink after a failed Newton iteration, so Newton gets more room: ten
/// iterations, and no divergence test (a contact that opens or closes between iterations makes
/// one update jump). Its tolerances then only set when Newton and GMRES stop: loose ones, as
/// the step's own error (no error control) is far above them.
ImexOptions fixed(ImexMethod method, double step) {
  ImexOptions o = adaptive(method, 1e-3, ImexPartition::kinematics_explicit);
  o.fixed_step = step;
  o.max_newton_iterations = 10;
  o.newton_divergence_ratio = 1e6;
  return o;
}

Settings settings_for(bool quick, double dt) {
  Settings s;
  const auto add_adaptive = [&](ImexMethod m, double rtol, ImexPartition partition) {
    s.imex.emplace_back(std::string(method_name(m)) + " rtol=" + printf_text("%.0e", rtol) +
                            (partition == ImexPartition::kinematics_explicit ? " kin-expl" : ""),
                        adaptive(m, rtol, partition));
  };
  const auto add_fixed = [&](ImexMethod m, int divisions) {
    s.imex.emplace_back(std::string(method_name(m)) + " h=dt" + (divisions > 1 ? "/" + std::to_string(divisions) : "") +
                            " kin-expl",
                        fixed(m, dt / divisions));
  };
  constexpr auto implicit_kinematics = ImexPartition::kinematics_implicit;
  constexpr auto explicit_kinematics = ImexPartition::kinematics_explicit;
  if (quick) {
    s.horizon = 0.02;
    s.warmup = 0.02;
    s.substeps = {1, 2, 4, 8, 16, 32};
    s.reference_substeps = 128;
    add_adaptive(ImexMethod::ark324, 1e-4, implicit_kinematics);
    add_fixed(ImexMethod::ars222, 1);
    s.time_budget = 30.0;
    return s;
  }
  s.substeps = {1, 2, 3, 4, 5, 6, 8, 12, 16, 24, 32, 48, 64, 128};
  s.reference_substeps = 1024;
  for (const double rtol : {1e-3, 1e-4, 1e-5, 1e-6}) add_adaptive(ImexMethod::ark324, rtol, implicit_kinematics);
  for (const double rtol : {1e-3, 1e-5}) add_adaptive(ImexMethod::ark324, rtol, explicit_kinematics);
  add_adaptive(ImexMethod::ark436, 1e-4, implicit_kinematics);
  for (const int d : {1, 2, 4}) add_fixed(ImexMethod::ars222, d);
  add_fixed(ImexMethod::ark324, 1);
  return s;
}

/// The state every setting starts from, and the law it runs with.
struct StartState {
  SceneGeometry geometry;
  state::Coords q, v;
  Hooke law{0.0, 0.0};
};

struct Outcome {
  bool completed = false;
  std::string failure;
  state::Coords q, v;
  double seconds = 0.0, cpu_seconds = 0.0;
  std::int64_t passes = 0, steps = 0;
  ImexStatistics imex;
};

bool runaway(const state::Coords& v) {
  return !std::all_of(v.begin(), v.end(), [](double x) { return std::abs(x) < kRunawaySpeed; });
}

/// Half-step Verlet at Δt/n over [0, T] (n·T/Δt steps): what sub-stepping amounts to.
Outcome run_substepped(const StartState& s, double dt, std::int64_t n, double T, double skin,
                       double budget) {
  Outcome out;
  const auto outer = std::llround(T / dt);
  const auto start = clock::now();
  const double cpu_start = thread_cpu_seconds();
  Simulation<Hooke, HalfStep> sim(s.geometry, s.law, dt / static_cast<double>(n), skin, s.q, s.v);
  try {
    for (std::int64_t k = 1; k <= outer; ++k) {
      for (std::int64_t j = 0; j < n; ++j) sim.step();
      if (k % 10 != 0 && k != outer) continue;
      if (runaway(sim.velocities())) {
        out.failure = "diverged: a speed above " + format_double(kRunawaySpeed) + " at t = " +
                      format_double(sim.time());
        break;
      }
      if (seconds_since(start) > budget) {
        out.failure = "stopped: over the " + format_double(budget) + " s budget at t = " +
                      format_double(sim.time());
        break;
      }
    }
  } catch (const core::NumericalError& e) {
    out.failure = std::string("diverged: ") + e.what();
  }
  out.seconds = seconds_since(start);
  out.cpu_seconds = thread_cpu_seconds() - cpu_start;
  out.steps = sim.step_count();
  out.passes = sim.step_count() + 1;  // + the stepper's first evaluation
  out.completed = out.failure.empty();
  out.q = sim.positions();
  out.v = sim.velocities();
  return out;
}

Outcome run_imex(const StartState& s, double dt, const ImexOptions& options, double T, double skin,
                 double budget) {
  Outcome out;
  const auto outer = std::llround(T / dt);
  const auto start = clock::now();
  const double cpu_start = thread_cpu_seconds();
  std::optional<ImexSimulation<Hooke>> sim;
  try {
    sim.emplace(s.geometry, s.law, dt, skin, s.q, s.v, 0.0, options);
    for (std::int64_t k = 1; k <= outer; ++k) {
      sim->step();
      if (k % 10 == 0 && seconds_since(start) > budget) {
        out.failure = "stopped: over the " + format_double(budget) + " s budget at t = " +
                      format_double(sim->time());
        break;
      }
    }
  } catch (const core::NumericalError& e) {
    out.failure = std::string("failed: ") + e.what();
  }
  out.seconds = seconds_since(start);
  out.cpu_seconds = thread_cpu_seconds() - cpu_start;
  if (sim) {
    out.imex = sim->statistics();
    out.passes = out.imex.force_passes();
    out.steps = out.imex.steps;
    out.q = sim->positions();
  }
  out.completed = out.failure.empty() && sim.has_value();
  return out;
}

struct TrajectoryError {
  double rms = 0.0, max = 0.0, piston = 0.0;
};

TrajectoryError trajectory_error(const SceneGeometry& g, const state::Coords& q, const state::Coords& ref) {
  TrajectoryError e;
  const std::size_t n = g.grain_count();
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = g.box.dx(q[i], ref[i]), dy = q[n + i] - ref[n + i];
    const double d2 = dx * dx + dy * dy;
    sum += d2;
    e.max = std::max(e.max, std::sqrt(d2));
  }
  e.rms = n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
  if (g.has_piston()) e.piston = std::abs(q[g.piston_y_index()] - ref[g.piston_y_index()]);
  return e;
}

/// The cheapest cost at which a family reaches `error`, interpolated log–log between the
/// neighbouring points of its Pareto front (no other run both more accurate and cheaper);
/// nullopt when no run of the family is that accurate.
std::optional<double> cost_at_error(std::vector<std::pair<double, double>> points, double error) {
  std::sort(points.begin(), points.end());  // by error
  std::vector<std::pair<double, double>> front;
  for (const auto& p : points)
    if (front.empty() || p.second < front.back().second) front.push_back(p);
  if (front.empty() || error < front.front().first) return std::nullopt;
  for (std::size_t j = 0; j + 1 < front.size(); ++j) {
    const auto [e0, c0] = front[j];
    const auto [e1, c1] = front[j + 1];
    if (error > e1) continue;
    if (e1 <= e0) return c1;
    const double w = std::log(error / e0) / std::log(e1 / e0);
    return std::exp(std::log(c0) + w * (std::log(c1) - std::log(c0)));
  }
  return front.back().second;  // less accurate than every run asked for: the cheapest does it
}

void compare(StudyScene& scene) {
  std::vector<std::pair<double, double>> seconds, passes;
  for (const StudyRun& r : scene.runs) {
    if (r.family != "imex" || !r.completed || !(r.error_rms > 0.0)) continue;
    seconds.emplace_back(r.error_rms, r.cpu_seconds);
    passes.emplace_back(r.error_rms, static_cast<double>(r.force_passes));
  }
  for (const StudyRun& r : scene.runs) {
    if (r.family != "substep" || !r.completed) continue;
    EqualErrorRow row;
    row.substep_label = r.label;
    row.error = r.error_rms;
    row.substep_seconds = r.cpu_seconds;
    row.substep_passes = static_cast<double>(r.force_passes);
    const auto s = cost_at_error(seconds, r.error_rms);
    const auto p = cost_at_error(passes, r.error_rms);
    row.imex_reached = s.has_value() && p.has_value();
    if (row.imex_reached) {
      row.imex_seconds = *s;
      row.imex_passes = *p;
    }
    scene.comparison.push_back(row);
  }
}

void log_line(const DampingStudyOptions& o, const std::string& line) {
  if (o.log) o.log(line);
}

StudyRun record(const std::string& family, const std::string& label, const std::string& method,
                double parameter, const Outcome& out, const SceneGeometry& g, const state::Coords& ref) {
  StudyRun r;
  r.family = family;
  r.label = label;
  r.method = method;
  r.parameter = parameter;
  r.failure = out.failure;
  r.wall_seconds = out.seconds;
  r.cpu_seconds = out.cpu_seconds;
  r.force_passes = out.passes;
  r.steps = out.steps;
  r.explicit_evaluations = out.imex.explicit_evaluations;
  r.implicit_evaluations = out.imex.implicit_evaluations;
  r.jacobian_products = out.imex.jacobian_products;
  r.linear_iterations = out.imex.linear_iterations;
  r.nonlinear_iterations = out.imex.nonlinear_iterations;
  r.error_test_failures = out.imex.error_test_failures;
  r.completed = out.completed;
  if (out.completed) {
    const TrajectoryError e = trajectory_error(g, out.q, ref);
    r.error_rms = e.rms;
    r.error_max = e.max;
    r.error_piston = e.piston;
    if (!(e.max < kUnstableError)) {  // NaN included
      r.completed = false;
      r.failure = "unstable: a grain " + printf_text("%.2g", e.max) + " sigma1 from the reference at T";
    }
  }
  return r;
}

}  // namespace

DampingStudyResult run_damping_study(const DampingStudyOptions& options) {
  const std::filesystem::path folder = options.out.empty() ? std::filesystem::path("build/damping-study") : options.out;
  std::vector<std::string> overrides = {"grains.N=300", "box.Lx=8", "shear.U=14",
                                        "prepare.cache_dir=" + std::filesystem::absolute(folder / "prepared").string()};
  overrides.insert(overrides.end(), options.overrides.begin(), options.overrides.end());
  scene::SceneConfig scene = scene::load_scene({}, overrides);
  if (scene.contact.law != "hooke" || scene.contact.clip_attraction)
    throw core::ConfigError("damping-study: contact.law = " + scene.contact.law +
                            (scene.contact.clip_attraction ? " with clip_attraction" : "") +
                            ": the study is for the unclipped Hookean law");
  const double dt = scene.integrator.dt, skin = scene.integrator.skin, k = scene.contact.k;
  const Settings settings = settings_for(options.quick, dt);

  DampingStudyResult result;
  result.quick = options.quick;
  result.Lx = scene.box.Lx;
  result.U = scene.shear.U;
  result.k = k;
  result.dt = dt;
  result.horizon = settings.horizon;
  result.warmup = settings.warmup;

  // The scene itself must pass the stability check, as for `run`: its packing is prepared
  // with the explicit integrator at the scene's own γ', and its k is every study scene's. A
  // refused scene (contact.k = 2e50 needs 3.7e21 sub-steps) would otherwise prepare for ever
  // at the most sub-steps.
  const StabilityReport report = check_stability(scene);
  enforce(report, false, /*force_offered=*/false);

  // The prepared packing at the scene's own γ' (default 10: stable at Δt, cheap), as bench.
  SceneRandom random(static_cast<std::uint64_t>(scene.run.seed));
  SceneGeometry geometry = build_geometry(scene, random);
  const std::size_t n = geometry.grain_count();
  result.N = static_cast<std::int64_t>(n);
  const Hooke prepare_law{k, scene::resolved_gamma(scene)};
  const std::string key = preparation_key(scene);
  const auto file = preparation_file(scene.prepare.cache_dir, key);
  // The sub-steps each studied γ' needs: refused now, not after the preparation.
  std::vector<StudySubsteps> substeps_at;
  for (const double gamma : kStudiedGammas) substeps_at.push_back(study_substeps(gamma, k, dt, geometry.grains.mass));
  std::optional<PreparedState> prepared = load_prepared(file, key, geometry);
  if (!prepared) {
    log_line(options, "preparing the packing (N = " + std::to_string(n) + ", once; kept in " + file.string() + ")");
    prepared = run_preparation<Hooke, HalfStep>(
        scene, geometry, prepare_law, insert_grains(geometry, scene.prepare.insert_area_fraction, random), {},
        report.decision);
    save_prepared(file, key, *prepared, geometry);
  }
  result.prepared_file = file.string();
  if (!geometry.has_piston()) throw core::ConfigError("damping-study: walls.top = false: the study shears with the piston");
  state::Coords q0 = prepared->q, v0 = prepared->v;
  v0[geometry.piston_x_index()] = geometry.U;

  for (std::size_t g = 0; g < std::size(kStudiedGammas); ++g) {
    const double gamma = kStudiedGammas[g];
    const StudySubsteps& substeps = substeps_at[g];
    StudyScene st;
    st.gamma = gamma;
    const contact::PairClass gg{contact::effective_mass(geometry.grains.mass, geometry.grains.mass), k, gamma};
    const contact::PairClass gw{geometry.grains.mass, k, gamma};
    st.zeta_grain_grain = gg.damping_ratio();
    st.zeta_grain_wall = gw.damping_ratio();
    st.dt_crit_grain_grain = gg.critical_time_step();
    st.dt_crit_grain_wall = gw.critical_time_step();
    st.substeps_single_contact = substeps.single_contact;
    const std::string tag = "gamma' = " + format_double(gamma);

    // Warm-up: shear at this γ' far inside the explicit limit, from the prepared packing.
    StartState start{geometry, q0, v0, Hooke{k, gamma}};
    st.warmup_substeps = substeps.warmup;
    log_line(options, tag + ": warm-up " + format_double(settings.warmup) + " at dt/" + std::to_string(st.warmup_substeps));
    {
      const Outcome warm = run_substepped(start, dt, st.warmup_substeps, settings.warmup, skin, 1e9);
      if (!warm.completed) throw core::NumericalError("damping-study: the warm-up at " + tag + " " + warm.failure);
      start.q = warm.q;
      start.v = warm.v;
      neighbor::VerletList contacts(skin);
      contacts.rebuild(start.q, geometry.grains, geometry.box, geometry.bottom, geometry.top,
                       start.q[geometry.piston_x_index()], start.q[geometry.piston_y_index()]);
      const observe::Energies e = observe::energies(start.q, start.v, geometry, start.law, contacts);
      st.contacts_per_grain = n > 0 ? 2.0 * static_cast<double>(e.contacts) / static_cast<double>(n) : 0.0;
      // What a run of this scene would choose by itself (integrator.substeps = 0, stability.hpp).
      scene::SceneConfig at_gamma = scene;
      at_gamma.contact.gamma = gamma;
      at_gamma.contact.restitution.reset();
      at_gamma.contact.damping_ratio.reset();
      at_gamma.integrator.substeps = 0;
      st.substeps_auto = check_stability(at_gamma, max_coordination(start.q, geometry)).decision.substeps;
    }

    // The reference, and its own error (first order: ref(n) − ref(n/2) ≈ the error of ref(n/2),
    // twice that of ref(n)).
    log_line(options, tag + ": reference, half-step Verlet at dt/" + std::to_string(settings.reference_substeps));
    const Outcome ref = run_substepped(start, dt, settings.reference_substeps, settings.horizon, skin, 1e9);
    const Outcome ref_half = run_substepped(start, dt, settings.reference_substeps / 2, settings.horizon, skin, 1e9);
    if (!ref.completed || !ref_half.completed)
      throw core::NumericalError("damping-study: the reference at " + tag + " did not complete: " + ref.failure +
                                 ref_half.failure);
    st.reference_label = "HS n=" + std::to_string(settings.reference_substeps);
    st.reference_self_error = trajectory_error(geometry, ref_half.q, ref.q).rms;

    std::vector<std::int64_t> substeps_list = settings.substeps;
    substeps_list.push_back(st.substeps_auto);  // the run's own choice is always measured
    std::sort(substeps_list.begin(), substeps_list.end());
    substeps_list.erase(std::unique(substeps_list.begin(), substeps_list.end()), substeps_list.end());
    for (const std::int64_t substeps : substeps_list) {
      const Outcome out = run_substepped(start, dt, substeps, settings.horizon, skin, settings.time_budget);
      st.runs.push_back(record("substep", "HS n=" + std::to_string(substeps), "half_step_verlet",
                               static_cast<double>(substeps), out, geometry, ref.q));
      const StudyRun& r = st.runs.back();
      if (r.completed && st.substeps_min_completed == 0) st.substeps_min_completed = substeps;
      log_line(options, tag + ": " + r.label + (r.completed ? " error " + printf_text("%.3g", r.error_rms) : " " + r.failure) +
                            ", " + printf_text("%.3g", r.cpu_seconds) + " s CPU");
    }
    for (const auto& [label, imex] : settings.imex) {
      const Outcome out = run_imex(start, dt, imex, settings.horizon, skin, settings.time_budget);
      const double parameter = imex.fixed_step > 0.0 ? imex.fixed_step : imex.rtol;
      st.runs.push_back(record("imex", label, method_name(imex.method), parameter, out, geometry, ref.q));
      const StudyRun& r = st.runs.back();
      log_line(options, tag + ": " + r.label + (r.completed ? " error " + printf_text("%.3g", r.error_rms) : " " + r.failure) +
                            ", " + printf_text("%.3g", r.cpu_seconds) + " s CPU, " + std::to_string(r.force_passes) +
                            " force passes");
    }
    compare(st);
    result.scenes.push_back(std::move(st));
  }
  return result;
}

// ---------------------------------------------------------------------------------------------
// Output.

namespace {

std::string g3(double v) { return printf_text("%.3g", v); }
std::string count(std::int64_t v) { return std::to_string(v); }

const EqualErrorRow* row_for(const StudyScene& s, std::int64_t substeps) {
  const std::string label = "HS n=" + std::to_string(substeps);
  for (const EqualErrorRow& row : s.comparison)
    if (row.substep_label == label) return &row;
  return nullptr;
}

/// CPU microseconds per force pass of a run (the per-evaluation overhead of its integrator).
double micros_per_pass(const StudyRun& r) {
  return r.force_passes > 0 ? 1e6 * r.cpu_seconds / static_cast<double>(r.force_passes) : 0.0;
}

/// One sentence on the comparison at n (the run's automatic choice, or the smallest stable n).
std::string verdict(const StudyScene& s, std::int64_t substeps, const char* what) {
  const EqualErrorRow* row = row_for(s, substeps);
  if (row == nullptr) return std::string("n = ") + std::to_string(substeps) + " (" + what + ") did not complete";
  if (!row->imex_reached)
    return std::string("at n = ") + std::to_string(substeps) + " (" + what + ", RMS error " + g3(row->error) +
           " sigma1) no IMEX setting was as accurate";
  return std::string("at n = ") + std::to_string(substeps) + " (" + what + ", RMS error " + g3(row->error) +
         " sigma1) IMEX costs " + g3(row->ratio_seconds()) + "x the CPU time and " + g3(row->ratio_passes()) +
         "x the force passes of sub-stepping";
}

}  // namespace

std::string damping_study_table(const DampingStudyResult& r) {
  std::string out = "# dilatancy-sim " + std::string(core::build_info::version) +
                    " damping-study: N = " + std::to_string(r.N) + ", Lx = " + format_double(r.Lx) +
                    ", U = " + format_double(r.U) + ", k' = " + format_double(r.k) + ", dt = " + format_double(r.dt) +
                    ", horizon T = " + format_double(r.horizon) + (r.quick ? " (quick)" : "") + "\n";
  char line[400];
  for (const StudyScene& s : r.scenes) {
    std::snprintf(line, sizeof line,
                  "\n## gamma' = %g: zeta gg %.3g, gw %.3g; dt_crit gg %.3g, gw %.3g (single contact); "
                  "contacts/grain %.2f\n## reference %s (own error %.2g); smallest stable n measured %lld "
                  "(single-contact formula %lld, the run's automatic choice %lld)\n",
                  s.gamma, s.zeta_grain_grain, s.zeta_grain_wall, s.dt_crit_grain_grain, s.dt_crit_grain_wall,
                  s.contacts_per_grain, s.reference_label.c_str(), s.reference_self_error,
                  static_cast<long long>(s.substeps_min_completed), static_cast<long long>(s.substeps_single_contact),
                  static_cast<long long>(s.substeps_auto));
    out += line;
    std::snprintf(line, sizeof line, "%-26s %9s %9s %9s %8s %8s %9s %7s %7s %8s %7s\n", "setting", "err_rms", "err_max",
                  "err_Y", "cpu_s", "wall_s", "passes", "us/pass", "steps", "gmres", "newton");
    out += line;
    for (const StudyRun& run : s.runs) {
      if (!run.completed) {
        std::snprintf(line, sizeof line, "%-26s %.110s (%.3g s)\n", run.label.c_str(), run.failure.c_str(),
                      run.cpu_seconds);
      } else {
        std::snprintf(line, sizeof line, "%-26s %9.3g %9.3g %9.3g %8.3g %8.3g %9lld %7.1f %7lld %8lld %7lld\n",
                      run.label.c_str(), run.error_rms, run.error_max, run.error_piston, run.cpu_seconds,
                      run.wall_seconds, static_cast<long long>(run.force_passes), micros_per_pass(run),
                      static_cast<long long>(run.steps), static_cast<long long>(run.linear_iterations),
                      static_cast<long long>(run.nonlinear_iterations));
      }
      out += line;
    }
    out += "# equal error: IMEX cost (log-log on its Pareto front) at each sub-stepped run's RMS error\n";
    std::snprintf(line, sizeof line, "%-12s %10s %9s %10s %9s %10s %10s %12s\n", "substep", "error", "cpu_s", "passes",
                  "imex_cpu", "imex_pass", "ratio_cpu", "ratio_passes");
    out += line;
    for (const EqualErrorRow& row : s.comparison) {
      if (row.imex_reached)
        std::snprintf(line, sizeof line, "%-12s %10.3g %9.3g %10.0f %9.3g %10.0f %10.3g %12.3g\n",
                      row.substep_label.c_str(), row.error, row.substep_seconds, row.substep_passes, row.imex_seconds,
                      row.imex_passes, row.ratio_seconds(), row.ratio_passes());
      else
        std::snprintf(line, sizeof line, "%-12s %10.3g %9.3g %10.0f   (no IMEX run this accurate)\n",
                      row.substep_label.c_str(), row.error, row.substep_seconds, row.substep_passes);
      out += line;
    }
    out += "# " + verdict(s, s.substeps_auto, "the run's automatic choice") + "\n";
    out += "# " + verdict(s, s.substeps_min_completed, "the smallest stable n") + "\n";
  }
  out += "# ratio > 1: sub-stepping is cheaper at that error; passes = force evaluations (contact-list passes)\n";
  return out;
}

std::string damping_study_json(const DampingStudyResult& r) {
  core::JsonWriter j;
  j.begin_object().field("version", std::string(core::build_info::version));
  j.field("N", r.N).field("Lx", r.Lx).field("U", r.U).field("k", r.k).field("dt", r.dt);
  j.field("horizon", r.horizon).field("warmup", r.warmup).field("quick", r.quick);
  j.field("prepared_file", r.prepared_file).key("scenes").begin_array();
  for (const StudyScene& s : r.scenes) {
    j.begin_object().field("gamma", s.gamma).field("zeta_grain_grain", s.zeta_grain_grain);
    j.field("zeta_grain_wall", s.zeta_grain_wall).field("dt_crit_grain_grain", s.dt_crit_grain_grain);
    j.field("dt_crit_grain_wall", s.dt_crit_grain_wall).field("contacts_per_grain", s.contacts_per_grain);
    j.field("warmup_substeps", s.warmup_substeps).field("substeps_single_contact", s.substeps_single_contact);
    j.field("substeps_min_completed", s.substeps_min_completed).field("substeps_auto", s.substeps_auto);
    j.field("reference", s.reference_label).field("reference_self_error", s.reference_self_error);
    j.key("runs").begin_array();
    for (const StudyRun& run : s.runs) {
      j.begin_object().field("family", run.family).field("label", run.label).field("method", run.method);
      j.field("parameter", run.parameter).field("completed", run.completed);
      if (run.completed) {
        j.field("error_rms", run.error_rms).field("error_max", run.error_max).field("error_piston", run.error_piston);
      } else {
        j.key("error_rms").null().key("error_max").null().key("error_piston").null();
        j.field("failure", run.failure);
      }
      j.field("cpu_seconds", run.cpu_seconds).field("wall_seconds", run.wall_seconds);
      j.field("force_passes", run.force_passes).field("steps", run.steps);
      if (run.family == "imex") {
        j.field("explicit_evaluations", run.explicit_evaluations).field("implicit_evaluations", run.implicit_evaluations);
        j.field("jacobian_products", run.jacobian_products).field("linear_iterations", run.linear_iterations);
        j.field("nonlinear_iterations", run.nonlinear_iterations).field("error_test_failures", run.error_test_failures);
      }
      j.end_object();
    }
    j.end_array().key("equal_error").begin_array();
    for (const EqualErrorRow& row : s.comparison) {
      j.begin_object().field("substep", row.substep_label).field("error", row.error);
      j.field("substep_cpu_seconds", row.substep_seconds).field("substep_passes", row.substep_passes);
      j.field("imex_reached", row.imex_reached);
      if (row.imex_reached) {
        j.field("imex_cpu_seconds", row.imex_seconds).field("imex_passes", row.imex_passes);
        j.field("ratio_cpu", row.ratio_seconds()).field("ratio_passes", row.ratio_passes());
      }
      j.end_object();
    }
    j.end_array().end_object();
  }
  return j.end_array().end_object().str();
}

std::string damping_study_markdown(const DampingStudyResult& r, const std::string& command_line) {
  std::string md = "# Damping-dominated scenes: IMEX vs sub-stepping\n\n";
  md += "Written by `" + command_line + "` (dilatancy " + std::string(core::build_info::version) + ").\n\n";
  md += "Scene: the built-in scene with N = " + std::to_string(r.N) + ", Lx = " + format_double(r.Lx) +
        ", U = " + format_double(r.U) + ", k' = " + format_double(r.k) + ", Δt = " + format_double(r.dt) +
        "; prepared at γ' = 10, then sheared for " + format_double(r.warmup) +
        " at the studied γ' (sub-stepped far inside the explicit limit); every setting then runs T = " +
        format_double(r.horizon) + " from that state. Error: RMS over grains of the position difference at T from "
        "the reference (and the max, and the piston's |ΔY|). Cost: CPU time of the run on one core, and passes over "
        "the contact list (force evaluations). HS n: half-step Verlet at Δt/n (sub-stepping); ark324, ark436: "
        "adaptive ARKODE IMEX at that rtol; h=…: fixed step; kin-expl: q̇ = v in the explicit half "
        "(imex_grains.hpp).\n";
  for (const StudyScene& s : r.scenes) {
    md += "\n## γ' = " + format_double(s.gamma) + "\n\n";
    md += "ζ grain–grain " + g3(s.zeta_grain_grain) + ", grain–wall " + g3(s.zeta_grain_wall) +
          "; single-contact Δt_crit " + g3(s.dt_crit_grain_grain) + " (grain–grain), " + g3(s.dt_crit_grain_wall) +
          " (grain–wall); " + printf_text("%.2f", s.contacts_per_grain) + " contacts per grain. Reference " +
          s.reference_label + ", its own error ≈ " + g3(s.reference_self_error) +
          " σ1 (RMS distance to n_ref/2): errors near it are at the reference's floor. Smallest stable n measured: " +
          count(s.substeps_min_completed) + " (single-contact formula: " + count(s.substeps_single_contact) +
          "; the run's automatic choice, integrator.substeps = 0: " + count(s.substeps_auto) + ").\n\n";
    md += "| setting | RMS error [σ1] | max error | piston \\|ΔY\\| | CPU [s] | force passes | µs/pass | steps | "
          "GMRES its | Newton its |\n";
    md += "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const StudyRun& run : s.runs) {
      if (!run.completed) {
        md += "| " + run.label + " | " + run.failure.substr(0, 90) + " | | | " + g3(run.cpu_seconds) + " | | | | | |\n";
        continue;
      }
      const bool imex = run.family == "imex";
      md += "| " + run.label + " | " + g3(run.error_rms) + " | " + g3(run.error_max) + " | " + g3(run.error_piston) +
            " | " + g3(run.cpu_seconds) + " | " + count(run.force_passes) + " | " +
            printf_text("%.1f", micros_per_pass(run)) + " | " + count(run.steps) + " | " +
            (imex ? count(run.linear_iterations) : "—") + " | " + (imex ? count(run.nonlinear_iterations) : "—") + " |\n";
    }
    md += "\nEqual error (IMEX cost interpolated log–log on its Pareto front at each sub-stepped run's RMS error; "
          "ratio > 1: sub-stepping is cheaper):\n\n";
    md += "| sub-stepping | error [σ1] | CPU [s] | passes | IMEX CPU [s] | IMEX passes | ratio (CPU) | ratio (passes) |\n";
    md += "|---|---|---|---|---|---|---|---|\n";
    for (const EqualErrorRow& row : s.comparison) {
      md += "| " + row.substep_label + " | " + g3(row.error) + " | " + g3(row.substep_seconds) + " | " +
            printf_text("%.0f", row.substep_passes) + " | ";
      md += row.imex_reached ? g3(row.imex_seconds) + " | " + printf_text("%.0f", row.imex_passes) + " | " +
                                   g3(row.ratio_seconds()) + " | " + g3(row.ratio_passes()) + " |\n"
                             : "not reached | | | |\n";
    }
    md += "\n- " + verdict(s, s.substeps_auto, "the run's automatic choice") + ".\n";
    md += "- " + verdict(s, s.substeps_min_completed, "the smallest stable n") + ".\n";
  }
  return md;
}

std::string write_damping_study(const DampingStudyResult& r, const std::filesystem::path& folder,
                                const std::string& command_line) {
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (ec) throw core::IoError("damping-study: cannot create " + folder.string() + ": " + ec.message());
  {
    io::AtomicOutput out(folder / "damping_study.md");
    {
      std::FILE* f = std::fopen(out.temporary().c_str(), "w");
      if (f == nullptr) throw core::IoError("damping-study: cannot write " + out.temporary().string());
      const std::string md = damping_study_markdown(r, command_line);
      const bool ok = std::fwrite(md.data(), 1, md.size(), f) == md.size();
      if (std::fclose(f) != 0 || !ok) throw core::IoError("damping-study: writing " + out.temporary().string() + " failed");
    }
    out.commit();
  }
  const auto h5_path = folder / "damping_study.h5";
  {
    io::AtomicOutput out(h5_path);
    {
      io::H5File h5 = io::H5File::create(out.temporary());
      {
        const io::H5Group root = h5.root();
        io::write_provenance(root, "dilatancy-sim", "dilatancy.damping_study/1", command_line);
        root.attribute("N", r.N);
        root.attribute("Lx", r.Lx);
        root.attribute("U", r.U);
        root.attribute("k", r.k);
        root.attribute("dt", r.dt);
        root.attribute("horizon", r.horizon);
        root.attribute("warmup", r.warmup);
        root.attribute("quick", static_cast<std::int64_t>(r.quick ? 1 : 0));
        std::vector<double> gammas;
        for (const StudyScene& s : r.scenes) gammas.push_back(s.gamma);
        root.write("gamma", gammas, {"1", "the studied gamma' (one group scene_<i> each)"});
        for (std::size_t i = 0; i < r.scenes.size(); ++i) {
          const StudyScene& s = r.scenes[i];
          const io::H5Group g = root.create_group("scene_" + std::to_string(i));
          g.attribute("gamma", s.gamma);
          g.attribute("zeta_grain_grain", s.zeta_grain_grain);
          g.attribute("zeta_grain_wall", s.zeta_grain_wall);
          g.attribute("dt_crit_grain_grain", s.dt_crit_grain_grain);
          g.attribute("dt_crit_grain_wall", s.dt_crit_grain_wall);
          g.attribute("contacts_per_grain", s.contacts_per_grain);
          g.attribute("substeps_min_completed", s.substeps_min_completed);
          g.attribute("substeps_single_contact", s.substeps_single_contact);
          g.attribute("substeps_auto", s.substeps_auto);
          g.attribute("reference", std::string_view(s.reference_label));
          g.attribute("reference_self_error", s.reference_self_error);
          // Only completed runs carry numbers (never a NaN in a file); the others are listed apart.
          std::vector<std::string> label, family, failed, why;
          std::vector<double> rms, max, piston, cpu, wall, parameter;
          std::vector<std::int64_t> passes, steps, gmres, newton;
          for (const StudyRun& run : s.runs) {
            if (!run.completed) {
              failed.push_back(run.label);
              why.push_back(run.failure);
              continue;
            }
            label.push_back(run.label);
            family.push_back(run.family);
            rms.push_back(run.error_rms);
            max.push_back(run.error_max);
            piston.push_back(run.error_piston);
            cpu.push_back(run.cpu_seconds);
            wall.push_back(run.wall_seconds);
            parameter.push_back(run.parameter);
            passes.push_back(run.force_passes);
            steps.push_back(run.steps);
            gmres.push_back(run.linear_iterations);
            newton.push_back(run.nonlinear_iterations);
          }
          g.write_strings("label", label, {"1", "setting of each completed run"});
          g.write_strings("family", family, {"1", "substep (half-step Verlet at dt/n) or imex (ARKODE)"});
          g.write("parameter", parameter, {"1", "n, rtol, or the fixed step [time]"});
          g.write("error_rms", rms, {"sigma1", "RMS over grains of |r - r_ref| at the horizon"});
          g.write("error_max", max, {"sigma1", "max over grains of |r - r_ref| at the horizon"});
          g.write("error_piston", piston, {"sigma1", "|Y - Y_ref| at the horizon"});
          g.write("cpu_seconds", cpu, {"s", "CPU time of the run on one core"});
          g.write("wall_seconds", wall, {"s", "wall time of the run"});
          g.write("force_passes", passes, {"1", "passes over the contact list (force evaluations)"});
          g.write("steps", steps, {"1", "Verlet sub-steps or ARKODE internal steps"});
          g.write("linear_iterations", gmres, {"1", "GMRES iterations (imex)"});
          g.write("nonlinear_iterations", newton, {"1", "Newton iterations (imex)"});
          g.write_strings("failed_label", failed, {"1", "settings that did not complete or were unstable"});
          g.write_strings("failed_reason", why, {"1", "why each did not complete"});
          std::vector<std::string> compared;
          std::vector<double> error, sub_cpu, sub_passes, imex_cpu, imex_passes;
          for (const EqualErrorRow& row : s.comparison) {
            if (!row.imex_reached) continue;
            compared.push_back(row.substep_label);
            error.push_back(row.error);
            sub_cpu.push_back(row.substep_seconds);
            sub_passes.push_back(row.substep_passes);
            imex_cpu.push_back(row.imex_seconds);
            imex_passes.push_back(row.imex_passes);
          }
          const io::H5Group e = g.create_group("equal_error");
          e.write_strings("substep", compared, {"1", "sub-stepped run the row compares at"});
          e.write("error", error, {"sigma1", "its RMS error"});
          e.write("substep_cpu_seconds", sub_cpu, {"s", "its CPU time"});
          e.write("substep_passes", sub_passes, {"1", "its force passes"});
          e.write("imex_cpu_seconds", imex_cpu, {"s", "IMEX CPU time at that error (Pareto front, log-log)"});
          e.write("imex_passes", imex_passes, {"1", "IMEX force passes at that error"});
        }
      }
      h5.close();
    }
    out.commit();
  }
  try {
    io::run_plot_script("engine/plots/damping_study.py",
                        {h5_path.string(), (folder / "damping_study.png").string()});
  } catch (const core::IoError& e) {
    return e.what();
  }
  return {};
}

}  // namespace dilatancy::dynamics
