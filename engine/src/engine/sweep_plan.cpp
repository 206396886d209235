#include "dilatancy/sweep/sweep_plan.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/dynamics/prepare.hpp"
#include "dilatancy/io/toml_document.hpp"

namespace dilatancy::sweep {

namespace {

using core::ConfigError;
using core::format_double;

/// Refuses a repeated value: two points with the same parameters would write the same file.
void require_distinct(const std::vector<double>& values, const std::string& where) {
  for (std::size_t i = 0; i < values.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (values[i] == values[j])
        throw ConfigError(where + ": " + format_double(values[i]) +
                          " appears twice; expected distinct values (each point is one run file)");
}

std::vector<std::string> parse_laws(const std::string& text, const std::string& where) {
  std::vector<std::string> laws;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    std::string word = text.substr(start, comma - start);
    word.erase(0, word.find_first_not_of(" \t"));
    word.erase(word.find_last_not_of(" \t") + 1);
    if (word != "hooke" && word != "hertz") {
      const std::string near = core::nearest_key(word, {"hooke", "hertz"});
      throw ConfigError(where + " = \"" + text + "\": \"" + word + "\" is not a law; expected \"hooke\", "
                        "\"hertz\" or \"hooke, hertz\"" + (near.empty() ? "" : " (did you mean \"" + near + "\"?)"));
    }
    if (std::find(laws.begin(), laws.end(), word) != laws.end())
      throw ConfigError(where + " = \"" + text + "\": \"" + word + "\" appears twice; expected distinct laws");
    laws.push_back(word);
    start = comma + 1;
  }
  return laws;
}

constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();
bool is_unset(const std::vector<double>& list) { return list.size() == 1 && std::isnan(list[0]); }

}  // namespace

std::string point_name(double U, double gamma, const std::string& law, std::int64_t seed) {
  // Appended piece by piece: GCC 12's -Wrestrict misfires on a chain of operator+ here.
  std::string name = "U";
  name.append(format_double(U)).append("_g").append(format_double(gamma));
  name.append("_").append(law).append("_s").append(std::to_string(seed));
  return name;
}

SweepPlan load_sweep_plan(const std::filesystem::path& file) {
  SweepPlan plan;
  plan.file = file;
  io::TomlDocument doc(file);
  SweepAxes axes;
  // A list the file leaves out keeps this marker (a NaN the TOML reader can never produce),
  // which tells "absent: the scene's one value" from an explicit empty list (an error).
  axes.U = axes.gamma = axes.seed = {kUnset};
  doc.read("sweep", core::fields_of(axes));
  auto where = [&](std::string_view key) { return "sweep." + std::string(key) + " in " + file.string(); };

  // The shared scene: the base file (or the built-in default), then the sweep file's own tables.
  std::filesystem::path base;
  if (!axes.scene.empty()) {
    base = axes.scene;
    if (base.is_relative()) base = file.parent_path() / base;
  }
  scene::SceneConfig shared = scene::load_scene(base, {});
  scene::for_each_table(shared, [&](std::string_view name, const core::FieldList& fields) { doc.read(name, fields); });
  doc.require_all_consumed();
  try {
    scene::validate(shared);
  } catch (const ConfigError& e) {
    throw ConfigError(file.string() + ": " + e.what());
  }

  for (const auto& [key, list] : {std::pair{"U", &axes.U}, {"gamma", &axes.gamma}, {"seed", &axes.seed}}) {
    if (list->empty())
      throw ConfigError(where(key) + " = []: expected at least one value (leave the key out to use the "
                        "scene's one value)");
    if (is_unset(*list)) list->clear();
    require_distinct(*list, where(key));
  }
  for (const double s : axes.seed)
    if (std::floor(s) != s)
      throw ConfigError(where("seed") + " = " + format_double(s) + ": expected an integer in [0, 2^53]");

  // An axis left out is the scene's one value, and is not overridden.
  const bool sweep_U = !axes.U.empty(), sweep_gamma = !axes.gamma.empty(), sweep_seed = !axes.seed.empty();
  const std::vector<double> Us = sweep_U ? axes.U : std::vector<double>{shared.shear.U};
  const std::vector<double> gammas =
      sweep_gamma ? axes.gamma : std::vector<double>{scene::resolved_gamma(shared)};
  std::vector<std::int64_t> seeds;
  if (sweep_seed)
    for (const double s : axes.seed) seeds.push_back(static_cast<std::int64_t>(s));
  else
    seeds.push_back(shared.run.seed);
  const std::vector<std::string> laws =
      axes.law.empty() ? std::vector<std::string>{shared.contact.law} : parse_laws(axes.law, where("law"));

  plan.scene = shared;
  plan.scene_toml = scene::to_toml(plan.scene);
  plan.refine_rounds = axes.refine;
  for (const auto& law : laws)
    for (const std::int64_t seed : seeds)
      for (const double gamma : gammas)
        for (const double U : Us) {
          SweepPoint p;
          p.row = plan.points.size();
          p.law = law;
          p.seed = seed;
          p.U = U;
          p.overrides.push_back("contact.law=" + law);
          if (sweep_seed) p.overrides.push_back("run.seed=" + std::to_string(seed));
          if (sweep_gamma) p.overrides.push_back("contact.gamma=" + format_double(gamma));
          if (sweep_U) p.overrides.push_back("shear.U=" + format_double(U));
          scene::SceneConfig s = shared;
          try {
            for (const auto& o : p.overrides) scene::apply_override(s, o);
            scene::validate(s);
          } catch (const ConfigError& e) {
            throw ConfigError(file.string() + ": point U = " + format_double(U) + ", law = " + law +
                              (sweep_gamma ? ", gamma = " + format_double(gamma) : std::string()) +
                              ", seed = " + std::to_string(seed) + ": " + e.what());
          }
          p.gamma = scene::resolved_gamma(s);
          p.name = point_name(p.U, p.gamma, p.law, p.seed);
          if (s.prepare.enabled && s.grains.x.empty()) {
            p.prepared_name =
                dynamics::preparation_file("", dynamics::preparation_key(s)).filename().string();
            p.prepared_folder = s.prepare.cache_dir;
          }
          plan.points.push_back(std::move(p));
        }
  return plan;
}

SweepPlan refinement_plan(const SweepPlan& base, const std::vector<RefinementRequest>& requests,
                          const std::function<std::filesystem::path(const SweepPoint&)>& packing_folder) {
  SweepPlan plan;
  plan.file = base.file;
  plan.scene = base.scene;
  plan.scene_toml = base.scene_toml;
  for (const RefinementRequest& r : requests) {
    // One template per seed: the group's base point at the lowest row.
    std::vector<const SweepPoint*> templates;
    for (const SweepPoint& p : base.points) {
      if (p.law != r.law || p.gamma != r.gamma) continue;
      if (std::none_of(templates.begin(), templates.end(), [&](const SweepPoint* t) { return t->seed == p.seed; }))
        templates.push_back(&p);
    }
    for (const SweepPoint* t : templates)
      for (const double U : r.U) {
        SweepPoint p = *t;
        p.row = plan.points.size();
        p.U = U;
        std::erase_if(p.overrides, [](const std::string& o) {
          return o.starts_with("shear.U=") || o.starts_with("prepare.cache_dir=");
        });
        p.overrides.push_back("shear.U=" + format_double(U));
        if (!p.prepared_name.empty()) {
          p.prepared_folder = packing_folder(*t);
          p.overrides.push_back("prepare.cache_dir=" + p.prepared_folder.string());
        }
        p.name = point_name(p.U, p.gamma, p.law, p.seed);
        plan.points.push_back(std::move(p));
      }
  }
  return plan;
}

}  // namespace dilatancy::sweep
