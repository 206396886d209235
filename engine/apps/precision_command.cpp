#include "precision_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/dynamics/precision.hpp"
#include "dilatancy/fit/steady_state.hpp"
#include "dilatancy/io/atomic_output.hpp"
#include "dilatancy/io/h5_file.hpp"
#include "dilatancy/io/plot.hpp"
#include "dilatancy/scene/scene_config.hpp"

namespace dilatancy::app {

namespace {

using core::format_double;
using dynamics::LongRunResult;
using dynamics::PrecisionMeasurements;
using dynamics::RestitutionResult;
using dynamics::TrajectoryResult;

constexpr std::string_view kSchema = "dilatancy.precision/1";
/// A ⟨δ⟩ difference is called one only beyond this many combined standard errors.
constexpr double kSignificance = 2.0;
/// Relative errors of ⟨δ⟩ for which the run length is quoted (sizing a sweep).
constexpr double kTargets[] = {0.01, 0.02, 0.05};

// ---------------------------------------------------------------------------------------------
// Analysis

/// One observed order: the least-squares slope of log(error) against log(Δt) (fixed steps) or
/// minus that against log(force evaluations) (dopri5: its cost plays the part of 1/Δt).
struct OrderRow {
  std::string tier, group, stepper, piston, quantity, variable;
  double observed = 0.0;
  int nominal = 0;
  int points = 0;
  std::string local;  // slopes between neighbouring points, finest last
  std::string note;
};

std::string local_slopes(const std::vector<double>& h, const std::vector<double>& e) {
  std::string out;
  for (std::size_t k = 1; k < h.size(); ++k) {
    if (!(e[k] > 0.0 && e[k - 1] > 0.0)) continue;
    const double slope = std::log(e[k - 1] / e[k]) / std::log(h[k - 1] / h[k]);
    char text[32];
    std::snprintf(text, sizeof text, "%s%.2f", out.empty() ? "" : ", ", slope);
    out += text;
  }
  return out;
}

/// Points sorted by h descending (coarsest first), so local slopes read coarse → fine.
OrderRow order_of(std::vector<std::pair<double, double>> points, bool by_cost) {
  std::sort(points.begin(), points.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  if (by_cost) std::reverse(points.begin(), points.end());  // cost ascending = coarse first
  std::vector<double> h, e;
  for (const auto& [x, y] : points) {
    h.push_back(x);
    e.push_back(y);
  }
  OrderRow r;
  r.points = static_cast<int>(std::count_if(e.begin(), e.end(), [](double v) { return v > 0.0; }));
  r.observed = dynamics::observed_order(h, e);
  if (by_cost) r.observed = -r.observed;
  r.local = local_slopes(h, e);
  if (by_cost) {  // slopes against cost are negative orders: flip their sign in the text too
    std::string flipped;
    std::stringstream in(r.local);
    std::string item;
    while (std::getline(in, item, ',')) {
      char text[32];
      std::snprintf(text, sizeof text, "%s%.2f", flipped.empty() ? "" : ", ", -std::stod(item));
      flipped += text;
    }
    r.local = flipped;
  }
  r.variable = by_cost ? "force_evaluations" : "dt";
  return r;
}

/// The labels of an order row, moved in (assigning string literals to the members one by one
/// trips GCC 12's false -Wrestrict positive, PR 105329).
void label(OrderRow& o, std::string tier, std::string group, std::string stepper, std::string piston,
           std::string quantity) {
  o.tier = std::move(tier);
  o.group = std::move(group);
  o.stepper = std::move(stepper);
  o.piston = std::move(piston);
  o.quantity = std::move(quantity);
}

std::string restitution_note(const std::string& stepper, double gamma) {
  if (stepper == "dopri5") return "order per force evaluation; the error control localises the dashpot's jump";
  if (gamma > 0.0)
    return "the dashpot makes the force jump by (gamma/2)|v_n| at contact onset and end: "
           "any fixed-step scheme is first order there";
  return "gamma' = 0: the force is continuous with a kink at contact onset and end: "
         "any fixed-step scheme is at most second order there";
}

/// The time at which every long run is compared: the shortest duration among them [τ].
double common_duration(const PrecisionMeasurements& m) {
  double T = 0.0;
  for (const auto& r : m.long_runs) T = T == 0.0 ? r.duration : std::min(T, r.duration);
  return T;
}

/// The energy residual over the dissipated energy at time T of a long run (from its series;
/// the end-of-run figures when the series are missing).
double relative_residual_at(const LongRunResult& r, double T) {
  const std::size_t k = static_cast<std::size_t>(std::llround(T / r.sample_dt));
  if (k < r.energy_residual_series.size() && k < r.dissipated_series.size() && r.dissipated_series[k] > 0.0)
    return r.energy_residual_series[k] / r.dissipated_series[k];
  return r.dissipated > 0.0 ? r.energy_residual / r.dissipated : 0.0;
}

std::vector<OrderRow> analyse_orders(const PrecisionMeasurements& m) {
  std::vector<OrderRow> rows;
  // Tier 1, per γ' and family.
  std::vector<double> gammas;
  for (const auto& r : m.restitution)
    if (std::find(gammas.begin(), gammas.end(), r.gamma) == gammas.end()) gammas.push_back(r.gamma);
  for (const double gamma : gammas) {
    for (const std::string& family : dynamics::stepper_families()) {
      std::vector<std::pair<double, double>> points;
      for (const auto& r : m.restitution)
        if (r.stepper == family && r.gamma == gamma && r.applicable)
          points.emplace_back(family == "dopri5" ? r.force_evaluations : r.dt, r.error_max);
      if (points.size() < 2) continue;
      OrderRow o = order_of(points, family == "dopri5");
      label(o, "1", "gamma'=" + format_double(gamma), family, "-", "restitution");
      o.nominal = dynamics::nominal_order(family);
      o.note = restitution_note(family, gamma);
      rows.push_back(o);
    }
  }
  // Tier 2, per group, family and piston; position and piston errors.
  for (const std::string group : {"damped", "elastic"}) {
    for (const std::string& family : dynamics::stepper_families()) {
      for (const std::string piston : {"explicit", "sundials"}) {
        for (const std::string quantity : {"position", "position_rms", "piston_y"}) {
          std::vector<std::pair<double, double>> points;
          for (const auto& r : m.trajectory) {
            if (r.group != group || r.stepper != family || r.piston != piston || r.is_reference) continue;
            // SUNDIALS: the Δt sweep at the default tolerance only.
            if (piston == "sundials" && r.tolerance != 1e-8) continue;
            const double error = quantity == "position"       ? r.position_error
                                 : quantity == "position_rms" ? r.position_error_rms
                                                              : r.piston_error;
            points.emplace_back(family == "dopri5" ? static_cast<double>(r.force_evaluations) : r.dt, error);
          }
          if (points.size() < 2) continue;
          OrderRow o = order_of(points, family == "dopri5");
          label(o, "2", group, family, piston, quantity);
          o.nominal = dynamics::nominal_order(family);
          if (piston == "sundials")
            o.note = "grains frozen over the piston's CVODE sub-step: a first-order (Lie) splitting";
          else if (family == "dopri5")
            o.note = "order per force evaluation; every contact onset and end costs rejected steps";
          else if (group == "damped")
            o.note = "contacts open and close with a force jump: at most first order for fixed steps";
          else
            o.note = "contacts open and close with a force kink: at most second order for fixed steps";
          rows.push_back(o);
        }
      }
    }
  }
  // Tier 3, the energy residual relative to the dissipated energy.
  for (const std::string stepper : {"half_step_verlet", "velocity_verlet"}) {
    std::vector<std::pair<double, double>> points;
    for (const auto& r : m.long_runs)
      if (r.stepper == stepper && r.piston == "explicit" && r.dissipated > 0.0)
        points.emplace_back(r.dt, std::abs(relative_residual_at(r, common_duration(m))));
    if (points.size() < 2) continue;
    OrderRow o = order_of(points, false);
    label(o, "3", "damped", stepper, "explicit", "energy_residual");
    o.nominal = dynamics::nominal_order(stepper);
    o.note = "each step's power from that step's one force evaluation: first-order consistent";
    rows.push_back(o);
  }
  return rows;
}

/// ⟨δ⟩ of one long run over its steady part (MSER-5), with the block-averaging error bar.
struct LongRunAnalysis {
  bool available = false;
  std::string note;
  double transient_end = 0.0;  // [τ]
  double mean = 0.0, error = 0.0, tau_int = 0.0, n_effective = 0.0;
  bool plateau = false;
  bool is_reference = false;
  double difference = 0.0, combined_sigma = 0.0;
  bool significant = false;
  double relative_residual = 0.0;      // at the common time (all runs compared there)
  double relative_residual_end = 0.0;  // at the end of this run
};

LongRunAnalysis analyse_long_run(const LongRunResult& r, double common_time) {
  LongRunAnalysis a;
  a.relative_residual = relative_residual_at(r, common_time);
  a.relative_residual_end = r.dissipated > 0.0 ? r.energy_residual / r.dissipated : 0.0;
  try {
    const fit::MserResult cut = fit::mser(r.delta);
    const fit::SteadyMean s = fit::steady_mean(r.delta, cut.truncation);
    a.available = true;
    a.transient_end = static_cast<double>(cut.truncation) * r.sample_dt;
    a.mean = s.mean;
    a.error = s.error;
    a.tau_int = s.autocorrelation.tau_int * r.sample_dt;
    a.n_effective = s.n_effective;
    a.plateau = s.blocks.plateau;
    if (cut.at_limit) a.note = "MSER found no steady state in the first half: the run may be too short";
    else if (!a.plateau) a.note = "block averaging reached no plateau: the error bar is a lower bound";
  } catch (const core::ConfigError& e) {
    a.note = e.what();
  }
  return a;
}

/// How the error bar of ⟨δ⟩ shrinks with the averaging window, and the run length needed.
struct WindowRow {
  double length = 0.0;     // [τ]
  int windows = 0;         // disjoint windows of that length in the steady part
  double block_error = 0.0;  // mean over the windows of the block-averaging error
  double scatter = 0.0;      // standard deviation of the window means (≥ 3 windows), else 0
  double predicted = 0.0;    // full-series error × sqrt(L / length)
};
struct RunLength {
  double relative_error = 0.0;
  double steady_length = 0.0;  // [τ] averaging window needed
  double total_length = 0.0;   // + the transient [τ]
};
struct Statistics {
  bool available = false;
  std::string source, note;
  double sample_dt = 0.0, transient_end = 0.0, steady_length = 0.0;
  double mean = 0.0, error = 0.0, tau_int = 0.0, variance = 0.0;
  bool plateau = false;
  std::vector<WindowRow> windows;
  std::vector<RunLength> lengths;
};

Statistics analyse_statistics(const LongRunResult& r, const LongRunAnalysis& a) {
  Statistics s;
  s.source = r.file.filename().string();
  s.sample_dt = r.sample_dt;
  if (!a.available) {
    s.note = a.note;
    return s;
  }
  s.available = true;
  s.transient_end = a.transient_end;
  const std::size_t start = static_cast<std::size_t>(std::llround(a.transient_end / r.sample_dt));
  const std::span<const double> steady(r.delta.data() + start, r.delta.size() - start);
  s.steady_length = static_cast<double>(steady.size()) * r.sample_dt;
  s.mean = a.mean;
  s.error = a.error;
  s.tau_int = a.tau_int;
  s.plateau = a.plateau;
  const fit::AutocorrelationTime tau = fit::autocorrelation_time(steady);
  s.variance = tau.variance;
  for (std::size_t windows = 1; steady.size() / windows >= 64; windows *= 2) {
    const std::size_t n = steady.size() / windows;
    WindowRow w;
    w.length = static_cast<double>(n) * r.sample_dt;
    w.windows = static_cast<int>(windows);
    std::vector<double> means;
    for (std::size_t k = 0; k < windows; ++k) {
      const fit::BlockAverage b = fit::block_average(steady.subspan(k * n, n));
      w.block_error += b.error / static_cast<double>(windows);
      means.push_back(b.mean);
    }
    if (windows >= 3) {
      double mean = 0.0, var = 0.0;
      for (const double x : means) mean += x / static_cast<double>(windows);
      for (const double x : means) var += (x - mean) * (x - mean) / static_cast<double>(windows - 1);
      w.scatter = std::sqrt(var);
    }
    w.predicted = s.error * std::sqrt(s.steady_length / w.length);
    s.windows.push_back(w);
  }
  for (const double target : kTargets) {
    RunLength l;
    l.relative_error = target;
    if (std::abs(s.mean) > 0.0) {
      // error ∝ T^(-1/2) beyond the correlation time: scale the measured error to the target.
      const double ratio = s.error / (target * std::abs(s.mean));
      l.steady_length = s.steady_length * ratio * ratio;
      l.total_length = l.steady_length + s.transient_end;
    }
    s.lengths.push_back(l);
  }
  if (std::abs(s.mean) < 3.0 * s.error)
    s.note = "<delta> is within 3 error bars of 0: a relative error is not meaningful here";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Output

struct Report {
  const PrecisionMeasurements& m;
  std::vector<OrderRow> orders;
  std::vector<LongRunAnalysis> long_runs;  // beside m.long_runs
  Statistics statistics;
  std::string scene_toml;
  std::string scene_label;
  std::string command_line;
  double wall_seconds = 0.0;
  double cpu_seconds = 0.0;
  bool quick = false;
};

template <class T, class F>
std::vector<double> column(const std::vector<T>& rows, F&& f) {
  std::vector<double> out;
  for (const auto& r : rows) out.push_back(static_cast<double>(f(r)));
  return out;
}
template <class T, class F>
std::vector<std::int64_t> int_column(const std::vector<T>& rows, F&& f) {
  std::vector<std::int64_t> out;
  for (const auto& r : rows) out.push_back(static_cast<std::int64_t>(f(r)));
  return out;
}
template <class T, class F>
std::vector<std::uint8_t> flag_column(const std::vector<T>& rows, F&& f) {
  std::vector<std::uint8_t> out;
  for (const auto& r : rows) out.push_back(f(r) ? 1 : 0);
  return out;
}
template <class T, class F>
std::vector<std::string> text_column(const std::vector<T>& rows, F&& f) {
  std::vector<std::string> out;
  for (const auto& r : rows) out.push_back(f(r));
  return out;
}

void write_h5(const std::filesystem::path& file, const Report& rep) {
  const PrecisionMeasurements& m = rep.m;
  io::AtomicOutput out(file);
  {
    io::H5File h5 = io::H5File::create(out.temporary());
    {
      const io::H5Group root = h5.root();
      io::write_provenance(root, "dilatancy-sim", kSchema, rep.command_line);
      root.attribute("version", core::build_info::version);
      root.attribute("scene_toml", rep.scene_toml);
      root.attribute("scene", rep.scene_label);
      root.attribute("quick", static_cast<std::int64_t>(rep.quick ? 1 : 0));
      root.attribute("grains", static_cast<std::int64_t>(m.grains));
      root.attribute("scene_dt", m.scene_dt);
      root.attribute("gamma", m.gamma);
      root.attribute("k", m.k);
      root.attribute("law", m.law);
      root.attribute("wall_seconds", rep.wall_seconds);
      root.attribute("cpu_seconds", rep.cpu_seconds);
      root.attribute("prepare_seconds", m.prepare_seconds);

      const io::H5Group t1 = root.create_group("restitution");
      t1.attribute("description",
                   "tier 1: two unit-mass disks of diameter 1 head-on at relative speed 1 (Hookean, k' of the "
                   "scene, m_eff = 1/2), restitution against SPEC §7's closed form, worst of the contact phases");
      const auto& r1 = m.restitution;
      t1.write_strings("stepper", text_column(r1, [](const RestitutionResult& r) { return r.stepper; }),
                       {"1", "stepper family"});
      t1.write("gamma", column(r1, [](const auto& r) { return r.gamma; }), {"m sqrt(g/sigma1)", "damping gamma'"});
      t1.write("dt", column(r1, [](const auto& r) { return r.dt; }), {"sqrt(sigma1/g)", "fixed time step (0: adaptive)"});
      t1.write("tolerance", column(r1, [](const auto& r) { return r.tolerance; }),
               {"sigma1 or sigma1/time", "dopri5 absolute tolerance (0: fixed step)"});
      t1.write("applicable", flag_column(r1, [](const auto& r) { return r.applicable; }),
               {"1", "0: not run (McLachlan cannot carry velocity-dependent damping)"});
      t1.write("e_exact", column(r1, [](const auto& r) { return r.e_exact; }), {"1", "closed-form restitution"});
      t1.write("error_max", column(r1, [](const auto& r) { return r.error_max; }),
               {"1", "max over contact phases of |e - e_exact|"});
      t1.write("error_mean", column(r1, [](const auto& r) { return r.error_mean; }),
               {"1", "mean over contact phases of e - e_exact (signed)"});
      t1.write("steps_per_contact", column(r1, [](const auto& r) { return r.steps_per_contact; }),
               {"1", "steps during the contact time"});
      t1.write("force_evaluations", column(r1, [](const auto& r) { return r.force_evaluations; }),
               {"1", "force evaluations per collision run"});
      t1.write("wall_seconds", column(r1, [](const auto& r) { return r.wall_seconds; }),
               {"s", "wall time per collision run"});

      const io::H5Group t2 = root.create_group("trajectory");
      t2.attribute("description",
                   "tier 2: the sheared state at state_time, integrated over the horizon; max over grains of the "
                   "position error and the piston's Y error against the reference named in `reference`");
      t2.attribute("horizon", m.horizon);
      t2.attribute("state_time", m.state_time);
      const auto& r2 = m.trajectory;
      t2.write_strings("group", text_column(r2, [](const TrajectoryResult& r) { return r.group; }),
                       {"1", "damped (the scene's gamma') or elastic (gamma' = 0)"});
      t2.write_strings("stepper", text_column(r2, [](const TrajectoryResult& r) { return r.stepper; }),
                       {"1", "stepper family of the grains"});
      t2.write_strings("piston", text_column(r2, [](const TrajectoryResult& r) { return r.piston; }),
                       {"1", "explicit (in the grains' stepper) or sundials (CVODE)"});
      t2.write_strings("reference", text_column(r2, [](const TrajectoryResult& r) { return r.reference; }),
                       {"1", "the run this one is compared with"});
      t2.write("is_reference", flag_column(r2, [](const auto& r) { return r.is_reference; }), {"1", "1: a reference run"});
      t2.write("dt", column(r2, [](const auto& r) { return r.dt; }),
               {"sqrt(sigma1/g)", "time step (dopri5: mean accepted step)"});
      t2.write("tolerance", column(r2, [](const auto& r) { return r.tolerance; }),
               {"1", "dopri5 absolute tolerance or CVODE rtol (0: none)"});
      t2.write("position_error", column(r2, [](const auto& r) { return r.position_error; }),
               {"sigma1", "max over grains of |r - r_ref| (minimum image)"});
      t2.write("position_error_rms", column(r2, [](const auto& r) { return r.position_error_rms; }),
               {"sigma1", "root mean square over grains of |r - r_ref|"});
      t2.write("piston_error", column(r2, [](const auto& r) { return r.piston_error; }), {"sigma1", "|Y - Y_ref|"});
      t2.write("wall_seconds", column(r2, [](const auto& r) { return r.wall_seconds; }), {"s", "wall time of the run"});
      t2.write("cpu_seconds", column(r2, [](const auto& r) { return r.cpu_seconds; }),
               {"s", "process CPU time of the run (the machine may be shared)"});
      t2.write("timing_repeats", int_column(r2, [](const auto& r) { return r.timing_repeats; }),
               {"1", "runs shorter than 0.2 s are timed by the best of this many repeats"});
      t2.write("force_evaluations", int_column(r2, [](const auto& r) { return r.force_evaluations; }),
               {"1", "grain force evaluations"});
      t2.write("steps", int_column(r2, [](const auto& r) { return r.steps; }), {"1", "accepted steps"});
      t2.write("rejected_steps", int_column(r2, [](const auto& r) { return r.rejected_steps; }),
               {"1", "rejected steps (dopri5)"});
      t2.write("rebuilds", int_column(r2, [](const auto& r) { return r.rebuilds; }), {"1", "Verlet-list rebuilds"});

      const io::H5Group chaos = t2.create_group("chaos");
      chaos.attribute("description", "divergence of a copy perturbed by <= perturbation in every grain coordinate "
                                     "(half-step Verlet at the scene's dt); the horizon is where it stays within chaos_limit");
      chaos.write("time", m.chaos.time, {"sqrt(sigma1/g)", "time since the common state"});
      chaos.write("divergence", m.chaos.divergence, {"sigma1", "max over grains of the position difference"});
      chaos.attribute("perturbation", m.chaos.perturbation);
      chaos.attribute("amplification", m.chaos.amplification);
      chaos.attribute("horizon", m.chaos.horizon);
      chaos.attribute("within_limit", static_cast<std::int64_t>(m.chaos.within_limit ? 1 : 0));
      chaos.attribute("e_folding_time", m.chaos.e_folding_time);

      const io::H5Group refs = t2.create_group("references");
      const auto& rc = m.references;
      refs.write_strings("group", text_column(rc, [](const auto& r) { return r.group; }), {"1", "tier 2 group"});
      refs.write_strings("first", text_column(rc, [](const auto& r) { return r.first; }), {"1", "reference family"});
      refs.write_strings("second", text_column(rc, [](const auto& r) { return r.second; }), {"1", "reference family"});
      refs.write("position_difference", column(rc, [](const auto& r) { return r.position_difference; }),
                 {"sigma1", "max over grains between the two references"});
      refs.write("piston_difference", column(rc, [](const auto& r) { return r.piston_difference; }),
                 {"sigma1", "|Y_first - Y_second|"});

      const io::H5Group t3 = root.create_group("long_runs");
      t3.attribute("description",
                   "tier 3: sheared runs through run_scene from one prepared packing; <delta> over the steady part "
                   "(MSER-5) with its block-averaging error; a difference is significant beyond 2 combined sigma");
      const auto& r3 = m.long_runs;
      const auto& a3 = rep.long_runs;
      t3.write_strings("stepper", text_column(r3, [](const LongRunResult& r) { return r.stepper; }), {"1", "grain stepper"});
      t3.write_strings("piston", text_column(r3, [](const LongRunResult& r) { return r.piston; }),
                       {"1", "piston integrator (sundials: CVODE defaults)"});
      t3.write_strings("file", text_column(r3, [](const LongRunResult& r) { return r.file.filename().string(); }),
                       {"1", "the run file, in runs/"});
      t3.write("dt", column(r3, [](const auto& r) { return r.dt; }), {"sqrt(sigma1/g)", "time step"});
      t3.write("duration", column(r3, [](const auto& r) { return r.duration; }), {"sqrt(sigma1/g)", "sheared time"});
      t3.write("energy_residual", column(r3, [](const auto& r) { return r.energy_residual; }),
               {"m g sigma1", "E(T) - E(0) - integral of (power in - dissipated)"});
      t3.write("dissipated", column(r3, [](const auto& r) { return r.dissipated; }), {"m g sigma1", "dissipated energy"});
      t3.attribute("common_time", common_duration(m));
      t3.write("relative_residual", column(a3, [](const auto& a) { return a.relative_residual; }),
               {"1", "energy residual / dissipated energy at common_time (the same for every run)"});
      t3.write("relative_residual_end", column(a3, [](const auto& a) { return a.relative_residual_end; }),
               {"1", "energy_residual / dissipated at the end of the run"});
      t3.write("wall_seconds", column(r3, [](const auto& r) { return r.wall_seconds; }), {"s", "wall time of the shear"});
      t3.write("cpu_seconds", column(r3, [](const auto& r) { return r.cpu_seconds; }),
               {"s", "process CPU time of the whole run (the machine may be shared)"});
      t3.write("steps_per_second", column(r3, [](const auto& r) { return r.steps_per_second; }), {"1/s", "speed"});
      t3.write("available", flag_column(a3, [](const auto& a) { return a.available; }),
               {"1", "1: <delta> and its error could be computed"});
      t3.write("transient_end", column(a3, [](const auto& a) { return a.transient_end; }),
               {"sqrt(sigma1/g)", "end of the transient (MSER-5)"});
      t3.write("mean_delta", column(a3, [](const auto& a) { return a.mean; }), {"sigma1", "<delta> over the steady part"});
      t3.write("mean_delta_error", column(a3, [](const auto& a) { return a.error; }),
               {"sigma1", "its block-averaging standard error"});
      t3.write("tau_int", column(a3, [](const auto& a) { return a.tau_int; }),
               {"sqrt(sigma1/g)", "integrated autocorrelation time of delta"});
      t3.write("is_reference", flag_column(a3, [](const auto& a) { return a.is_reference; }),
               {"1", "1: the run the differences are taken against"});
      t3.write("delta_difference", column(a3, [](const auto& a) { return a.difference; }),
               {"sigma1", "<delta> - <delta>_reference"});
      t3.write("combined_sigma", column(a3, [](const auto& a) { return a.combined_sigma; }),
               {"sigma1", "sqrt(error^2 + error_reference^2)"});
      t3.write("significant", flag_column(a3, [](const auto& a) { return a.significant; }),
               {"1", "1: |difference| > 2 combined sigma"});

      const io::H5Group ord = root.create_group("orders");
      const auto& o = rep.orders;
      ord.write_strings("tier", text_column(o, [](const OrderRow& r) { return r.tier; }), {"1", "1, 2 or 3"});
      ord.write_strings("group", text_column(o, [](const OrderRow& r) { return r.group; }), {"1", "gamma' or group"});
      ord.write_strings("stepper", text_column(o, [](const OrderRow& r) { return r.stepper; }), {"1", "stepper family"});
      ord.write_strings("piston", text_column(o, [](const OrderRow& r) { return r.piston; }), {"1", "piston integrator"});
      ord.write_strings("quantity", text_column(o, [](const OrderRow& r) { return r.quantity; }), {"1", "error measured"});
      ord.write_strings("variable", text_column(o, [](const OrderRow& r) { return r.variable; }),
                        {"1", "dt, or force_evaluations (order = -slope against cost)"});
      ord.write_strings("local", text_column(o, [](const OrderRow& r) { return r.local; }),
                        {"1", "slopes between neighbouring points, coarse to fine"});
      ord.write("observed_order", column(o, [](const auto& r) { return r.observed; }), {"1", "least-squares slope"});
      ord.write("nominal_order", int_column(o, [](const auto& r) { return r.nominal; }),
                {"1", "order for forces smooth in q and v"});
      ord.write("points", int_column(o, [](const auto& r) { return r.points; }), {"1", "points in the fit"});

      const io::H5Group st = root.create_group("statistics");
      const Statistics& s = rep.statistics;
      st.attribute("description",
                   "the error bar of <delta> against the averaging window, from the half-step run at the scene's dt");
      st.attribute("source", s.source);
      st.attribute("available", static_cast<std::int64_t>(s.available ? 1 : 0));
      st.attribute("mean_delta", s.mean);
      st.attribute("mean_delta_error", s.error);
      st.attribute("tau_int", s.tau_int);
      st.attribute("variance", s.variance);
      st.attribute("transient_end", s.transient_end);
      st.attribute("steady_length", s.steady_length);
      st.attribute("sample_dt", s.sample_dt);
      st.write("window_length", column(s.windows, [](const auto& w) { return w.length; }),
               {"sqrt(sigma1/g)", "averaging window"});
      st.write("windows", int_column(s.windows, [](const auto& w) { return w.windows; }),
               {"1", "disjoint windows of that length in the steady part"});
      st.write("block_error", column(s.windows, [](const auto& w) { return w.block_error; }),
               {"sigma1", "mean block-averaging error of <delta> over one window"});
      st.write("scatter_of_means", column(s.windows, [](const auto& w) { return w.scatter; }),
               {"sigma1", "standard deviation of the window means (0 with fewer than 3 windows)"});
      st.write("predicted_error", column(s.windows, [](const auto& w) { return w.predicted; }),
               {"sigma1", "full-series error scaled by sqrt(L/window)"});
      st.write("target_relative_error", column(s.lengths, [](const auto& l) { return l.relative_error; }),
               {"1", "wanted error of <delta> relative to <delta>"});
      st.write("steady_length_needed", column(s.lengths, [](const auto& l) { return l.steady_length; }),
               {"sqrt(sigma1/g)", "averaging window needed"});
      st.write("run_length_needed", column(s.lengths, [](const auto& l) { return l.total_length; }),
               {"sqrt(sigma1/g)", "window + transient: the run.duration to ask for"});
    }
    h5.close();
  }
  out.commit();
}

std::string g(double v) {  // compact number for tables
  if (v == 0.0) return "0";
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

std::string markdown(const Report& rep) {
  const PrecisionMeasurements& m = rep.m;
  std::ostringstream md;
  md << "# Work-precision report (dilatancy-sim precision)\n\n";
  md << "Scene: " << rep.scene_label << " — N = " << m.grains << ", law " << m.law << ", k' = " << g(m.k)
     << ", gamma' = " << g(m.gamma) << ", scene dt = " << g(m.scene_dt) << (rep.quick ? " (--quick)" : "")
     << ". dilatancy " << core::build_info::version << " (" << core::build_info::git_hash << "). Wall time "
     << g(rep.wall_seconds) << " s (preparation " << g(m.prepare_seconds) << " s), CPU " << g(rep.cpu_seconds)
     << " s: the process had " << g(100.0 * rep.cpu_seconds / std::max(rep.wall_seconds, 1e-9))
     << "% of a core (below ~95%, the machine was shared and the wall times below are inflated; the CPU "
        "times are listed beside them).\n\n";

  md << "## Observed orders\n\n";
  md << "Least-squares slope of log(error) against log(dt) (dopri5: against log(force evaluations), sign "
        "flipped). Local slopes run coarse to fine.\n\n";
  md << "| tier | case | stepper | piston | error | observed | nominal | local | note |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& o : rep.orders)
    md << "| " << o.tier << " | " << o.group << " | " << o.stepper << " | " << o.piston << " | " << o.quantity
       << " | " << g(o.observed) << " | " << o.nominal << " | " << o.local << " | " << o.note << " |\n";

  md << "\n## Tier 1: two-disk restitution\n\n";
  md << "Two disks head-on (Hookean, k' = " << g(m.k)
     << ", m_eff = 1/2, relative speed 1), e against SPEC §7; error = worst of the contact phases within a "
        "step. Cost: force evaluations per collision run.\n\n";
  md << "| gamma' | stepper | dt or tol | e exact | max error | mean (signed) | steps in contact | force evals |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : m.restitution) {
    md << "| " << g(r.gamma) << " | " << r.stepper << " | " << (r.tolerance > 0 ? "tol " + g(r.tolerance) : g(r.dt))
       << " | " << g(r.e_exact) << " | ";
    if (!r.applicable)
      md << "n/a: cannot carry velocity-dependent damping | | | |\n";
    else
      md << g(r.error_max) << " | " << g(r.error_mean) << " | " << g(r.steps_per_contact) << " | "
         << g(r.force_evaluations) << " |\n";
  }

  md << "\n## Tier 2: short-horizon trajectory\n\n";
  md << "From the sheared state at t = " << g(m.state_time) << " of the first long run, over T2 = " << g(m.horizon)
     << ". A copy perturbed by " << g(m.chaos.perturbation) << " sigma1 diverges by a factor "
     << g(m.chaos.amplification) << " at T2" << (m.chaos.within_limit ? "" : " (beyond the limit: T2 is the shortest candidate)")
     << " and grows past T2 with an e-folding time of " << g(m.chaos.e_folding_time) << ". Errors: max over grains of the position error, and the piston's Y error, against the reference "
        "of the same family (dopri5: its own tightest run; SUNDIALS: the half-step explicit reference). "
        "McLachlan runs only in the elastic group (gamma' = 0). Runs shorter than 0.2 s are timed by the best of "
        "up to 50 repeats.\n\n";
  md << "| case | stepper | piston | dt | tol | position error (max) | (rms) | piston Y error | wall s | CPU s | "
        "force evals | steps | rejected |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : m.trajectory)
    md << "| " << r.group << " | " << r.stepper << (r.is_reference ? " (reference)" : "") << " | " << r.piston
       << " | " << g(r.dt) << " | " << g(r.tolerance) << " | " << (r.is_reference ? "-" : g(r.position_error))
       << " | " << (r.is_reference ? "-" : g(r.position_error_rms))
       << " | " << (r.is_reference ? "-" : g(r.piston_error)) << " | " << g(r.wall_seconds) << " | "
       << g(r.cpu_seconds) << " | "
       << r.force_evaluations << " | " << r.steps << " | " << r.rejected_steps << " |\n";
  md << "\nDistance between the references (how well the trajectory itself is known):\n\n"
        "| case | reference | reference | position | piston Y |\n|---|---|---|---|---|\n";
  for (const auto& c : m.references)
    md << "| " << c.group << " | " << c.first << " | " << c.second << " | " << g(c.position_difference) << " | "
       << g(c.piston_difference) << " |\n";

  md << "\n## Tier 3: long sheared runs\n\n";
  md << "Through run_scene (the path of `dilatancy-sim run`) from one prepared packing. <delta> over each run's "
        "steady part (MSER-5) with its block-averaging error; its difference to the reference run (the half-step "
        "explicit run with the smallest dt) is called significant only beyond "
     << g(kSignificance)
     << " combined sigma. With k runs compared at 2 sigma about 0.05 k are flagged by chance: an integrator "
        "effect shows as a trend with dt, not as one flag. The energy residual E(t) - E(0) - (work in - "
        "dissipated) over the dissipated energy is read at t = "
     << g(common_duration(m)) << " for every run; the SUNDIALS piston runs at CVODE's defaults.\n\n";
  md << "| stepper | piston | dt | duration | transient end | <delta> | error | tau_int | difference | 2 sigma | "
        "significant | residual / dissipated | wall s | CPU s | steps/s |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t k = 0; k < m.long_runs.size(); ++k) {
    const auto& r = m.long_runs[k];
    const auto& a = rep.long_runs[k];
    md << "| " << r.stepper << " | " << r.piston << " | " << g(r.dt) << " | " << g(r.duration) << " | ";
    if (a.available)
      md << g(a.transient_end) << " | " << g(a.mean) << " | " << g(a.error) << " | " << g(a.tau_int) << " | "
         << (a.is_reference ? "reference" : g(a.difference)) << " | " << (a.is_reference ? "-" : g(2 * a.combined_sigma))
         << " | " << (a.is_reference ? "-" : (a.significant ? "yes" : "no")) << " | ";
    else
      md << "- | - | - | - | - | - | - | ";
    md << g(a.relative_residual) << " | " << g(r.wall_seconds) << " | " << g(r.cpu_seconds) << " | "
       << g(r.steps_per_second) << " |\n";
  }
  for (std::size_t k = 0; k < m.long_runs.size(); ++k)
    if (!rep.long_runs[k].note.empty())
      md << "\nNote (" << m.long_runs[k].file.filename().string() << "): " << rep.long_runs[k].note << "\n";

  const Statistics& s = rep.statistics;
  md << "\n## The error bar of <delta> against the averaging window\n\n";
  if (!s.available) {
    md << "Not available: " << s.note << "\n";
  } else {
    md << "From " << s.source << ": <delta> = " << g(s.mean) << " +- " << g(s.error) << " sigma1 over "
       << g(s.steady_length) << " time units after the transient (t < " << g(s.transient_end) << "), tau_int = "
       << g(s.tau_int) << ", block-averaging plateau " << (s.plateau ? "reached" : "not reached") << ".\n\n";
    md << "| window | windows | block error | scatter of window means | predicted (sqrt scaling) |\n|---|---|---|---|---|\n";
    for (const auto& w : s.windows)
      md << "| " << g(w.length) << " | " << w.windows << " | " << g(w.block_error) << " | "
         << (w.windows >= 3 ? g(w.scatter) : "-") << " | " << g(w.predicted) << " |\n";
    md << "\nRun length for a wanted relative error of <delta> (error ∝ window^(-1/2), scaled from the measured "
          "error; add the transient):\n\n| relative error | averaging window | run.duration |\n|---|---|---|\n";
    for (const auto& l : s.lengths)
      md << "| " << g(100 * l.relative_error) << "% | " << g(l.steady_length) << " | " << g(l.total_length) << " |\n";
    if (!s.note.empty()) md << "\n" << s.note << "\n";
  }
  return md.str();
}

void write_text(const std::filesystem::path& file, const std::string& text) {
  io::AtomicOutput out(file);
  {
    std::ofstream stream(out.temporary());
    stream << text;
    stream.close();
    if (!stream) throw core::IoError("cannot write " + out.temporary().string());
  }
  out.commit();
}

void write_json(const Report& rep, const std::filesystem::path& dir) {
  const PrecisionMeasurements& m = rep.m;
  core::JsonWriter j;
  j.begin_object();
  j.field("out_dir", dir.string()).field("h5", (dir / "precision.h5").string());
  j.field("markdown", (dir / "precision.md").string()).field("png", (dir / "precision.png").string());
  j.field("quick", rep.quick).field("wall_seconds", rep.wall_seconds).field("cpu_seconds", rep.cpu_seconds);
  j.field("prepare_seconds", m.prepare_seconds);
  j.field("grains", m.grains).field("gamma", m.gamma).field("scene_dt", m.scene_dt);
  j.field("horizon", m.horizon).field("amplification_at_horizon", m.chaos.amplification);
  j.field("e_folding_time", m.chaos.e_folding_time);
  j.key("orders").begin_array();
  for (const auto& o : rep.orders) {
    j.begin_object().field("tier", o.tier).field("group", o.group).field("stepper", o.stepper);
    j.field("piston", o.piston).field("quantity", o.quantity).field("variable", o.variable);
    j.field("observed", o.observed).field("nominal", o.nominal).field("points", o.points).end_object();
  }
  j.end_array();
  j.key("restitution").begin_array();
  for (const auto& r : m.restitution) {
    if (!r.applicable) continue;
    j.begin_object().field("stepper", r.stepper).field("gamma", r.gamma).field("dt", r.dt);
    j.field("tolerance", r.tolerance).field("error_max", r.error_max);
    j.field("force_evaluations", r.force_evaluations).end_object();
  }
  j.end_array();
  j.key("trajectory").begin_array();
  for (const auto& r : m.trajectory) {
    j.begin_object().field("group", r.group).field("stepper", r.stepper).field("piston", r.piston);
    j.field("dt", r.dt).field("tolerance", r.tolerance).field("is_reference", r.is_reference);
    j.field("position_error", r.position_error).field("position_error_rms", r.position_error_rms);
    j.field("piston_error", r.piston_error);
    j.field("wall_seconds", r.wall_seconds).field("cpu_seconds", r.cpu_seconds);
    j.field("force_evaluations", r.force_evaluations).end_object();
  }
  j.end_array();
  j.key("long_runs").begin_array();
  for (std::size_t k = 0; k < m.long_runs.size(); ++k) {
    const auto& r = m.long_runs[k];
    const auto& a = rep.long_runs[k];
    j.begin_object().field("stepper", r.stepper).field("piston", r.piston).field("dt", r.dt);
    j.field("duration", r.duration).field("relative_residual", a.relative_residual);
    j.field("wall_seconds", r.wall_seconds).field("cpu_seconds", r.cpu_seconds).field("available", a.available);
    if (a.available) {
      j.field("mean_delta", a.mean).field("mean_delta_error", a.error).field("significant", a.significant);
    } else {
      j.key("mean_delta").null().key("mean_delta_error").null().key("significant").null();
    }
    j.end_object();
  }
  j.end_array();
  const Statistics& s = rep.statistics;
  j.key("statistics").begin_object().field("available", s.available);
  if (s.available) {
    j.field("mean_delta", s.mean).field("mean_delta_error", s.error).field("tau_int", s.tau_int);
    j.field("steady_length", s.steady_length).field("transient_end", s.transient_end);
    j.key("run_length_needed").begin_object();
    for (const auto& l : s.lengths) j.field(format_double(l.relative_error), l.total_length);
    j.end_object();
  }
  j.end_object();
  std::cout << j.end_object().str();
}

void print_summary(const Report& rep, const std::filesystem::path& dir) {
  const PrecisionMeasurements& m = rep.m;
  std::printf("done %s: precision.h5, precision.md, precision.png (%.0f s wall, %.0f s CPU)\n", dir.string().c_str(),
              rep.wall_seconds, rep.cpu_seconds);
  std::printf("observed orders (tier: case, stepper, piston, error: observed / nominal):\n");
  for (const auto& o : rep.orders)
    std::printf("  %s: %-12s %-17s %-8s %-15s %6.2f / %d\n", o.tier.c_str(), o.group.c_str(), o.stepper.c_str(),
                o.piston.c_str(), o.quantity.c_str(), o.observed, o.nominal);
  std::printf("tier 2 horizon %.3g (perturbation amplified %.3g times; e-folding %.3g after)\n", m.horizon,
              m.chaos.amplification, m.chaos.e_folding_time);
  const Statistics& s = rep.statistics;
  if (s.available)
    std::printf("<delta> = %.4g +- %.2g sigma1 (tau_int %.3g); run.duration for 1%%, 2%%, 5%%: %.3g, %.3g, %.3g\n",
                s.mean, s.error, s.tau_int, s.lengths[0].total_length, s.lengths[1].total_length,
                s.lengths[2].total_length);
}

}  // namespace

int precision_command(core::CommandLine& cl, const std::string& command_line) {
  const auto wall_start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();
  const bool json = cl.take_switch("--json");
  const bool quick = cl.take_switch("--quick");
  const bool no_plot = cl.take_switch("--no-plot");
  const bool quiet = cl.take_switch("--quiet");
  (void)cl.take_switch("--progress");  // progress lines are on by default (stderr); --quiet drops them
  const std::vector<std::string> overrides = cl.take_all("--set");
  const std::optional<std::string> out = cl.take_option("--out");
  const std::vector<std::string> positionals = cl.take_positionals();
  cl.require_all_consumed({"--json", "--quick", "--no-plot", "--quiet", "--progress", "--set", "--out", "--help"});
  if (positionals.size() > 1)
    throw core::ConfigError("'" + positionals[1] + "': expected one scene file, got " + std::to_string(positionals.size()));
  if (!out || out->empty()) throw core::ConfigError("precision: --out DIR is required (the folder the report goes to)");
  const std::filesystem::path dir(*out);
  const std::filesystem::path scene_file = positionals.empty() ? std::filesystem::path() : std::filesystem::path(positionals[0]);

  scene::SceneConfig scene = scene::load_scene(scene_file, overrides);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw core::IoError("cannot create " + dir.string() + ": " + ec.message());

  dynamics::PrecisionContext ctx;
  ctx.out_dir = dir;
  ctx.command_line = command_line;
  if (!quiet) {
    ctx.log = [wall_start](const std::string& line) {
      const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
      std::fprintf(stderr, "precision [%5.0f s] %s\n", t, line.c_str());
    };
  }
  const dynamics::PrecisionPlan plan = quick ? dynamics::quick_precision_plan() : dynamics::full_precision_plan();
  const PrecisionMeasurements m = dynamics::measure_precision(scene, plan, ctx);

  Report rep{m, {}, {}, {}, scene::to_toml(scene), scene_file.empty() ? "built-in default" : scene_file.string(),
             command_line, 0.0, 0.0, quick};
  rep.orders = analyse_orders(m);
  for (const auto& r : m.long_runs) rep.long_runs.push_back(analyse_long_run(r, common_duration(m)));
  // The reference of tier 3: the half-step explicit run with the smallest Δt.
  std::size_t ref = m.long_runs.size();
  for (std::size_t k = 0; k < m.long_runs.size(); ++k) {
    const auto& r = m.long_runs[k];
    if (r.stepper == "half_step_verlet" && r.piston == "explicit" && rep.long_runs[k].available &&
        (ref == m.long_runs.size() || r.dt < m.long_runs[ref].dt))
      ref = k;
  }
  if (ref < m.long_runs.size()) {
    const LongRunAnalysis& a_ref = rep.long_runs[ref];
    for (std::size_t k = 0; k < m.long_runs.size(); ++k) {
      LongRunAnalysis& a = rep.long_runs[k];
      a.is_reference = k == ref;
      if (!a.available) continue;
      a.difference = a.mean - a_ref.mean;
      a.combined_sigma = std::hypot(a.error, a_ref.error);
      a.significant = !a.is_reference && std::abs(a.difference) > kSignificance * a.combined_sigma;
    }
  }
  if (!m.long_runs.empty()) rep.statistics = analyse_statistics(m.long_runs.front(), rep.long_runs.front());
  rep.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  rep.cpu_seconds = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;

  const std::filesystem::path h5 = dir / "precision.h5";
  write_h5(h5, rep);
  write_text(dir / "precision.md", markdown(rep));
  if (!no_plot) io::run_plot_script("engine/plots/precision.py", {h5.string(), (dir / "precision.png").string()});
  if (json)
    write_json(rep, dir);
  else
    print_summary(rep, dir);
  return core::kOk;
}

}  // namespace dilatancy::app
