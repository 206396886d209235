#include "dilatancy/dynamics/bench.hpp"

#include <algorithm>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <chrono>
#include <cmath>
#include <sys/resource.h>

#include <cstdio>
#include <ctime>
#include <fstream>
#include <memory>
#include <optional>
#include <string_view>
#include <utility>
#include <variant>

#include "dilatancy/contact/any_law.hpp"
#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/core/median.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/prepare_protocol.hpp"
#include "dilatancy/dynamics/stability.hpp"
#include "dilatancy/dynamics/simulation.hpp"
#include "dilatancy/observe/energy.hpp"
#include "dilatancy/observe/profiles.hpp"
#include "dilatancy/parallel/thread_team.hpp"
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

  /// One result per round and thread count, in the order timed.
  std::vector<BenchResult> run() {
    BenchResult r;
    r.name = spec_.name;
    r.law = spec_.law;
    r.Lx = scene_.box.Lx;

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

    std::vector<std::int64_t> counts = options_.threads;
    if (counts.empty()) counts.push_back(scene_.integrator.threads);
    auto sim = std::make_unique<Sim>(geometry, law_, dt, scene_.integrator.skin, q, v);
    sample_every_ = std::max<std::int64_t>(1, std::llround(scene_.run.sample_dt / dt));
    rest_height_ = rest_height;
    start(*sim, static_cast<std::size_t>(counts.front()));
    r.sort_every = sim->sort_every();  // what the Simulation took (0 for odeint's stepper)

    const std::int64_t warmup = std::max<std::int64_t>(0, options_.warmup);
    const std::int64_t tiles = std::max<std::int64_t>(1, spec_.tiles);
    const std::int64_t timed_n = static_cast<std::int64_t>(n) * tiles;
    const std::int64_t steps = options_.steps > 0         ? options_.steps
                               : options_.grain_steps > 0 ? std::max<std::int64_t>(1, options_.grain_steps / timed_n)
                                                          : spec_.steps;
    const std::int64_t rounds = std::max<std::int64_t>(1, options_.repeat);
    log(spec_.name + ": warm-up " + std::to_string(warmup) + " steps, then " + std::to_string(rounds) +
        " round(s) of " + std::to_string(steps) + " timed steps per thread count");
    const auto warm_start = clock::now();
    run_steps(*sim, warmup);
    r.warmup = warmup;

    if (tiles > 1) {
      // Only the small case's state is kept while the memory baseline is read.
      SceneGeometry base = sim->geometry();
      state::Coords base_q = sim->positions(), base_v = sim->velocities();
      sim.reset();
      reset_peak_memory();
      r.memory_baseline_bytes = resident_memory().current;
      r.tiles = tiles;
      log(spec_.name + ": tiled " + std::to_string(tiles) + " times: " + std::to_string(timed_n) + " grains, Lx = " +
          format_double(base.box.Lx * static_cast<double>(tiles)) + "; warm-up " + std::to_string(kTiledWarmup) +
          " steps");
      Tiled tiled = tile(base, base_q, base_v, static_cast<std::size_t>(tiles));
      sim = std::make_unique<Sim>(std::move(tiled.geometry), law_, dt, scene_.integrator.skin, std::move(tiled.q),
                                  std::move(tiled.v));
      start(*sim, static_cast<std::size_t>(counts.front()));
      run_steps(*sim, kTiledWarmup);
      r.N = timed_n;
      r.Lx = sim->geometry().box.Lx;
      r.warmup += kTiledWarmup;
    }
    r.warmup_seconds = seconds_since(warm_start);

    std::vector<BenchResult> results;
    for (std::int64_t round = 0; round < rounds; ++round) {
      // Every other round in reverse, so a slow drift of the load does not favour one count.
      std::vector<std::int64_t> order = counts;
      if (round % 2 == 1) std::reverse(order.begin(), order.end());
      for (const std::int64_t threads : order) {
        sim->set_threads(static_cast<std::size_t>(threads));
        BenchResult timed = r;
        timed.threads = static_cast<int>(threads);
        timed.round = round;
        measure(*sim, steps, timed);
        results.push_back(std::move(timed));
      }
    }
    if (tiles > 1) {
      const ResidentMemory after = resident_memory();
      for (auto& x : results) {
        x.memory_peak_bytes = after.peak;
        x.bytes_per_grain = after.peak > 0 && x.memory_baseline_bytes > 0
                                ? static_cast<double>(after.peak - x.memory_baseline_bytes) / static_cast<double>(timed_n)
                                : 0.0;
      }
    }
    return results;
  }

 private:
  using Sim = Simulation<Law, Stepper, StepTiming>;

  /// The state of a run's shear phase at its start: lists, profiles, the energy reference.
  /// The first rebuild puts the grains in cell order (integrator.sort_every > 0), as a run's
  /// does: a tiled state, whose copies follow each other tile by tile, too.
  void start(Sim& sim, std::size_t threads) {
    sim.set_threads(threads);
    sim.set_sort_every(scene_.integrator.sort_every);
    const SceneGeometry& g = sim.geometry();
    profiles_.emplace(scene_.run.profile_bins, profile_top(g, sim.positions()), g.box.Lx);
    sim.rebuild_neighbors();
    energy0_ = observe::energies(sim.positions(), sim.velocities(), g, law_, sim.neighbors()).total();
  }

  struct Tiled {
    SceneGeometry geometry;
    state::Coords q, v;
  };
  /// `copies` copies of (g, q, v) side by side along x (see BenchCaseSpec): grain c·n + i is
  /// grain i moved by c·Lx, the wall disks likewise; the piston keeps its (X, Y) and velocity
  /// (its disks are tiled), its mass and load grow by `copies`.
  static Tiled tile(const SceneGeometry& g, const state::Coords& q, const state::Coords& v, std::size_t copies) {
    const std::size_t n = g.grain_count();
    const double Lx = g.box.Lx;
    Tiled t;
    SceneGeometry& out = t.geometry;
    out = g;
    out.box = scene::Box{Lx * static_cast<double>(copies)};
    out.piston_mass = g.piston_mass * static_cast<double>(copies);
    out.piston_load = g.piston_load * static_cast<double>(copies);
    out.grains.radius.clear();
    out.grains.species.clear();
    for (scene::WallRow* row : {&out.bottom, &out.top}) {
      row->x.clear();
      row->radius.clear();
    }
    for (std::size_t c = 0; c < copies; ++c) {
      const double shift = Lx * static_cast<double>(c);
      out.grains.radius.insert(out.grains.radius.end(), g.grains.radius.begin(), g.grains.radius.end());
      out.grains.species.insert(out.grains.species.end(), g.grains.species.begin(), g.grains.species.end());
      for (const auto& [from, to] : {std::pair{&g.bottom, &out.bottom}, std::pair{&g.top, &out.top}}) {
        for (const double x : from->x) to->x.push_back(x + shift);  // ascending, as a row must be
        to->radius.insert(to->radius.end(), from->radius.begin(), from->radius.end());
      }
    }
    const std::size_t m = n * copies;
    t.q.assign(out.state_size(), 0.0);
    t.v.assign(out.state_size(), 0.0);
    for (std::size_t c = 0; c < copies; ++c) {
      const double shift = Lx * static_cast<double>(c);
      for (std::size_t i = 0; i < n; ++i) {
        t.q[c * n + i] = q[i] + shift;
        t.q[m + c * n + i] = q[n + i];
        t.v[c * n + i] = v[i];
        t.v[m + c * n + i] = v[n + i];
      }
    }
    if (g.has_piston()) {
      for (std::size_t k = 0; k < 2; ++k) {
        t.q[out.piston_x_index() + k] = q[g.piston_x_index() + k];
        t.v[out.piston_x_index() + k] = v[g.piston_x_index() + k];
      }
    }
    return t;
  }

  /// The timed loop, out of line so that a profiler can be told to collect only inside it
  /// (valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*timed_steps*').
  [[gnu::noinline]] void timed_steps(Sim& sim, std::int64_t steps) { run_steps(sim, steps); }

  /// Times `steps` steps from the current state and fills r's figures.
  void measure(Sim& sim, std::int64_t steps, BenchResult& r) {
    const std::size_t n = sim.geometry().grain_count();
    sim.timing().reset();
    observables_seconds_ = 0.0;
    samples_ = 0;
    const std::uint64_t rebuilds_before = sim.neighbors().rebuild_count();
    const std::clock_t cpu_start = std::clock();
    const auto start = clock::now();
    timed_steps(sim, steps);
    const double total = seconds_since(start);
    const double cpu = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    // Process CPU time: with T threads up to T per wall second; shown per thread.
    r.cpu_use = total > 0.0 ? cpu / total / static_cast<double>(sim.threads()) : 0.0;

    const StepTiming& t = sim.timing();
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
  }

  void run_steps(Sim& sim, std::int64_t steps) {
    const std::size_t n = sim.geometry().grain_count();
    for (std::int64_t k = 0; k < steps; ++k) {
      sim.step();
      const std::int64_t step = sim.step_count();
      if (step % sample_every_ != 0) continue;
      const auto start = clock::now();
      // What ShearRun::sample computes (the values it would append to the file), as there with
      // the profiles beside the check and the energies and through a const view.
      const Sim& state = sim;
      const auto& g = state.geometry();
      observe::Energies e;
      // Unset, profile_start is the run's half duration; the bench has none, so it profiles from the start.
      const bool profiling = !scene_.run.profile_start || state.time() >= *scene_.run.profile_start;
      observe::add_profiles_beside(sim, profiling ? &*profiles_ : nullptr, [&] {
        require_finite(state.positions(), state.velocities(), n, step);
        e = observe::energies(state.positions(), state.velocities(), g, law_, state.neighbors());
      });
      const double Y = g.has_piston() ? state.positions()[g.piston_y_index()] : 0.0;
      delta_sum_ += Y - rest_height_;
      residual_ = e.total() - energy0_ - sim.account().net_input();
      last_contacts_ = e.contacts;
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
  std::optional<observe::ProfileAccumulator> profiles_;
  std::int64_t sample_every_ = 100;
  double energy0_ = 0.0, rest_height_ = 0.0;
  double observables_seconds_ = 0.0;
  std::int64_t samples_ = 0;
  std::size_t last_contacts_ = 0;
  double delta_sum_ = 0.0, residual_ = 0.0;  // computed as a run would; kept so nothing is elided
};

}  // namespace

ResidentMemory resident_memory() {
  ResidentMemory m;
  std::ifstream status("/proc/self/status");
  std::string line;
  const auto kilobytes = [&](std::string_view key) -> std::optional<std::int64_t> {
    if (line.rfind(key, 0) != 0) return std::nullopt;
    return std::stoll(line.substr(key.size())) * 1024;
  };
  while (std::getline(status, line)) {
    if (const auto rss = kilobytes("VmRSS:")) m.current = *rss;
    if (const auto hwm = kilobytes("VmHWM:")) m.peak = *hwm;
  }
  if (m.peak < 0) {  // no /proc: the process's peak, never reset
    rusage usage{};
    if (getrusage(RUSAGE_SELF, &usage) == 0) m.peak = static_cast<std::int64_t>(usage.ru_maxrss) * 1024;
  }
  return m;
}

bool reset_peak_memory() {
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";  // proc(5): "reset the peak resident set size (VmHWM) to the current one"
  clear.flush();
  return static_cast<bool>(clear);
}

std::vector<BenchCaseSpec> default_bench_cases() {
  // Timed steps: ~5 s each on one idle core of the 2-core VM of docs/performance.md.
  return {
      {"n4000_hooke", 4000, 60.0, "hooke", 60000},
      {"n4000_hertz", 4000, 60.0, "hertz", 50000},
      {"n1000_hooke", 1000, 15.0, "hooke", 240000},
      {"n16000_hooke", 16000, 240.0, "hooke", 12000},
  };
}

std::vector<BenchCaseSpec> scale_bench_cases() {
  // N = 4000 (Lx = 60) tiled; timed steps: 2.4e8 grain-steps, as n4000_hooke's default.
  std::vector<BenchCaseSpec> cases;
  for (const std::int64_t tiles : {4, 16, 64, 250}) {
    const std::int64_t n = 4000 * tiles;
    cases.push_back({"n" + std::to_string(n) + "_tiled", 4000, 60.0, "hooke", 240000000 / n, tiles});
  }
  return cases;
}

std::vector<BenchResult> run_bench(const BenchOptions& options) {
  std::vector<BenchCaseSpec> all = default_bench_cases();
  for (auto& c : scale_bench_cases()) all.push_back(std::move(c));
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
  if (options.only.empty()) cases = default_bench_cases();
  if (options.steps < 0) throw core::ConfigError("bench: --steps must be >= 0");
  if (options.warmup < 0) throw core::ConfigError("bench: --warmup must be >= 0");
  if (options.grain_steps < 0) throw core::ConfigError("bench: --grain-steps must be >= 0");
  if (options.repeat < 1) throw core::ConfigError("bench: --repeat " + std::to_string(options.repeat) +
                                                  ": expected an integer >= 1");
  for (const std::int64_t t : options.threads)
    if (t < 1 || t > static_cast<std::int64_t>(parallel::ThreadTeam::kMaxSize))
      throw core::ConfigError("bench: --threads " + std::to_string(t) + ": expected an integer in [1, " +
                              std::to_string(parallel::ThreadTeam::kMaxSize) + "]");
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
    std::vector<BenchResult> timed = std::visit(
        [&](const auto& l, const auto& s) {
          using Law = std::decay_t<decltype(l)>;
          using Stepper = std::decay_t<decltype(s)>;
          return BenchRun<Law, Stepper>(scene, spec, options, l).run();
        },
        law, stepper);
    results.insert(results.end(), timed.begin(), timed.end());
  }
  return results;
}

std::vector<BenchSpeedup> bench_speedups(const std::vector<BenchResult>& results) {
  using core::median;
  std::vector<BenchSpeedup> out;
  std::vector<std::string> names;
  for (const auto& r : results)
    if (std::find(names.begin(), names.end(), r.name) == names.end()) names.push_back(r.name);
  for (const auto& name : names) {
    // Thread counts in the order of round 0, the first being the reference.
    std::vector<int> counts;
    for (const auto& r : results)
      if (r.name == name && r.round == 0) counts.push_back(r.threads);
    const auto rate = [&](int threads, std::int64_t round) {
      for (const auto& r : results)
        if (r.name == name && r.threads == threads && r.round == round) return r.steps_per_second;
      return 0.0;
    };
    std::int64_t rounds = 0;
    for (const auto& r : results)
      if (r.name == name) rounds = std::max(rounds, r.round + 1);
    std::vector<double> first;
    for (std::int64_t k = 0; k < rounds; ++k) first.push_back(rate(counts.front(), k));
    const double first_median = median(first);
    for (const int threads : counts) {
      BenchSpeedup s;
      s.name = name;
      s.threads = threads;
      std::vector<double> rates;
      for (std::int64_t k = 0; k < rounds; ++k) {
        rates.push_back(rate(threads, k));
        s.round_ratios.push_back(first[static_cast<std::size_t>(k)] > 0 ? rates.back() / first[static_cast<std::size_t>(k)] : 0.0);
      }
      s.median_steps_per_second = median(rates);
      s.ratio = first_median > 0 ? s.median_steps_per_second / first_median : 0.0;
      s.median_round_ratio = median(s.round_ratios);
      out.push_back(std::move(s));
    }
  }
  return out;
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
    j.field("round", r.round).field("tiles", r.tiles).field("sort_every", r.sort_every);
    j.field("memory_baseline_bytes", r.memory_baseline_bytes).field("memory_peak_bytes", r.memory_peak_bytes);
    j.field("bytes_per_grain", r.bytes_per_grain);
    j.end_object();
  }
  j.end_array().key("speedups").begin_array();
  for (const auto& s : bench_speedups(results)) {
    j.begin_object().field("name", s.name).field("threads", s.threads);
    j.field("median_steps_per_second", s.median_steps_per_second).field("ratio", s.ratio);
    j.key("round_ratios").array(s.round_ratios).field("median_round_ratio", s.median_round_ratio).end_object();
  }
  return j.end_array().end_object().str();
}

std::string bench_table(const std::vector<BenchResult>& results) {
  std::string out = "# dilatancy-sim " + std::string(core::build_info::version) +
                    " bench: sheared scene (U = 14, gamma' = 10 unless --set)\n";
  char line[320];
  std::snprintf(line, sizeof line, "%-13s %6s %6s %5s %3s %5s %7s %9s %9s %4s %8s %7s | %6s %6s %6s %6s %6s %6s\n",
                "case", "N", "law", "Lx", "thr", "round", "steps", "steps/s", "ns/(N*st)", "cpu%", "rebuilds",
                "pairs/N", "forces", "nb-chk", "nb-reb", "integr", "observ", "other");
  out += line;
  for (const auto& r : results) {
    const auto& t = r.time;
    const double pct = t.total > 0 ? 100.0 / t.total : 0.0;
    std::snprintf(line, sizeof line,
                  "%-13s %6lld %6s %5.0f %3d %5lld %7lld %9.0f %9.2f %4.0f %8lld %7.2f | %5.1f%% %5.1f%% %5.1f%% "
                  "%5.1f%% %5.1f%% %5.1f%%\n",
                  r.name.c_str(), static_cast<long long>(r.N), r.law.c_str(), r.Lx, r.threads,
                  static_cast<long long>(r.round), static_cast<long long>(r.steps), r.steps_per_second,
                  r.ns_per_grain_step, 100.0 * r.cpu_use, static_cast<long long>(r.rebuilds), r.listed_pairs_per_grain,
                  t.forces * pct, t.neighbor_check * pct, t.neighbor_rebuild * pct, t.integration * pct,
                  t.observables * pct, t.other * pct);
    out += line;
  }
  out +=
      "# breakdown: share of the timed wall time (sums to 100%); nb-chk/nb-reb: neighbour-list checks\n"
      "# (every step) and rebuilds; integr: the stepper's vector updates + energy account; observ: the\n"
      "# samples (every run.sample_dt: finite check, energies, profiles); other: the loop, clock reads;\n"
      "# on 2+ threads the closing kick, and in it the check's pass over the grains, runs in the force\n"
      "# evaluation's chunks: under forces;\n"
      "# pairs/N: Verlet-list pairs (grain-grain + grain-wall) per grain at the end; cpu%: CPU time\n"
      "# over wall time of the timed steps, per thread (below 100: descheduled by other load)\n";
  bool memory_header = false;
  for (const auto& r : results) {
    if (r.tiles <= 1 || r.round != 0 || r.threads != results.front().threads) continue;
    if (!memory_header) {
      out += "# memory of the tiled cases: resident before tiling (baseline), peak from there to the end\n";
      memory_header = true;
    }
    std::snprintf(line, sizeof line, "%-15s N %8lld  baseline %8.1f MB  peak %8.1f MB  (peak - baseline)/N %6.1f bytes per grain\n",
                  r.name.c_str(), static_cast<long long>(r.N), static_cast<double>(r.memory_baseline_bytes) / 1e6,
                  static_cast<double>(r.memory_peak_bytes) / 1e6, r.bytes_per_grain);
    out += line;
  }
  const std::vector<BenchSpeedup> speedups = bench_speedups(results);
  bool several = false;
  for (const auto& s : speedups) several = several || s.threads != speedups.front().threads;
  if (!several) return out;
  out += "# thread counts side by side (median steps/s over the rounds; ratio to the first count's; the median of\n"
         "# each round's own ratio, which a host's slow spells disturb less: many short rounds measure best)\n";
  for (const auto& s : speedups) {
    std::string rounds;
    for (const double x : s.round_ratios) {
      std::snprintf(line, sizeof line, "%s%.3f", rounds.empty() ? "" : " / ", x);
      rounds += line;
    }
    std::snprintf(line, sizeof line, "%-13s threads %2d  %9.0f steps/s  ratio %.3f  rounds' median %.3f  (rounds: %s)\n",
                  s.name.c_str(), s.threads, s.median_steps_per_second, s.ratio, s.median_round_ratio, rounds.c_str());
    out += line;
  }
  return out;
}

}  // namespace dilatancy::dynamics
