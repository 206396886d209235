#include "dilatancy/dynamics/run.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/numeric/odeint/stepper/velocity_verlet.hpp>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <numbers>
#include <optional>
#include <tuple>
#include <variant>

#include "dilatancy/contact/any_law.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/dynamics/half_step_verlet.hpp"
#include "dilatancy/dynamics/prepare_protocol.hpp"
#include "dilatancy/dynamics/stability.hpp"
#include "dilatancy/io/checkpoint.hpp"
#include "dilatancy/io/run_file.hpp"
#include "dilatancy/observe/energy.hpp"
#include "dilatancy/observe/profiles.hpp"
#include "dilatancy/sweep/file_lock.hpp"

namespace dilatancy::dynamics {

namespace {

using core::format_double;
using core::ConfigError;
using core::NumericalError;

/// The one piece of global state: a signal handler can only set a flag.
std::atomic<int> g_stop_signal{0};
extern "C" void on_stop_signal(int signal) { g_stop_signal.store(signal); }

using HalfStep = HalfStepVerlet<state::Coords>;
using OdeintVerlet = boost::numeric::odeint::velocity_verlet<state::Coords>;
using AnyStepper = std::variant<HalfStep, OdeintVerlet>;

AnyStepper make_stepper(const std::string& name) {
  if (name == "velocity_verlet") return OdeintVerlet{};
  return HalfStep{};
}

std::filesystem::path checkpoint_path(const std::filesystem::path& out) {
  return std::filesystem::path(out.string() + ".checkpoint");
}

/// Runs that share a packing folder (several U of one scene started together, by hand) make
/// each packing once: the second waits for the first's lock, then reuses its file. (Without
/// it both made the packing, and the second failed writing it.) A folder that cannot be
/// written, a read-only cache of packings, needs no lock: nobody makes packings there.
class PreparationLock {
 public:
  explicit PreparationLock(const std::filesystem::path& packing) {
    std::error_code ec;
    std::filesystem::create_directories(packing.parent_path(), ec);
    if (::access(packing.parent_path().c_str(), W_OK) == 0)
      lock_.emplace(sweep::FileLock::acquire(packing.string() + ".lock"));
  }
  PreparationLock(const PreparationLock&) = delete;
  PreparationLock& operator=(const PreparationLock&) = delete;
  ~PreparationLock() {
    if (lock_) lock_->remove_file();
  }

 private:
  std::optional<sweep::FileLock> lock_;
};

/// Finite or a NumericalError naming the step, the grain and the quantity (SPEC §6).
/// `original_id`: the grain id a user knows for internal index k.
void require_finite(const state::Coords& q, const state::Coords& v, std::size_t n,
                    const std::function<std::size_t(std::size_t)>& original_id, std::int64_t step, double t) {
  for (std::size_t k = 0; k < q.size(); ++k) {
    if (std::isfinite(q[k]) && std::isfinite(v[k])) continue;
    const bool piston = k >= 2 * n;
    const std::string what = piston ? (k == 2 * n ? "piston X" : "piston Y")
                                    : std::string(k < n ? "x" : "y") + " of grain " +
                                          std::to_string(original_id(k < n ? k : k - n));
    throw NumericalError("non-finite " + std::string(std::isfinite(q[k]) ? "velocity" : "position") +
                         " (" + what + ") at step " + std::to_string(step) + ", t = " +
                         format_double(t) + ": the run is unstable (check integrator.dt against "
                         "the Δt_crit printed at start); the last checkpoint is intact");
  }
}

/// Refuses, naming the file, a checkpoint that lacks an entry the resume needs, holds one of
/// the wrong size, or records a step outside the run: bad input (exit 2), before anything
/// touches the run's .partial — never a crash on a missing array, nor a silent restart from
/// step 0. `state_size` is the number of q (and v, a) values, `profile_size` that of the
/// profile accumulator's state.
void require_resumable(const io::Checkpoint& c, const std::filesystem::path& file, std::size_t state_size,
                       std::size_t profile_size, std::int64_t total_steps) {
  const std::pair<const char*, std::size_t> arrays[] = {
      {"q", state_size}, {"v", state_size},     {"a", state_size},         {"q_built", state_size},
      {"piston_built", 2}, {"account", 5},      {"energy0", 1},            {"profiles", profile_size}};
  for (const auto& [key, size] : arrays) {
    const auto it = c.arrays.find(key);
    if (it == c.arrays.end())
      throw ConfigError(file.string() + ": array '" + key + "' is missing: not a complete checkpoint of this run");
    if (it->second.size() != size)
      throw ConfigError(file.string() + ": array '" + key + "' has " + std::to_string(it->second.size()) +
                        " numbers, expected " + std::to_string(size) + " for this scene");
  }
  if (!c.arrays.contains("delta_window"))
    throw ConfigError(file.string() + ": array 'delta_window' is missing: not a complete checkpoint of this run");
  const auto step = c.integers.find("step");
  if (step == c.integers.end())
    throw ConfigError(file.string() + ": integer 'step' is missing: not a complete checkpoint of this run");
  if (step->second < 0 || step->second > total_steps)
    throw ConfigError(file.string() + ": integer 'step' = " + std::to_string(step->second) +
                      ": expected a step in [0, " + std::to_string(total_steps) + "] (the run's length)");
  for (const auto& [key, rows] : c.integers)
    if (key.rfind("run_file/", 0) == 0 && rows < 0)
      throw ConfigError(file.string() + ": integer '" + key + "' = " + std::to_string(rows) +
                        ": expected a row count >= 0");
}

/// The scene as a checkpoint records it: without integrator.threads, which does not change a
/// bit of the run, so a run may be resumed on another thread count.
std::string checkpoint_scene_text(scene::SceneConfig scene) {
  scene.integrator.threads = scene::IntegratorConfig{}.threads;
  return scene::to_toml(scene);
}

/// Figures in messages: four significant digits.
std::string short_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

/// Text as TOML comment lines ("# " before each line).
std::string commented(const std::string& text) {
  std::string out;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    out.append("# ").append(text, start, end == std::string::npos ? std::string::npos : end - start).append("\n");
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

/// The resolved scene as TOML and its stability report as comments; the `gamma' = ` line is
/// read back by the reduction (fitting/src/reduction.cpp) when contact.gamma is left unset.
std::string scene_with_report(scene::SceneConfig& scene, const StabilityReport& report) {
  return scene::to_toml(scene) + "# derived (SPEC §6-7, dynamics/stability.hpp), gamma' = " +
         format_double(scene::resolved_gamma(scene)) + "\n" + commented(stability_text(report));
}

/// Block-averaged mean and standard error of x over `blocks` equal blocks.
std::pair<double, double> block_mean(const std::vector<double>& x, int blocks) {
  if (x.empty()) return {0.0, 0.0};
  double sum = 0.0;
  for (const double v : x) sum += v;
  const double mean = sum / static_cast<double>(x.size());
  const std::size_t size = x.size() / static_cast<std::size_t>(blocks);
  if (size == 0) return {mean, 0.0};
  double var = 0.0;
  for (int b = 0; b < blocks; ++b) {
    double m = 0.0;
    for (std::size_t k = 0; k < size; ++k) m += x[static_cast<std::size_t>(b) * size + k];
    m /= static_cast<double>(size);
    var += (m - mean) * (m - mean);
  }
  return {mean, std::sqrt(var / (blocks * (blocks - 1.0)))};
}

/// What a sample writes: the series, in a fixed order (shear_U only for a ramp).
struct Series {
  io::SeriesId delta, piston_y, piston_vy, piston_fx, piston_fy, kinetic, elastic, gravitational,
      total, power_drive, power_load, diss_gg, diss_gw, work_in, dissipated, residual, contacts, shear_U;
};

/// shear.ramp over the run's steps: plateau k takes steps [k L, (k + 1) L) with
/// L = total / plateaus, the last one up to the end. Everything follows from the step count,
/// so a resumed run changes U at the same steps as an uninterrupted one.
class RampSchedule {
 public:
  RampSchedule(std::vector<double> values, std::int64_t total_steps)
      : values_(std::move(values)),
        length_(values_.empty() ? total_steps : total_steps / static_cast<std::int64_t>(values_.size())),
        total_(total_steps) {}
  [[nodiscard]] bool active() const noexcept { return !values_.empty(); }
  [[nodiscard]] std::size_t size() const noexcept { return values_.size(); }
  [[nodiscard]] double U(std::size_t k) const { return values_[k]; }
  /// The plateau whose U moves the state from `step` to step + 1.
  [[nodiscard]] std::size_t plateau_of_step(std::int64_t step) const noexcept {
    return std::min(static_cast<std::size_t>(step / length_), values_.size() - 1);
  }
  [[nodiscard]] std::int64_t first_step(std::size_t k) const noexcept {
    return static_cast<std::int64_t>(k) * length_;
  }
  [[nodiscard]] std::int64_t end_step(std::size_t k) const noexcept {
    return k + 1 == values_.size() ? total_ : first_step(k + 1);
  }
  /// A sample at `step` (the state after it) counts for its plateau's mean when it lies in
  /// the plateau's second half: the transient after the change of U is left out.
  [[nodiscard]] bool averaged(std::int64_t sample_step, std::size_t k) const noexcept {
    return 2 * (sample_step - first_step(k)) > end_step(k) - first_step(k);
  }

 private:
  std::vector<double> values_;
  std::int64_t length_, total_;
};

template <contact::NormalLaw Law, class Stepper>
class ShearRun {
 public:
  /// `start`: the stability check of the scene before any packing exists (geometric z), already
  /// enforced; the shear phase is checked again on its starting packing (measured z).
  ShearRun(scene::SceneConfig& scene, const RunOptions& options, Law law, StabilityReport start)
      : scene_(scene), options_(options), law_(law), report_(std::move(start)) {}

  RunSummary run() {
    RunSummary summary;
    summary.file = options_.out;
    SceneRandom random(static_cast<std::uint64_t>(scene_.run.seed));
    SceneGeometry geometry = build_geometry(scene_, random);
    summary.grains = static_cast<std::int64_t>(geometry.grain_count());
    summary.has_piston = geometry.has_piston();
    const std::size_t n = geometry.grain_count();

    const std::filesystem::path ckpt_file = checkpoint_path(options_.out);
    std::optional<io::Checkpoint> checkpoint;
    std::error_code ec;
    if (options_.resume && std::filesystem::exists(ckpt_file, ec)) checkpoint = io::read_checkpoint(ckpt_file);
    const std::string scene_text = checkpoint_scene_text(scene_);
    if (checkpoint && checkpoint->texts["scene"] != scene_text)
      throw core::ConfigError(ckpt_file.string() + ": the checkpoint was written for another scene "
                              "(different parameters or --set values); rerun without --resume or "
                              "with the same scene");

    // The initial state of the shear phase.
    state::Coords q, v;
    double rest_height = 0.0;
    if (!scene_.grains.x.empty()) {
      q.assign(geometry.state_size(), 0.0);
      v.assign(geometry.state_size(), 0.0);
      const auto& g = scene_.grains;
      for (std::size_t i = 0; i < n; ++i) {
        q[i] = g.x[i];
        q[n + i] = g.y[i];
        if (!g.vx.empty()) v[i] = g.vx[i];
        if (!g.vy.empty()) v[n + i] = g.vy[i];
      }
    } else if (scene_.prepare.enabled) {
      const std::string key = preparation_key(scene_);
      const std::filesystem::path folder = scene_.prepare.cache_dir.empty()
                                               ? options_.out.parent_path() / "prepared"
                                               : std::filesystem::path(scene_.prepare.cache_dir);
      const auto file = preparation_file(folder, key);
      const auto start = std::chrono::steady_clock::now();
      const PreparationLock preparing(file);
      std::optional<PreparedState> prepared = load_prepared(file, key, geometry);
      if (!prepared) {
        prepared = run_preparation<Law, Stepper>(
            scene_, geometry, law_, insert_grains(geometry, scene_.prepare.insert_area_fraction, random),
            [this](std::string_view phase, double t, double figure) { progress_line(phase, t, figure); },
            report_.decision);
        prepared->file = file;
        save_prepared(file, key, *prepared, geometry);
      }
      summary.prepare_seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      summary.prepared_reused = prepared->reused;
      summary.prepared_file = file;
      q = prepared->q;
      v = prepared->v;
      rest_height = prepared->rest_height;
    } else {
      q = insert_grains(geometry, scene_.prepare.insert_area_fraction, random);
      v.assign(geometry.state_size(), 0.0);
    }
    if (geometry.has_piston()) {
      if (scene_.piston.Y0) q[geometry.piston_y_index()] = *scene_.piston.Y0;
      if (!scene_.prepare.enabled) rest_height = q[geometry.piston_y_index()];
      v[geometry.piston_x_index()] = geometry.U;
      if (!geometry.piston_free) v[geometry.piston_y_index()] = 0.0;
    }
    summary.rest_height = rest_height;

    // The shear phase's numerics, from the packing it starts with.
    report_ = check_stability(scene_, max_coordination(q, geometry));
    const double dt = report_.decision.step;
    dt_ = dt;
    summary.substeps = report_.decision.substeps;
    summary.piston_integrator = report_.decision.piston_integrator;
    summary.stability_warnings = report_.decision.warnings;

    Simulation<Law, Stepper> sim(geometry, law_, dt, scene_.integrator.skin, q, v);
    sim.set_threads(static_cast<std::size_t>(scene_.integrator.threads));
    sim.set_sort_every(scene_.integrator.sort_every);
    const auto total_steps = std::llround(scene_.run.duration / dt);
    const auto sample_every = std::max<long long>(1, std::llround(scene_.run.sample_dt / dt));
    const auto snapshot_every = std::max<long long>(sample_every, std::llround(scene_.run.snapshot_dt / dt));
    const auto checkpoint_every =
        std::max<long long>(sample_every, std::llround(scene_.run.checkpoint_interval / dt));
    const std::int64_t average_from = total_steps / 2;
    const RampSchedule ramp(scene_.shear.ramp, total_steps);
    const double profile_start = scene_.run.profile_start.value_or(0.5 * scene_.run.duration);

    observe::ProfileAccumulator profiles(
        scene_.run.profile_bins, profile_top(geometry, sim.positions()), geometry.box.Lx);

    std::optional<io::RunFile> file;
    double energy0 = 0.0;
    if (checkpoint) {
      auto& c = *checkpoint;
      require_resumable(c, ckpt_file, geometry.state_size(), profiles.state().size(), total_steps);
      io::RunFile::Lengths keep;
      for (const auto& [k, value] : c.integers)
        if (k.rfind("run_file/", 0) == 0) keep[k.substr(9)] = value;
      file.emplace(io::RunFile::open_for_resume(io::RunFile::partial_path_for(options_.out), keep,
                                                options_.command_line));
      // The internal grain order the checkpoint's arrays are in (absent: never sorted).
      std::vector<std::uint32_t> order;
      for (const double id : c.arrays["grain_order"]) {
        if (!(id >= 0.0 && id < static_cast<double>(n) && id == std::floor(id)))
          throw ConfigError(ckpt_file.string() + ": array 'grain_order' holds " + format_double(id) +
                            ": expected grain ids 0 … " + std::to_string(n) + " - 1");
        order.push_back(static_cast<std::uint32_t>(id));
      }
      sim.restore_order(order, c.integers["rebuilds_until_sort"]);
      sim.positions() = c.arrays["q"];
      sim.velocities() = c.arrays["v"];
      sim.rebuild_neighbors_at(c.arrays["q_built"], c.arrays["piston_built"][0], c.arrays["piston_built"][1]);
      sim.restore_acceleration(c.arrays["a"]);
      sim.set_step(c.integers["step"]);
      const auto& acc = c.arrays["account"];
      sim.account() = {acc[0], acc[1], acc[2], acc[3], acc[4]};
      energy0 = c.arrays["energy0"][0];
      window_ = c.arrays["delta_window"];
      ramp_window_ = c.arrays["ramp_delta"];
      ramp_window_plateau_ = c.arrays["ramp_plateau"];
      profiles.restore(c.arrays["profiles"]);
      summary.resumed = true;
    } else {
      io::RunHeader header;
      header.command_line = options_.command_line;
      header.seed = scene_.run.seed;
      header.scene_toml = scene_with_report(scene_, report_);
      scene::for_each_table(scene_, [&](std::string_view name, const core::FieldList& fields) {
        header.parameters.push_back({std::string(name), fields});
      });
      for (auto& c : report_.classes) header.parameters.push_back({"stability_" + c.name, core::fields_of(c)});
      header.parameters.push_back({"stability_piston", core::fields_of(report_.piston)});
      header.parameters.push_back({"stability_decision", core::fields_of(report_.decision)});
      sim.rebuild_neighbors();
      const observe::Energies e0 = energies_of(sim);
      // Before any file exists: a starting state beyond the overlap limit is bad input.
      if (e0.max_overlap > scene_.integrator.max_overlap)
        throw core::ConfigError(
            "the starting state overlaps: grain " + std::to_string(sim.original_id(e0.max_overlap_grain)) +
            " overlaps by " +
            short_number(e0.max_overlap) + " of the smaller diameter, beyond integrator.max_overlap = " +
            short_number(scene_.integrator.max_overlap) +
            (scene_.grains.x.empty() ? std::string(" (check piston.Y0)") : std::string(" (check grains.x, grains.y)")));
      energy0 = e0.total();
      // A checkpoint of an earlier, abandoned run would describe another file than this one.
      std::filesystem::remove(ckpt_file, ec);
      file.emplace(io::RunFile::create(options_.out, header));
    }
    // Built here, after a resume has restored (t, Y, Ẏ): that state is all the solver needs.
    if (report_.decision.piston_integrator == "sundials") sim.use_cvode_piston();
    file->set_grains(geometry.grains.radius, geometry.grains.species);
    file->set_summary("rest_height", rest_height);
    file->set_summary("profile_start", profile_start);
    const Series series = add_series(*file, geometry.has_piston(), ramp.active());
    if (!checkpoint) {
      sample(*file, series, sim, energies_of(sim), energy0, rest_height);
      snapshot(*file, sim);
    }

    const auto wall_start = std::chrono::steady_clock::now();
    const std::int64_t first_step = sim.step_count();
    last_progress_ = wall_start;
    shear_started_ = wall_start;
    shear_t0_ = sim.time();
    bool checkpoint_due = false;
    while (sim.step_count() < total_steps) {
      if (ramp.active()) {
        // A new plateau: U jumps (the piston's x velocity is prescribed) and the stepper's
        // stored acceleration, whose contact damping saw the old U, is recomputed.
        const double U = ramp.U(ramp.plateau_of_step(sim.step_count()));
        double& piston_vx = sim.velocities()[geometry.piston_x_index()];
        if (piston_vx != U) {
          piston_vx = U;
          sim.forces_changed();
        }
      }
      const std::int64_t next = sim.step_count() + 1;
      const bool stop = stop_requested();
      checkpoint_due = next % checkpoint_every == 0 || next == total_steps || stop;
      sim.system().capture_acceleration(checkpoint_due);
      sim.step();
      const std::int64_t step = sim.step_count();
      if (step % sample_every == 0 || step == total_steps) {
        // The check and the energies, with the profiles beside them on a team: each part in
        // its own order, the same bits on any team. Through a const view: the non-const
        // accessors would drop the step's look-ahead, and write while the other part reads.
        const Simulation<Law, Stepper>& state = sim;
        observe::Energies e;
        observe::add_profiles_beside(sim, state.time() >= profile_start ? &profiles : nullptr, [&] {
          require_finite(state.positions(), state.velocities(), n,
                         [&state](std::size_t k) { return state.original_id(k); }, step, state.time());
          e = energies_of(state);
        });
        const double delta = sample(*file, series, sim, e, energy0, rest_height);
        if (step > average_from) window_.push_back(delta);
        if (ramp.active()) {
          const std::size_t k = ramp.plateau_of_step(step - 1);
          if (ramp.averaged(step, k)) {
            ramp_window_.push_back(delta);
            ramp_window_plateau_.push_back(static_cast<double>(k));
          }
        }
        if (step % snapshot_every == 0 || step == total_steps) snapshot(*file, sim);
        if (options_.progress) progress_line("shear", sim.time(), delta);
      }
      if (checkpoint_due) {
        write_checkpoint(*file, sim, energy0, profiles, scene_text);
        if (stop && step < total_steps) {
          summary.interrupted = true;
          break;
        }
      }
    }
    if (options_.progress) std::fprintf(stderr, "\n");
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();

    const observe::Energies e_end = energies_of(sim);
    summary.energy_residual = e_end.total() - energy0 - sim.account().net_input();
    summary.dissipated = sim.account().dissipated_grain_grain + sim.account().dissipated_grain_wall +
                         sim.account().dissipated_drag;
    summary.work_in = sim.account().work_drive + sim.account().work_load;
    summary.final_time = sim.time();
    summary.steps = sim.step_count();
    summary.wall_seconds = wall;
    summary.steps_per_second = wall > 0 ? static_cast<double>(sim.step_count() - first_step) / wall : 0.0;
    const auto [mean, error] = block_mean(window_, 10);
    summary.mean_delta = mean;
    summary.mean_delta_error = error;
    summary.averaged_samples = static_cast<std::int64_t>(window_.size());
    if (ramp.active()) summary.ramp = ramp_plateaus(ramp, dt);
    if (summary.interrupted) return summary;

    profiles.write(*file);
    if (ramp.active()) write_ramp(*file, summary.ramp);
    file->set_summary("mean_delta_second_half", mean);
    file->set_summary("mean_delta_block_error", error);
    file->set_summary("energy_residual", summary.energy_residual);
    file->set_summary("dissipated", summary.dissipated);
    file->finish();
    std::filesystem::remove(ckpt_file, ec);
    return summary;
  }

 private:
  static double profile_top(const SceneGeometry& g, const state::Coords& q) {
    if (g.has_piston()) return 1.5 * q[g.piston_y_index()];
    double top = 1.0;
    for (std::size_t i = 0; i < g.grain_count(); ++i) top = std::max(top, q[g.grain_count() + i]);
    return 1.5 * top;
  }

  /// ⟨δ⟩ of each plateau's second half with its 10-block error.
  std::vector<RampPlateau> ramp_plateaus(const RampSchedule& ramp, double dt) const {
    std::vector<RampPlateau> plateaus(ramp.size());
    for (std::size_t k = 0; k < ramp.size(); ++k) {
      RampPlateau& p = plateaus[k];
      p.U = ramp.U(k);
      p.direction = k == 0 ? 0 : (ramp.U(k) > ramp.U(k - 1) ? 1 : (ramp.U(k) < ramp.U(k - 1) ? -1 : 0));
      p.t_start = static_cast<double>(ramp.first_step(k)) * dt;
      p.t_end = static_cast<double>(ramp.end_step(k)) * dt;
      std::vector<double> window;
      for (std::size_t i = 0; i < ramp_window_.size(); ++i)
        if (ramp_window_plateau_[i] == static_cast<double>(k)) window.push_back(ramp_window_[i]);
      std::tie(p.mean_delta, p.mean_delta_error) = block_mean(window, 10);
      p.samples = static_cast<std::int64_t>(window.size());
    }
    return plateaus;
  }

  static void write_ramp(io::RunFile& f, const std::vector<RampPlateau>& plateaus) {
    std::vector<io::RunFile::ResultColumn> columns = {
        {"U", {}, "sigma1/time", "the plateau's shear velocity"},
        {"direction", {}, "1", "+1 U went up into the plateau, -1 down, 0 the first plateau"},
        {"t_start", {}, "time", "start of the plateau"},
        {"t_end", {}, "time", "end of the plateau"},
        {"mean_delta", {}, "sigma1", "<delta> over the plateau's second half"},
        {"mean_delta_error", {}, "sigma1", "its standard error from 10 blocks"},
        {"samples", {}, "1", "samples averaged"}};
    for (const RampPlateau& p : plateaus) {
      const double row[] = {p.U, static_cast<double>(p.direction), p.t_start, p.t_end, p.mean_delta,
                            p.mean_delta_error, static_cast<double>(p.samples)};
      for (std::size_t c = 0; c < columns.size(); ++c) columns[c].values.push_back(row[c]);
    }
    f.write_results("ramp", std::move(columns));
  }

  static Series add_series(io::RunFile& f, bool piston, bool ramp) {
    Series s{};
    if (ramp) s.shear_U = f.add_series("shear_U", "sigma1/time", "the piston's x velocity U (shear.ramp)");
    if (piston) {
      s.delta = f.add_series("delta", "sigma1", "dilation delta = Y - Ly(0)");
      s.piston_y = f.add_series("piston_y", "sigma1", "piston height Y (centre line of its disks)");
      s.piston_vy = f.add_series("piston_vy", "sigma1/time", "piston velocity dY/dt");
      s.piston_fx = f.add_series("piston_force_x", "m g", "x contact force of the grains on the piston");
      s.piston_fy = f.add_series("piston_force_y", "m g", "y contact force of the grains on the piston");
    }
    s.kinetic = f.add_series("kinetic_energy", "m g sigma1", "1/2 m sum v^2 + 1/2 M Ydot^2");
    s.elastic = f.add_series("elastic_energy", "m g sigma1", "sum of contact elastic energies");
    s.gravitational = f.add_series("gravitational_energy", "m g sigma1", "m g sum y + M g Y");
    s.total = f.add_series("total_energy", "m g sigma1", "kinetic + elastic + gravitational");
    s.power_drive = f.add_series("power_drive", "m g sigma1/time", "power of the x drive: -U F_x");
    s.power_load = f.add_series("power_load", "m g sigma1/time", "power of the load: -P Lx Ydot");
    s.diss_gg = f.add_series("dissipation_grain_grain", "m g sigma1/time", "contact damping power, grain pairs");
    s.diss_gw = f.add_series("dissipation_grain_wall", "m g sigma1/time", "contact damping power, grain-wall pairs");
    s.work_in = f.add_series("work_in", "m g sigma1", "time integral of power_drive + power_load");
    s.dissipated = f.add_series("dissipated", "m g sigma1", "time integral of all dissipated power");
    s.residual = f.add_series("energy_residual", "m g sigma1",
                              "E(t) - E(0) - (work_in - dissipated): the integrator's error");
    s.contacts = f.add_series("contacts", "1", "number of contacts");
    return s;
  }

  [[nodiscard]] observe::Energies energies_of(const Simulation<Law, Stepper>& sim) const {
    return observe::energies(sim.positions(), sim.velocities(), sim.geometry(), law_, sim.neighbors());
  }

  /// Appends the sample of the state after the last step (its energies e) to the series.
  double sample(io::RunFile& f, const Series& s, const Simulation<Law, Stepper>& sim, const observe::Energies& e,
                double energy0, double rest_height) {
    const auto& g = sim.geometry();
    const std::int64_t step = sim.step_count();
    const double t = sim.time();
    require_overlap_below_limit(e, sim.original_id(e.max_overlap_grain), step, t);
    const ForceTotals& ft = sim.system().last_totals();
    const EnergyAccount& acc = sim.account();
    const double Y = g.has_piston() ? sim.positions()[g.piston_y_index()] : 0.0;
    const double delta = Y - rest_height;
    if (g.has_piston()) {
      f.append(s.delta, step, t, delta);
      f.append(s.piston_y, step, t, Y);
      f.append(s.piston_vy, step, t, sim.velocities()[g.piston_y_index()]);
      f.append(s.piston_fx, step, t, ft.piston_force_x);
      f.append(s.piston_fy, step, t, ft.piston_force_y);
      if (!scene_.shear.ramp.empty()) f.append(s.shear_U, step, t, sim.velocities()[g.piston_x_index()]);
    }
    f.append(s.kinetic, step, t, e.kinetic);
    f.append(s.elastic, step, t, e.elastic);
    f.append(s.gravitational, step, t, e.gravitational);
    f.append(s.total, step, t, e.total());
    f.append(s.power_drive, step, t, ft.power_drive);
    f.append(s.power_load, step, t, ft.power_load);
    f.append(s.diss_gg, step, t, ft.dissipation_grain_grain);
    f.append(s.diss_gw, step, t, ft.dissipation_grain_wall);
    f.append(s.work_in, step, t, acc.work_drive + acc.work_load);
    f.append(s.dissipated, step, t, acc.dissipated_grain_grain + acc.dissipated_grain_wall + acc.dissipated_drag);
    last_residual_ = e.total() - energy0 - acc.net_input();
    f.append(s.residual, step, t, last_residual_);
    f.append(s.contacts, step, t, static_cast<double>(e.contacts));
    return delta;
  }

  /// The SPEC §6 guard: an overlap beyond integrator.max_overlap means the disks are passing
  /// through each other; stop before it is written (the last checkpoint stays intact).
  /// `grain`: the original id of e.max_overlap_grain.
  void require_overlap_below_limit(const observe::Energies& e, std::size_t grain, std::int64_t step,
                                   double t) const {
    if (e.max_overlap <= scene_.integrator.max_overlap) return;
    throw NumericalError("overlap " + short_number(e.max_overlap) + " of the smaller diameter at grain " +
                         std::to_string(grain) + ", step " + std::to_string(step) + ", t = " +
                         short_number(t) + ": beyond integrator.max_overlap = " +
                         short_number(scene_.integrator.max_overlap) +
                         " (dilatancy-sim check shows the expected overlaps; lower shear.U or piston.P, raise "
                         "contact.k, or fix the starting positions); the last checkpoint is intact");
  }

  /// Positions and velocities in original grain order (the file's grain i is the scene's).
  void snapshot(io::RunFile& f, const Simulation<Law, Stepper>& sim) {
    const auto& g = sim.geometry();
    const std::size_t n = g.grain_count();
    if (n == 0) return;  // nothing to draw: a scene of walls only
    const state::Coords q_original = sim.original_positions(), v_original = sim.original_velocities();
    const std::span<const double> q(q_original.data(), 2 * n), v(v_original.data(), 2 * n);
    const double top = g.has_piston() ? sim.positions()[g.piston_y_index()] : 0.0;
    const double edges[2] = {g.box.Lx, top};
    f.write_snapshot(sim.step_count(), sim.time(), q, v, std::span<const double, 2>(edges));
  }

  void write_checkpoint(io::RunFile& f, const Simulation<Law, Stepper>& sim, double energy0,
                        const observe::ProfileAccumulator& profiles, const std::string& scene_text) {
    f.flush();
    io::Checkpoint c;
    for (const auto& [k, value] : f.flushed_lengths()) c.integers["run_file/" + k] = value;
    c.integers["step"] = sim.step_count();
    // The state in internal order, with the order itself, so that a resume continues in it.
    c.arrays["q"] = sim.positions();
    c.arrays["v"] = sim.velocities();
    if (!sim.original_ids().empty())
      c.arrays["grain_order"] = std::vector<double>(sim.original_ids().begin(), sim.original_ids().end());
    c.integers["rebuilds_until_sort"] = sim.rebuilds_until_sort();
    c.arrays["a"] = sim.system().captured_acceleration();
    c.arrays["q_built"] = sim.neighbors().built_positions();
    c.arrays["piston_built"] = {sim.neighbors().built_piston_x(), sim.neighbors().built_piston_y()};
    const auto& a = sim.account();
    c.arrays["account"] = {a.work_drive, a.work_load, a.dissipated_grain_grain, a.dissipated_grain_wall,
                           a.dissipated_drag};
    c.arrays["energy0"] = {energy0};
    c.arrays["delta_window"] = window_;
    if (!ramp_window_.empty()) {
      c.arrays["ramp_delta"] = ramp_window_;
      c.arrays["ramp_plateau"] = ramp_window_plateau_;
    }
    c.arrays["profiles"] = profiles.state();
    c.texts["scene"] = scene_text;
    io::write_checkpoint(checkpoint_path(options_.out), c);
  }

  void progress_line(std::string_view phase, double t, double figure) {
    if (!options_.progress) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_progress_ < std::chrono::milliseconds(500)) return;
    last_progress_ = now;
    const double T = scene_.run.duration;
    if (phase == "shear") {
      // Rates over the whole shear phase so far in this process: steady, and honest after a resume.
      const double wall = std::chrono::duration<double>(now - shear_started_).count();
      const double rate = wall > 0 ? (t - shear_t0_) / (dt_ * wall) : 0.0;
      const double eta = rate > 0 ? (T - t) / dt_ / rate : 0.0;
      std::fprintf(stderr, "\r  t = %.2f / %.6g (%.0f%%)  %.3g steps/s  ETA %.0f s  delta = %.4g  energy residual = %.3g   ",
                   t, T, 100.0 * t / T, rate, eta, figure, last_residual_);
    } else {
      std::fprintf(stderr, "\r  %.*s  t = %.2f  (%.4g)     ", static_cast<int>(phase.size()), phase.data(), t,
                   figure);
    }
    std::fflush(stderr);
  }

  scene::SceneConfig& scene_;
  const RunOptions& options_;
  Law law_;
  StabilityReport report_;
  double dt_ = 0.0;             // the step taken: integrator.dt / sub-steps
  std::vector<double> window_;  // δ samples of the second half
  std::vector<double> ramp_window_, ramp_window_plateau_;  // shear.ramp: δ samples, their plateau
  double last_residual_ = 0.0;
  std::chrono::steady_clock::time_point last_progress_{};
  std::chrono::steady_clock::time_point shear_started_{};
  double shear_t0_ = 0.0;
};

}  // namespace

std::vector<HysteresisPair> hysteresis_pairs(const std::vector<RampPlateau>& plateaus) {
  std::vector<HysteresisPair> pairs;
  for (std::size_t down = 0; down < plateaus.size(); ++down) {
    if (plateaus[down].direction >= 0) continue;
    for (std::size_t up = down; up-- > 0;) {
      if (plateaus[up].direction < 0 || plateaus[up].U != plateaus[down].U) continue;
      const RampPlateau &a = plateaus[up], &b = plateaus[down];
      pairs.push_back({b.U, up, down, b.mean_delta - a.mean_delta,
                       std::hypot(a.mean_delta_error, b.mean_delta_error)});
      break;
    }
  }
  return pairs;
}

bool stop_requested() noexcept { return g_stop_signal.load() != 0; }

void install_stop_handlers() {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
}

RunSummary run_scene(scene::SceneConfig& scene, const RunOptions& options) {
  const contact::AnyLaw law =
      contact::make_law(scene.contact.law, scene.contact.k, scene::resolved_gamma(scene),
                        scene.contact.clip_attraction);
  const AnyStepper stepper = make_stepper(scene.integrator.stepper);
  StabilityReport report = check_stability(scene);
  enforce(report, options.force);
  return std::visit(
      [&](const auto& l, const auto& s) {
        using Law = std::decay_t<decltype(l)>;
        using Stepper = std::decay_t<decltype(s)>;
        return ShearRun<Law, Stepper>(scene, options, l, report).run();
      },
      law, stepper);
}

std::string describe_scene(scene::SceneConfig& scene) { return scene_with_report(scene, check_stability(scene)); }

}  // namespace dilatancy::dynamics
