#include "dilatancy/dynamics/stability.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>

#include "dilatancy/contact/pair_class.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/neighbor/verlet_list.hpp"

namespace dilatancy::dynamics {

namespace {

/// Figures in messages: four significant digits (the tables and --json carry every bit).
std::string format_double(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

constexpr double kInf = std::numeric_limits<double>::infinity();

struct ClassGeometry {
  const char* name;
  double d_i, d_j;  // the two diameters (a wall disk: its typical diameter)
  double m_eff;
};

/// The stiffness and damping coefficient at overlap ξ: Hooke's constants, or Hertz's tangent
/// stiffness 1.5 k' sqrt(Rξ) and damping γ' sqrt(Rξ).
std::pair<double, double> law_at(const scene::SceneConfig& s, double gamma, double R, double xi) {
  if (s.contact.law == "hooke") return {s.contact.k, gamma};
  const double root = std::sqrt(std::max(R * xi, 0.0));
  return {1.5 * s.contact.k * root, gamma * root};
}

/// Largest static overlap: Hooke ξ = F/k; Hertz F = k' sqrt(R) ξ^{3/2}.
double static_overlap(const scene::SceneConfig& s, double R, double force) {
  if (s.contact.law == "hooke") return force / s.contact.k;
  return std::pow(force / (s.contact.k * std::sqrt(R)), 2.0 / 3.0);
}

/// Overlap of a head-on impact at speed v0, damping neglected (an upper bound).
double impact_overlap(const scene::SceneConfig& s, double R, double m_eff, double v0) {
  if (v0 <= 0.0) return 0.0;
  if (s.contact.law == "hooke") return v0 * std::sqrt(m_eff / s.contact.k);
  return std::pow(5.0 * m_eff * v0 * v0 / (4.0 * s.contact.k * std::sqrt(R)), 0.4);
}

void add(StabilityReport& r, Severity severity, std::string parameter, std::string message) {
  if (severity == Severity::warning) ++r.decision.warnings;
  if (severity == Severity::refusal) ++r.decision.refusals;
  r.findings.push_back({severity, std::move(parameter), std::move(message)});
}

}  // namespace

double max_coordination(const state::Coords& q, const SceneGeometry& g) {
  const std::size_t n = g.grain_count();
  if (n == 0) return 0.0;
  neighbor::VerletList contacts(0.0);  // no skin: exactly the pairs in contact (r < R_i + R_j)
  const bool piston = g.has_piston();
  contacts.rebuild(q, g.grains, g.box, g.bottom, g.top, piston ? q[g.piston_x_index()] : 0.0,
                   piston ? q[g.piston_y_index()] : 0.0);
  std::vector<int> count(n, 0);
  for (const auto* list : {&contacts.grain_pairs(), &contacts.bottom_pairs(), &contacts.top_pairs()}) {
    const bool both = list == &contacts.grain_pairs();
    for (std::size_t k = 0; k < list->size(); ++k) {
      ++count[list->first[k]];
      if (both) ++count[list->second[k]];
    }
  }
  return static_cast<double>(*std::max_element(count.begin(), count.end()));
}

int kissing_number(double d_small, double d_large) noexcept {
  // Disks of radius r around one of radius R: each takes the angle 2 asin(r/(R + r)).
  const double r = 0.5 * d_small, R = 0.5 * d_large;
  return static_cast<int>(std::floor(std::numbers::pi / std::asin(r / (R + r)) + 1e-9));
}

StabilityReport check_stability(const scene::SceneConfig& s, std::optional<double> measured_coordination) {
  StabilityReport r;
  const double gamma = scene::resolved_gamma(s);
  const double m = s.grains.mass, dt = s.integrator.dt,
               U = scene::max_shear_velocity(s.shear);
  const auto n = static_cast<double>(scene::grain_count(s));
  const double d1 = s.grains.sigma1, d2 = s.grains.sigma2;
  const bool mixed = s.grains.fraction_large > 0.0 && s.grains.fraction_large < 1.0;
  const double d_small = s.grains.fraction_large >= 1.0 ? d2 : std::min(d1, d2);
  const double d_large = s.grains.fraction_large <= 0.0 ? d1 : std::max(d1, d2);
  const double d_mean = (1.0 - s.grains.fraction_large) * d1 + s.grains.fraction_large * d2;
  const double d_wall = 0.5 * (s.walls.d_min + s.walls.d_max);
  const bool piston = s.walls.top;
  const bool free_piston = piston && s.piston.motion == "free";

  r.decision.coordination_source = measured_coordination ? "measured" : "geometric bound";
  const double z = std::max(1.0, measured_coordination.value_or(
                                     static_cast<double>(kissing_number(d_small, d_large))));
  r.decision.coordination = z;

  // The largest force a floor contact carries (the whole weight and load rest on the floor).
  const double floor_contacts = std::max(1.0, s.box.Lx / d_mean);
  const double load = n * m * s.gravity.g + s.piston.P * s.box.Lx +
                      (free_piston ? s.piston.M * s.gravity.g : 0.0);
  const double floor_force = kForceSpread * load / floor_contacts;

  std::vector<ClassGeometry> classes;
  if (n > 0) {
    if (s.grains.fraction_large < 1.0) classes.push_back({"grain_grain_small_small", d1, d1, 0.5 * m});
    if (mixed) classes.push_back({"grain_grain_small_large", d1, d2, 0.5 * m});
    if (s.grains.fraction_large > 0.0) classes.push_back({"grain_grain_large_large", d2, d2, 0.5 * m});
    if (s.walls.bottom) classes.push_back({"grain_wall", d_small, d_wall, m});
    if (piston)
      classes.push_back({"grain_piston", d_small, d_wall,
                         free_piston ? contact::effective_mass(m, s.piston.M) : m});
  }

  // One class alone and with z contacts.
  auto figures_of = [&](const ClassGeometry& c) {
    PairClassFigures f;
    f.name = c.name;
    f.m_eff = c.m_eff;
    const double R = 0.5 * c.d_i * 0.5 * c.d_j / (0.5 * c.d_i + 0.5 * c.d_j);
    f.reduced_radius = R;
    const double d_min_pair = std::min(c.d_i, c.d_j);
    const double xi_static = static_overlap(s, R, floor_force);
    const double xi_impact = impact_overlap(s, R, c.m_eff, U);
    f.overlap_static = xi_static / d_min_pair;
    f.overlap_impact = xi_impact / d_min_pair;
    // Hertz: the stiffness at the deepest overlap expected (at least the static one at the floor,
    // and a unit-speed impact, so a scene at rest still gets a finite stiffness).
    const double xi = std::max({xi_static, xi_impact, impact_overlap(s, R, c.m_eff, 1.0)});
    const auto [k, g] = law_at(s, gamma, R, xi);
    f.k = k;
    f.gamma = g;
    const contact::PairClass single{c.m_eff, k, g};
    f.zeta = single.damping_ratio();
    if (s.contact.law == "hooke") {
      f.restitution = s.contact.clip_attraction ? single.clipped_restitution() : single.restitution();
      f.contact_time = s.contact.clip_attraction ? single.clipped_contact_time() : single.contact_time();
    } else {
      const contact::Hertz h{s.contact.k, gamma};
      const double v0 = std::max(U, 1.0);
      f.restitution = std::max(0.0, contact::hertz_restitution(h, R, c.m_eff, v0));
      f.contact_time = contact::hertz_contact_time(h, R, c.m_eff, v0);
    }
    f.dt_crit_single = single.critical_time_step();
    f.coordination = z;
    // Proportional damping: m_eff/z' gives ω = sqrt(z') ω0 and ζ = sqrt(z') ζ0, z' = the mode factor.
    const double mode_factor = std::max(1.0, kIsotropicModeShare * z);
    f.dt_crit = contact::PairClass{c.m_eff / mode_factor, k, g}.critical_time_step();
    return f;
  };
  std::vector<PairClassFigures> figures;
  for (const auto& c : classes) figures.push_back(figures_of(c));

  // The grains' worst Δt/Δt_crit; the grain–piston class counts only with an explicit piston
  // (a SUNDIALS piston is a wall of prescribed motion to the grains, see below).
  const auto worst_grain_ratio = [&](bool sundials_piston) {
    double worst = 0.0;
    for (const auto& f : figures) {
      const double crit = sundials_piston && f.name == "grain_piston"
                              ? figures_of({"grain_piston", d_small, d_wall, m}).dt_crit
                              : f.dt_crit;
      worst = std::max(worst, dt / crit);
    }
    return worst;
  };

  // Piston figures at the full Δt first (they decide whether it goes to SUNDIALS).
  PistonFigures p;
  p.present = piston;
  p.free = free_piston;
  double piston_dt_crit = kInf;
  if (free_piston && n > 0) {
    p.contacts = std::max(1.0, std::min(n, s.box.Lx / d_mean));
    const auto top = std::find_if(figures.begin(), figures.end(),
                                  [](const PairClassFigures& f) { return f.name == "grain_piston"; });
    const double k = top != figures.end() ? top->k : s.contact.k;
    const double g = top != figures.end() ? top->gamma : gamma;
    p.omega = std::sqrt(p.contacts * k / s.piston.M);
    p.zeta = p.contacts * 0.5 * g / (2.0 * std::sqrt(p.contacts * k * s.piston.M));
    piston_dt_crit = 2.0 / ((std::sqrt(1.0 + p.zeta * p.zeta) + p.zeta) * p.omega);
    p.dt_crit = piston_dt_crit;
  }

  // The piston integrator.
  const std::string& asked = s.piston.integrator;
  if (!free_piston || n == 0) {
    r.decision.piston_integrator = "none";
  } else if (asked == "auto") {
    // The explicit piston needs sub-steps of the whole system once it is stiff; the CVODE piston
    // costs about kCvodeAdvanceCost grain-steps per step. The cheaper of the two.
    const auto substeps_for = [](double ratio) {
      return ratio > kStabilityWarnFraction ? std::ceil(ratio / kSubstepTarget) : 1.0;
    };
    const double grain_substeps = substeps_for(worst_grain_ratio(false));
    const double piston_substeps =
        std::max(substeps_for(dt / piston_dt_crit), std::ceil(p.omega * dt / kPistonOmegaDtMax));
    const double extra = std::max(0.0, piston_substeps - grain_substeps) * n;
    const bool use_sundials = extra > kCvodeAdvanceCost;
    r.decision.piston_integrator = use_sundials ? "sundials" : "explicit";
    if (piston_substeps > grain_substeps)
      add(r, Severity::note, "piston.integrator",
          std::string("piston.integrator = auto -> ") + (use_sundials ? "sundials" : "explicit") +
              ": the explicit piston (omega_p*dt = " + format_double(p.omega * dt) + ", dt/dt_crit = " +
              format_double(dt / piston_dt_crit) + ") needs " + format_double(piston_substeps) +
              " sub-steps, costing " + format_double(extra) + " extra grain-steps a step against ~" +
              format_double(kCvodeAdvanceCost) + " for the CVODE piston");
  } else {
    r.decision.piston_integrator = asked;
  }
  // A SUNDIALS piston moves on its own clock, grains frozen: to the explicit grains it is a wall
  // of prescribed motion, so the grain–piston class has m_eff = m.
  if (r.decision.piston_integrator == "sundials")
    for (auto& f : figures)
      if (f.name == "grain_piston") f = figures_of({"grain_piston", d_small, d_wall, m});

  double worst_ratio_at_dt = 0.0;
  for (const auto& f : figures) worst_ratio_at_dt = std::max(worst_ratio_at_dt, dt / f.dt_crit);

  // Sub-steps: the grains' worst class (and the piston when it stays explicit).
  // The explicit piston counts with its stability and its accuracy (ω_p h ≤ kPistonOmegaDtMax),
  // written as a ratio that the same ceil(ratio/target) turns into its sub-steps.
  double worst = worst_ratio_at_dt;
  if (r.decision.piston_integrator == "explicit")
    worst = std::max({worst, dt / piston_dt_crit, p.omega * dt / kPistonOmegaDtMax * kSubstepTarget});
  const std::int64_t asked_substeps = s.integrator.substeps;
  std::int64_t substeps = asked_substeps > 0 ? asked_substeps : 1;
  bool too_many_substeps = false;
  if (asked_substeps == 0 && worst > kStabilityWarnFraction) {
    // Refused past kMaxSubsteps (scene::substeps_within_limit). The sub-steps are then kept at
    // the most, so that the figures below stay finite and name the limit too.
    const std::optional<std::int64_t> within = scene::substeps_within_limit(worst / kSubstepTarget);
    too_many_substeps = !within;
    if (within) {
      substeps = *within;
    } else {
      const double needed = std::ceil(worst / kSubstepTarget);
      substeps = scene::kMaxSubsteps;
      add(r, Severity::refusal, "integrator.dt",
          "integrator.substeps = 0 (auto) would need " + format_double(needed) + " sub-steps (integrator.dt = " +
              format_double(dt) + " is " + format_double(worst) + " of the explicit limit, contact.k = " +
              format_double(s.contact.k) + "), more than the limit of " + std::to_string(scene::kMaxSubsteps) +
              ": lower integrator.dt or contact.k");
    }
  }
  r.decision.substeps = substeps;
  const double h = dt / static_cast<double>(substeps);
  r.decision.step = h;
  if (asked_substeps == 0 && substeps > 1 && !too_many_substeps)
    add(r, Severity::note, "integrator.substeps",
        "integrator.substeps = 0 (auto) -> " + std::to_string(substeps) + " sub-steps of " +
            format_double(h) + ": integrator.dt = " + format_double(dt) + " is " +
            format_double(worst) + " of the explicit limit (target " + format_double(kSubstepTarget) + ")");

  const std::string limit_hint = asked_substeps > 0 ? " (or integrator.substeps = 0 for automatic sub-steps)" : "";
  for (auto& f : figures) {
    f.dt_ratio = h / f.dt_crit;
    f.steps_per_contact = f.contact_time / h;
    const std::string where = f.name + ": dt/dt_crit = " + format_double(f.dt_ratio) + " (zeta = " +
                              format_double(f.zeta) + ", z = " + format_double(z) + ")";
    if (f.dt_ratio > kStabilityLimit)
      add(r, Severity::refusal, "integrator.dt",
          where + " is beyond the explicit limit " + format_double(kStabilityLimit) +
              ": lower integrator.dt = " + format_double(dt) + limit_hint);
    else if (f.dt_ratio > kStabilityWarnFraction)
      add(r, Severity::warning, "integrator.dt",
          where + " is above " + format_double(kStabilityWarnFraction) + " of the explicit limit");
    const double overlap = std::max(f.overlap_static, f.overlap_impact);
    const std::string key = f.overlap_impact > f.overlap_static ? "shear.U" : "piston.P";
    const std::string overlap_text =
        f.name + ": expected overlap " + format_double(overlap) + " of the smaller diameter (" +
        (f.overlap_impact > f.overlap_static ? "impacts at shear.U = " + format_double(U)
                                             : "static load, piston.P = " + format_double(s.piston.P)) +
        ", contact.k = " + format_double(s.contact.k) + ")";
    if (overlap > s.integrator.max_overlap)
      add(r, Severity::refusal, key,
          overlap_text + " is beyond integrator.max_overlap = " + format_double(s.integrator.max_overlap) +
              ": the disks would pass through each other; lower " + key + " or raise contact.k");
    else if (overlap > kOverlapWarnFraction)
      add(r, Severity::warning, key,
          overlap_text + " is above " + format_double(kOverlapWarnFraction) + ": not a small-deformation contact");
  }
  if (free_piston && n > 0) {
    p.omega_dt = p.omega * h;
    p.dt_ratio = h / piston_dt_crit;
    if (r.decision.piston_integrator == "explicit") {
      const std::string where = "piston: omega_p*dt = " + format_double(p.omega_dt) + ", dt/dt_crit = " +
                                format_double(p.dt_ratio) + " (M = " + format_double(s.piston.M) + ")";
      if (p.dt_ratio > kStabilityLimit)
        add(r, Severity::refusal, "piston.M",
            where + " is beyond the explicit limit: use piston.integrator = \"sundials\" or \"auto\", "
                    "raise piston.M or lower integrator.dt");
      else if (p.dt_ratio > kStabilityWarnFraction || p.omega_dt > kPistonOmegaDtMax)
        add(r, Severity::warning, "piston.M",
            where + ": the explicit piston is inaccurate here (use integrator.substeps = 0, or "
                    "piston.integrator = \"sundials\" or \"auto\")");
    }
  }
  if (n == 0) add(r, Severity::note, "grains.N", "grains.N = 0: no grains, nothing to integrate but the piston");
  r.classes = std::move(figures);
  r.piston = p;
  return r;
}

void enforce(const StabilityReport& report, bool force, bool force_offered) {
  if (!report.refused() || force) return;
  // One line: the first refusal of each parameter (the pair classes often repeat one cause).
  std::string text;
  std::vector<std::string> named;
  for (const auto& f : report.findings) {
    if (f.severity != Severity::refusal) continue;
    if (std::find(named.begin(), named.end(), f.parameter) != named.end()) continue;
    named.push_back(f.parameter);
    text.append(text.empty() ? "" : "; ").append(f.parameter).append(": ").append(f.message);
  }
  throw core::ConfigError("the stability check refuses this scene: " + text + " (dilatancy-sim check shows every figure" +
                          (force_offered ? "; --force runs it anyway)" : ")"));
}

std::string stability_text(const StabilityReport& r) {
  std::string out;
  char line[320];
  std::snprintf(line, sizeof line, "%-24s %10s %10s %9s %9s %10s %8s %5s %10s %9s %9s %9s\n", "pair class",
                "k", "m_eff", "zeta", "e", "t_c", "t_c/dt", "z", "dt_crit", "dt/crit", "ovl_stat",
                "ovl_imp");
  out += line;
  for (const auto& c : r.classes) {
    std::snprintf(line, sizeof line,
                  "%-24s %10.4g %10.4g %9.4g %9.4g %10.4g %8.4g %5.3g %10.4g %9.4g %9.3g %9.3g\n",
                  c.name.c_str(), c.k, c.m_eff, c.zeta, c.restitution, c.contact_time, c.steps_per_contact,
                  c.coordination, c.dt_crit, c.dt_ratio, c.overlap_static, c.overlap_impact);
    out += line;
  }
  if (r.piston.free && r.piston.omega > 0) {
    std::snprintf(line, sizeof line,
                  "piston: n_c = %.3g contacts, omega_p = %.4g, zeta_p = %.3g, omega_p*dt = %.3g, "
                  "dt/dt_crit = %.3g\n",
                  r.piston.contacts, r.piston.omega, r.piston.zeta, r.piston.omega_dt, r.piston.dt_ratio);
    out += line;
  } else {
    out += r.piston.present ? "piston: fixed (no piston dynamics, no solver)\n" : "piston: none\n";
  }
  std::snprintf(line, sizeof line, "decision: %lld sub-step(s) of %.4g, piston integrator %s, z = %.3g (%s)\n",
                static_cast<long long>(r.decision.substeps), r.decision.step,
                r.decision.piston_integrator.c_str(), r.decision.coordination,
                r.decision.coordination_source.c_str());
  out += line;
  for (const auto& f : r.findings) {
    const char* tag = f.severity == Severity::refusal ? "REFUSED" : f.severity == Severity::warning ? "warning" : "note";
    out.append(tag).append(": ").append(f.message).append("\n");
  }
  if (r.findings.empty()) out += "no warnings\n";
  return out;
}

void stability_json(core::JsonWriter& j, const StabilityReport& r) {
  j.key("pair_classes").begin_array();
  for (const auto& c : r.classes) {
    j.begin_object().field("name", c.name);
    PairClassFigures copy = c;
    for (const auto& f : core::fields_of(copy)) j.field(f.key, *std::get<double*>(f.target));
    j.end_object();
  }
  j.end_array();
  j.key("piston").begin_object();
  PistonFigures p = r.piston;
  j.field("present", p.present).field("free", p.free);
  for (const auto& f : core::fields_of(p))
    if (std::holds_alternative<double*>(f.target)) j.field(f.key, *std::get<double*>(f.target));
  j.end_object();
  j.key("decision").begin_object();
  j.field("substeps", r.decision.substeps).field("step", r.decision.step);
  j.field("piston_integrator", r.decision.piston_integrator);
  j.field("coordination", r.decision.coordination).field("coordination_source", r.decision.coordination_source);
  j.field("warnings", r.decision.warnings).field("refusals", r.decision.refusals);
  j.end_object();
  j.key("findings").begin_array();
  for (const auto& f : r.findings) {
    const char* tag = f.severity == Severity::refusal ? "refusal" : f.severity == Severity::warning ? "warning" : "note";
    j.begin_object().field("severity", tag).field("parameter", f.parameter).field("message", f.message).end_object();
  }
  j.end_array();
}

}  // namespace dilatancy::dynamics
