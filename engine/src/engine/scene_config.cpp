#include "dilatancy/scene/scene_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dilatancy/contact/pair_class.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/io/toml_document.hpp"

namespace dilatancy::scene {

namespace {

using core::ConfigError;
using core::format_double;

void require_choice(const std::string& key, const std::string& value,
                    std::initializer_list<std::string_view> allowed) {
  if (std::find(allowed.begin(), allowed.end(), value) != allowed.end()) return;
  std::string list;
  for (const auto a : allowed) list += (list.empty() ? "" : ", ") + std::string("\"") + std::string(a) + "\"";
  std::vector<std::string_view> names(allowed);
  const std::string near = core::nearest_key(value, names);
  throw ConfigError(key + " = \"" + value + "\": expected one of " + list +
                    (near.empty() ? "" : " (did you mean \"" + near + "\"?)"));
}

void require(bool ok, const std::string& message) {
  if (!ok) throw ConfigError(message);
}

}  // namespace

std::int64_t grain_count(const SceneConfig& s) {
  return s.grains.x.empty() ? s.grains.N : static_cast<std::int64_t>(s.grains.x.size());
}

double resolved_gamma(const SceneConfig& s) {
  const auto& c = s.contact;
  const double m_eff = contact::effective_mass(s.grains.mass, s.grains.mass);
  if (c.gamma) return *c.gamma;
  if (c.restitution)
    return c.clip_attraction ? contact::gamma_from_clipped_restitution(*c.restitution, c.k, m_eff)
                             : contact::gamma_from_restitution(*c.restitution, c.k, m_eff);
  if (c.damping_ratio) return contact::gamma_from_damping_ratio(*c.damping_ratio, c.k, m_eff);
  return 10.0;
}

void validate(SceneConfig& s) {
  require_choice("contact.law", s.contact.law, {"hooke", "hertz"});
  require_choice("integrator.stepper", s.integrator.stepper, {"half_step_verlet", "velocity_verlet"});
  require_choice("piston.motion", s.piston.motion, {"free", "fixed"});
  require_choice("piston.integrator", s.piston.integrator, {"auto", "explicit", "sundials"});
  if (s.piston.integrator == "sundials")
    require(s.walls.top && s.piston.motion == "free",
            "piston.integrator = \"sundials\" needs a free piston (walls.top = true, "
            "piston.motion = \"free\")");

  const auto& c = s.contact;
  const int damping_forms = (c.gamma ? 1 : 0) + (c.restitution ? 1 : 0) + (c.damping_ratio ? 1 : 0);
  require(damping_forms <= 1, "contact.gamma, contact.restitution, contact.damping_ratio: give at "
                              "most one of the three (they are three ways to set the same damping)");
  require(c.law == "hooke" || !(c.restitution || c.damping_ratio),
          "contact.law = \"hertz\" with contact.restitution or contact.damping_ratio: a Hertzian "
          "contact's e and zeta depend on the impact speed; give contact.gamma instead");

  const auto& g = s.grains;
  const std::size_t n = g.x.size();
  require(g.y.size() == n, "grains.y has " + std::to_string(g.y.size()) + " entries, grains.x " +
                               std::to_string(n) + ": expected the same number");
  for (const auto& [name, list] : {std::pair{"vx", &g.vx}, {"vy", &g.vy}, {"species", &g.species}})
    require(list->empty() || list->size() == n,
            "grains." + std::string(name) + " has " + std::to_string(list->size()) +
                " entries: expected 0 (default) or " + std::to_string(n) + " (one per grain)");
  for (const double sp : g.species)
    require(sp == 0.0 || sp == 1.0, "grains.species = " + format_double(sp) + ": expected 0 or 1");
  if (n > 0)
    require(!s.prepare.enabled, "grains.x lists grains explicitly and prepare.enabled = true: "
                                "explicit grains are used as given; set prepare.enabled = false");
  for (const double x : g.x)
    require(x >= 0.0 && x < s.box.Lx, "grains.x = " + format_double(x) + ": expected a position in "
                                      "[0, Lx) with box.Lx = " + format_double(s.box.Lx));

  const auto& w = s.walls;
  require(w.d_min <= w.d_max, "walls.d_min = " + format_double(w.d_min) + ", walls.d_max = " +
                                  format_double(w.d_max) + ": expected d_min <= d_max");
  if (w.bottom || w.top)
    require(s.box.Lx >= 2 * w.d_max, "box.Lx = " + format_double(s.box.Lx) +
                                         ": expected at least 2 * walls.d_max = " +
                                         format_double(2 * w.d_max) + " so a wall row closes");
  if (w.top && !s.prepare.enabled)
    require(s.piston.Y0.has_value(), "walls.top = true and prepare.enabled = false: piston.Y0 (the "
                                     "piston's starting height) is needed");
  if (grain_count(s) == 0) {
    require(!s.prepare.enabled, "grains.N = 0 with prepare.enabled = true: there is nothing to "
                                "prepare; set prepare.enabled = false (with piston.Y0, or walls.top = false)");
    require(!(w.top && s.piston.motion == "free"),
            "grains.N = 0 with a free piston (walls.top = true, piston.motion = \"free\"): no grain holds "
            "the piston up, it would fall through the floor; set piston.motion = \"fixed\" or walls.top = false");
  }
  if (s.prepare.enabled) {
    require(w.bottom && w.top, "prepare.enabled = true needs walls.bottom and walls.top (the "
                               "preparation compresses the grains between them)");
    require(!s.piston.Y0.has_value(), "piston.Y0 is set and prepare.enabled = true: the "
                                      "preparation decides the height; drop one of them");
  }

  const auto& r = s.run;
  const double dt = s.integrator.dt;
  require(r.sample_dt >= dt, "run.sample_dt = " + format_double(r.sample_dt) +
                                 ": expected >= integrator.dt = " + format_double(dt));
  require(r.checkpoint_interval >= r.sample_dt,
          "run.checkpoint_interval = " + format_double(r.checkpoint_interval) +
              ": expected >= run.sample_dt = " + format_double(r.sample_dt));
  require(r.snapshot_dt >= r.sample_dt, "run.snapshot_dt = " + format_double(r.snapshot_dt) +
                                            ": expected >= run.sample_dt = " + format_double(r.sample_dt));
  require(r.duration >= r.sample_dt, "run.duration = " + format_double(r.duration) +
                                         ": expected >= run.sample_dt = " + format_double(r.sample_dt));
  const auto& ramp = s.shear.ramp;
  if (!ramp.empty()) {
    require(w.top, "shear.ramp is set and walls.top = false: the ramp drives the piston; set walls.top = true");
    require(ramp.front() == s.shear.U,
            "shear.ramp starts at " + format_double(ramp.front()) + " but shear.U = " +
                format_double(s.shear.U) + ": expected shear.U = " + format_double(ramp.front()) +
                " (the first plateau's U, at which the run starts)");
    const auto plateau_samples = static_cast<std::int64_t>(
        std::floor(r.duration / static_cast<double>(ramp.size()) / r.sample_dt));
    require(plateau_samples >= 4,
            "shear.ramp has " + std::to_string(ramp.size()) + " plateaus: with run.duration = " +
                format_double(r.duration) + " and run.sample_dt = " + format_double(r.sample_dt) +
                " each holds " + std::to_string(plateau_samples) +
                " samples; expected at least 4 (lengthen run.duration)");
  }
  // Step counts are 64-bit integers: a typo such as duration = 2e300 or dt = 1e-30 would
  // overflow them (and run "complete" with no step) or never end. 1e12 steps is years of CPU.
  constexpr double kMaxSteps = 1e12;
  auto steps = [&](const char* key, double time) {
    char count[32];
    std::snprintf(count, sizeof count, "%.3g", time / dt);
    require(time / dt <= kMaxSteps, std::string(key) + " / integrator.dt = " + format_double(time) + " / " +
                                        format_double(dt) + " = " + count + " steps: expected at most 1e12");
  };
  steps("run.duration", r.duration);
  if (s.prepare.enabled) steps("prepare.max_time", s.prepare.max_time);
  (void)resolved_gamma(s);  // range errors of restitution / damping_ratio surface here
}

double max_shear_velocity(const ShearConfig& c) {
  double U = c.U;
  for (const double u : c.ramp) U = std::max(U, u);
  return U;
}

void apply_override(SceneConfig& s, std::string_view assignment) {
  const auto eq = assignment.find('=');
  const auto dot = assignment.find('.');
  if (eq == std::string_view::npos || dot == std::string_view::npos || dot > eq)
    throw ConfigError("--set " + std::string(assignment) + ": expected table.key=value, e.g. "
                      "--set shear.U=14");
  const std::string table(assignment.substr(0, dot));
  const std::string key(assignment.substr(dot + 1, eq - dot - 1));
  const std::string_view value = assignment.substr(eq + 1);
  bool table_found = false, key_found = false;
  std::vector<std::string_view> tables, keys;
  std::vector<std::string> key_storage;
  for_each_table(s, [&](std::string_view name, const core::FieldList& fields) {
    tables.push_back(name);
    if (name != table) return;
    table_found = true;
    for (const auto& f : fields) {
      key_storage.emplace_back(f.key);
      if (f.key == key) {
        core::assign_from_text(f, value, "--set " + table + "." + key);
        key_found = true;
      }
    }
  });
  if (!table_found) {
    const std::string near = core::nearest_key(table, tables);
    throw ConfigError("--set " + std::string(assignment) + ": unknown table [" + table + "]" +
                      (near.empty() ? "" : "; did you mean [" + near + "]?"));
  }
  if (!key_found) {
    keys.assign(key_storage.begin(), key_storage.end());
    const std::string near = core::nearest_key(key, keys);
    throw ConfigError("--set " + std::string(assignment) + ": unknown key " + table + "." + key +
                      (near.empty() ? "" : "; did you mean " + table + "." + near + "?"));
  }
}

SceneConfig load_scene(const std::filesystem::path& file, const std::vector<std::string>& overrides) {
  SceneConfig s;
  if (file.empty()) {
    // The built-in default: the paper's scene narrowed to Lx = 15 (N = 1000, the same height
    // Ly(0) ≈ 94), so that it runs in about a minute; examples/03_paper_scene is the full one.
    s.grains.N = 1000;
    s.box.Lx = 15.0;
  } else {
    io::TomlDocument doc(file);
    for_each_table(s, [&](std::string_view name, const core::FieldList& fields) { doc.read(name, fields); });
    doc.require_all_consumed();
  }
  for (const auto& o : overrides) apply_override(s, o);
  try {
    validate(s);
  } catch (const ConfigError& e) {
    // The cross-key checks name keys; the file (and whether --set took part) makes it findable.
    if (file.empty()) throw;
    throw ConfigError(file.string() + (overrides.empty() ? ": " : " with --set: ") + e.what());
  }
  return s;
}

std::string to_toml(SceneConfig& s) {
  std::string out;
  for_each_table(s, [&](std::string_view name, const core::FieldList& fields) {
    out.append("[").append(name).append("]\n");
    for (const auto& f : fields) {
      const std::string value = core::field_value_text(f);
      if (value.empty() || value == "[]") continue;  // unset optional, empty list
      out.append(f.key).append(" = ").append(value).append("\n");
    }
    out.append("\n");
  });
  return out;
}

}  // namespace dilatancy::scene
