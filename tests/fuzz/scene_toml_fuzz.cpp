// Fuzz harness: a scene TOML file, through everything `dilatancy-sim run` does with it before
// the first step — load_scene (parse, read every table, refuse unknown keys, validate), the
// stability check and its refusals, the printed scene — and, for scenes small enough to build
// in a moment, the geometry (walls, grains) the run starts from.
// Property: the resolved scene printed as TOML (to_toml, what a run file stores) loads back to
// the same scene.
#include <cstdint>
#include <string>

#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/dynamics/prepare.hpp"
#include "dilatancy/dynamics/run.hpp"
#include "dilatancy/dynamics/stability.hpp"
#include "dilatancy/scene/scene_config.hpp"
#include "fuzz_support.hpp"

using namespace dilatancy;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "scene.toml");
  fuzz::expect_clean([&] {
    scene::SceneConfig s = scene::load_scene(file, {});
    const dynamics::StabilityReport report = dynamics::check_stability(s);
    (void)dynamics::stability_text(report);
    core::JsonWriter json;
    json.begin_object();
    dynamics::stability_json(json, report);
    json.end_object();
    (void)dynamics::describe_scene(s);

    const std::string text = scene::to_toml(s);
    const auto again_file = fuzz::write_input(reinterpret_cast<const std::uint8_t*>(text.data()),
                                              text.size(), "resolved.toml");
    scene::SceneConfig again = scene::load_scene(again_file, {});
    fuzz::require(scene::to_toml(again) == text, "to_toml(load_scene(to_toml(s))) == to_toml(s)");

    dynamics::enforce(report, false);
    // The geometry costs O(N + Lx / d_min); a large scene is a valid scene, not a bug, and
    // building it would only slow the fuzzer down.
    if (scene::grain_count(s) <= 2000 && s.box.Lx / s.walls.d_min <= 2000) {
      dynamics::SceneRandom random(static_cast<std::uint64_t>(s.run.seed));
      (void)dynamics::build_geometry(s, random);
    }
  });
  return 0;
}
