#include "dilatancy/dynamics/bench.hpp"

#include <algorithm>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <optional>
#include <variant>

#include "dilatancy/contact/any_law.hpp"
#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/prepare_protocol.hpp"
#include "dilatancy/dynamics/stability.hpp"
#include "dilatancy/dynamics/simulation.hpp"
#include "dilatancy/observe/energy.hpp"
#include "dilatancy/observe/profiles.hpp"
#include "dilatancy/scene/scene_config.hpp"

namespace dilatancy::dynamics {

namespace {

using clock = std::chrono::steady_clock;
using core::format_double;

double seconds_since(clock::time_point start) {
  return std::chrono::duration<double>(clock::now() - start).count();
}

using HalfStep = HalfStepVerlet<state::Coords>;
using OdeintVerlet = boost::numeric::odeint::velocity_verlet<state::Coords>;
using AnyStepper = std::variant<HalfStep, OdeintVerlet>;

/// The shear phase of ShearRun::run without its file: the same initial state (prepared packing
/// from the cache, piston set moving at U), the same step loop and the same sampling
/// (finite check, energies and residual, profiles) at the same cadence.
template <contact::NormalLaw Law, class Stepper>
class BenchRun {
 public:
  BenchRun(scene::SceneConfig& scene, const BenchCaseSpec& spec, const BenchOptions& options, Law law)
      : scene_(scene), spec_(spec), options_(options), law_(law) {}

  BenchResult run() {
    BenchResult r;
    r.name = spec_.name;
    r.law = spec_.law;
    r.Lx = scene_.box.Lx;
    r.threads = 1;

    SceneRandom random(static_cast<std::uint64_t>(scene_.run.seed));
    SceneGeometry geometry = build_geometry(scene_, random);
    const std::size_t n = geometry.grain_count();
    r.N = static_cast<std::int64_t>(n);
    const double dt = scene_.integrator.dt;

    // The prepared packing: from the cache, or prepared once and saved there.
    const std::string key = preparation_key(scene_);
    const auto file = preparation_file(scene_.prepare.cache_dir, key);
    const auto prepare_start = clock::now();
    std::optional<PreparedState> prepared = load_prepared(file, key, geometry);
    if (!prepared) {
      log("preparing " + spec_.name + " (N = " + std::to_string(n) + ", once; kept in " + file.string() + ")");
      auto last = clock::now();
      prepared = run_preparation<Law, Stepper>(
          scene_, geometry, law_, insert_grains(geometry, scene_.prepare.insert_area_fraction, random),
          [&](std::string_view phase, double t, double figure) {
            if (clock::now() - last < std::chrono::seconds(10)) return;
            last = clock::now();
            log("  " + std::string(phase) + " t = " + format_double(std::round(t * 100) / 100) + " (" +
                format_double(figure) + ")");
          },
          check_stability(scene_).decision);
      save_prepared(file, key, *prepared, geometry);
    }
    r.prepare_seconds = seconds_since(prepare_start);
    r.prepared_reused = prepared->reused;
    r.prepared_file = file;
    state::Coords q = prepared->q, v = prepared->v;
    const double rest_height = prepared->rest_height;
    if (geometry.has_piston()) {
      if (scene_.piston.Y0) q[geometry.piston_y_index()] = *scene_.piston.Y0;
      v[geometry.piston_x_index()] = geometry.U;
      if (!geometry.piston_free) v[geometry.piston_y_index()] = 0.0;
    }

    Simulation<Law, Stepper, StepTiming> sim(geometry, law_, dt, scene_.integrator.skin, q, v);
    sample_every_ = std::max<std::int64_t>(1, std::llround(scene_.run.sample_dt / dt));
    observe::ProfileAccumulator profiles(scene_.run.profile_bins, profile_top(geometry, sim.positions()),
                                         geometry.box.Lx);
    sim.rebuild_neighbors();
    energy0_ = observe::energies(sim.positions(), sim.velocities(), sim.geometry(), law_, sim.neighbors()).total();
    rest_height_ = rest_height;

    const std::int64_t warmup = std::max<std::int64_t>(0, options_.warmup);
    const std::int64_t steps = options_.steps > 0 ? options_.steps : spec_.steps;
    log(spec_.name + ": warm-up " + std::to_string(warmup) + " steps, then " + std::to_string(steps) +
        " timed steps");
    const auto warm_start = clock::now();
    run_steps(sim, profiles, warmup);
    r.warmup_seconds = seconds_since(warm_start);

    sim.timing().reset();
    observables_seconds_ = 0.0;
    samples_ = 0;
    const std::uint64_t rebuilds_before = sim.neighbors().rebuild_count();
    const std::clock_t cpu_start = std::clock();
    const auto start = clock::now();
    timed_steps(sim, profiles, steps);
    const double total = seconds_since(start);
    const double cpu = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    r.cpu_use = total > 0.0 ? cpu / total : 0.0;

    const StepTiming& t = sim.timing();
    r.warmup = warmup;
    r.steps = steps;
    r.samples = samples_;
    r.rebuilds = static_cast<std::int64_t>(sim.neighbors().rebuild_count() - rebuilds_before);
    r.contacts_per_grain = n > 0 ? 2.0 * static_cast<double>(last_contacts_) / static_cast<double>(n) : 0.0;
    const auto& nb = sim.neighbors();
    r.listed_pairs_per_grain =
        n > 0 ? static_cast<double>(nb.grain_pairs().size() + nb.bottom_pairs().size() + nb.top_pairs().size()) /
                    static_cast<double>(n)
              : 0.0;
    r.steps_per_second = total > 0.0 ? static_cast<double>(steps) / total : 0.0;
    r.ns_per_grain_step = r.steps_per_second > 0.0 && n > 0
                              ? 1e9 / (r.steps_per_second * static_cast<double>(n))
                              : 0.0;
    BenchBreakdown& b = r.time;
    b.total = total;
    b.forces = t.forces;
    b.neighbor_check = t.neighbor_check;
    b.neighbor_rebuild = t.neighbor_rebuild;
    b.integration = (t.stepping - t.forces) + t.bookkeeping;
    b.observables = observables_seconds_;
    b.other = total - (b.forces + b.neighbor_check + b.neighbor_rebuild + b.integration + b.observables);
    return r;
  }

 private:
  using Sim = Simulation<Law, Stepper, StepTiming>;

  /// The timed loop, out of line so that a profiler can be told to collect only inside it
  /// (valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*timed_steps*').
  [[gnu::noinline]] void timed_steps(Sim& sim, observe::ProfileAccumulator& profiles, std::int64_t steps) {
    run_steps(sim, profiles, steps);
  }

  void run_steps(Sim& sim, observe::ProfileAccumulator& profiles, std::int64_t steps) {
    const std::size_t n = sim.geometry().grain_count();
    for (std::int64_t k = 0; k < steps; ++k) {
      sim.step();
      const std::int64_t step = sim.step_count();
      if (step % sample_every_ != 0) continue;
      const auto start = clock::now();
      require_finite(sim.positions(), sim.velocities(), n, step);
      // What ShearRun::sample computes (the values it would append to the file).
      const observe::Energies e =
          observe::energies(sim.positions(), sim.velocities(), sim.geometry(), law_, sim.neighbors());
      const auto& g = sim.geometry();
      const double Y = g.has_piston() ? sim.positions()[g.piston_y_index()] : 0.0;
      delta_sum_ += Y - rest_height_;
      residual_ = e.total() - energy0_ - sim.account().net_input();
      last_contacts_ = e.contacts;
      if (sim.time() >= scene_.run.profile_start) profiles.add(sim.positions(), sim.velocities(), g);
      observables_seconds_ += seconds_since(start);
      ++samples_;
    }
  }

  static void require_finite(const state::Coords& q, const state::Coords& v, std::size_t n, std::int64_t step) {
    for (std::size_t k = 0; k < q.size(); ++k)
      if (!std::isfinite(q[k]) || !std::isfinite(v[k]))
        throw core::NumericalError("bench: non-finite state (entry " + std::to_string(k) + " of " +
                                   std::to_string(2 * n) + " grain coordinates + piston) at step " +
                                   std::to_string(step));
  }

  static double profile_top(const SceneGeometry& g, const state::Coords& q) {
    if (g.has_piston()) return 1.5 * q[g.piston_y_index()];
    double top = 1.0;
    for (std::size_t i = 0; i < g.grain_count(); ++i) top = std::max(top, q[g.grain_count() + i]);
    return 1.5 * top;
  }

  void log(const std::string& line) const {
    if (options_.log) options_.log(line);
  }

  scene::SceneConfig& scene_;
  const BenchCaseSpec& spec_;
  const BenchOptions& options_;
  Law law_;
  std::int64_t sample_every_ = 100;
  double energy0_ = 0.0, rest_height_ = 0.0;
  double observables_seconds_ = 0.0;
  std::int64_t samples_ = 0;
  std::size_t last_contacts_ = 0;
  double delta_sum_ = 0.0, residual_ = 0.0;  // computed as a run would; kept so nothing is elided
};

}  // namespace

std::vector<BenchCaseSpec> default_bench_cases() {
  // Timed steps: ~5 s each on one idle core of the 2-core VM of docs/performance.md.
  return {
      {"n4000_hooke", 4000, 60.0, "hooke", 60000},
      {"n4000_hertz", 4000, 60.0, "hertz", 50000},
      {"n1000_hooke", 1000, 15.0, "hooke", 240000},
      {"n16000_hooke", 16000, 240.0, "hooke", 12000},
  };
}

std::vector<BenchResult> run_bench(const BenchOptions& options) {
  const std::vector<BenchCaseSpec> all = default_bench_cases();
  std::vector<BenchCaseSpec> cases;
  for (const auto& name : options.only) {
    const auto it = std::find_if(all.begin(), all.end(), [&](const BenchCaseSpec& c) { return c.name == name; });
    if (it == all.end()) {
      std::string names;
      for (const auto& c : all) names += (names.empty() ? "" : " ") + c.name;
      throw core::ConfigError("bench: unknown case '" + name + "' (cases: " + names + ")");
    }
    cases.push_back(*it);
  }
  if (options.only.empty()) cases = all;
  if (options.steps < 0) throw core::ConfigError("bench: --steps must be >= 0");
  if (options.warmup < 0) throw core::ConfigError("bench: --warmup must be >= 0");
  const std::filesystem::path cache = options.cache.empty() ? std::filesystem::path("build/bench-cache")
                                                            : options.cache;

  std::vector<BenchResult> results;
  for (const BenchCaseSpec& spec : cases) {
    std::vector<std::string> overrides = {"grains.N=" + std::to_string(spec.N),
                                          "box.Lx=" + format_double(spec.Lx),
                                          "contact.law=" + spec.law,
                                          "prepare.cache_dir=" + std::filesystem::absolute(cache).string()};
    overrides.insert(overrides.end(), options.overrides.begin(), options.overrides.end());
    scene::SceneConfig scene = scene::load_scene({}, overrides);
    const contact::AnyLaw law = contact::make_law(scene.contact.law, scene.contact.k,
                                                  scene::resolved_gamma(scene), scene.contact.clip_attraction);
    const AnyStepper stepper = scene.integrator.stepper == "velocity_verlet" ? AnyStepper{OdeintVerlet{}}
                                                                             : AnyStepper{HalfStep{}};
    results.push_back(std::visit(
        [&](const auto& l, const auto& s) {
          using Law = std::decay_t<decltype(l)>;
          using Stepper = std::decay_t<decltype(s)>;
          return BenchRun<Law, Stepper>(scene, spec, options, l).run();
        },
        law, stepper));
  }
  return results;
}

std::string bench_json(const std::vector<BenchResult>& results) {
  core::JsonWriter j;
  j.begin_object().field("version", std::string(core::build_info::version)).key("cases").begin_array();
  for (const auto& r : results) {
    const auto& t = r.time;
    const double total = t.total > 0 ? t.total : 1.0;
    j.begin_object().field("name", r.name).field("N", r.N).field("law", r.law).field("threads", r.threads);
    j.field("steps_per_second", r.steps_per_second).field("ns_per_grain_step", r.ns_per_grain_step);
    j.field("cpu_use", r.cpu_use).field("Lx", r.Lx).field("steps", r.steps).field("warmup", r.warmup).field("seconds", t.total);
    j.field("samples", r.samples).field("rebuilds", r.rebuilds);
    j.field("contacts_per_grain", r.contacts_per_grain).field("listed_pairs_per_grain", r.listed_pairs_per_grain);
    j.key("fractions").begin_object().field("forces", t.forces / total);
    j.field("neighbor_check", t.neighbor_check / total).field("neighbor_rebuild", t.neighbor_rebuild / total);
    j.field("integration", t.integration / total).field("observables", t.observables / total);
    j.field("other", t.other / total).end_object();
    j.field("prepared_file", r.prepared_file.string()).field("prepared_reused", r.prepared_reused);
    j.end_object();
  }
  return j.end_array().end_object().str();
}

std::string bench_table(const std::vector<BenchResult>& results) {
  std::string out = "# dilatancy-sim " + std::string(core::build_info::version) +
                    " bench: sheared scene (U = 14, gamma' = 10 unless --set), 1 thread\n";
  char line[320];
  std::snprintf(line, sizeof line, "%-13s %6s %6s %5s %7s %9s %9s %4s %8s %7s | %6s %6s %6s %6s %6s %6s\n", "case",
                "N", "law", "Lx", "steps", "steps/s", "ns/(N*st)", "cpu%", "rebuilds", "pairs/N", "forces", "nb-chk",
                "nb-reb", "integr", "observ", "other");
  out += line;
  for (const auto& r : results) {
    const auto& t = r.time;
    const double pct = t.total > 0 ? 100.0 / t.total : 0.0;
    std::snprintf(line, sizeof line,
                  "%-13s %6lld %6s %5.0f %7lld %9.0f %9.2f %4.0f %8lld %7.2f | %5.1f%% %5.1f%% %5.1f%% %5.1f%% %5.1f%% "
                  "%5.1f%%\n",
                  r.name.c_str(), static_cast<long long>(r.N), r.law.c_str(), r.Lx, static_cast<long long>(r.steps),
                  r.steps_per_second, r.ns_per_grain_step, 100.0 * r.cpu_use, static_cast<long long>(r.rebuilds),
                  r.listed_pairs_per_grain, t.forces * pct, t.neighbor_check * pct, t.neighbor_rebuild * pct,
                  t.integration * pct, t.observables * pct, t.other * pct);
    out += line;
  }
  out +=
      "# breakdown: share of the timed wall time (sums to 100%); nb-chk/nb-reb: neighbour-list checks\n"
      "# (every step) and rebuilds; integr: the stepper's vector updates + energy account; observ: the\n"
      "# samples (every run.sample_dt: finite check, energies, profiles); other: the loop, clock reads;\n"
      "# pairs/N: Verlet-list pairs (grain-grain + grain-wall) per grain at the end; cpu%: CPU time\n"
      "# over wall time of the timed steps (below 100: descheduled by other load)\n";
  return out;
}

}  // namespace dilatancy::dynamics
