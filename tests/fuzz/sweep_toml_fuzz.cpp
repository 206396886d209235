// Fuzz harness: a sweep TOML file through load_sweep_plan, as `dilatancy-sim sweep` reads it
// before it writes anything: the [sweep] axes, the base scene it names, the scene tables it
// overrides, and every point's own validated scene.
// Property: each point's overrides (what `run --set` receives) apply cleanly to the shared
// scene, so no point of an accepted plan can fail later for its own --set values.
#include <cstdint>
#include <fstream>

#include "dilatancy/scene/scene_config.hpp"
#include "dilatancy/sweep/sweep_plan.hpp"
#include "fuzz_support.hpp"

using namespace dilatancy;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // A base scene for `scene = "scene.toml"` (the form docs/sweeps.md shows), small and valid.
  std::ofstream(fuzz::scratch_folder() / "scene.toml") << "[grains]\nN = 40\n[box]\nLx = 8\n"
                                                          "[run]\nduration = 1\n";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "sweep.toml");
  fuzz::expect_clean([&] {
    const sweep::SweepPlan plan = sweep::load_sweep_plan(file);
    fuzz::require(!plan.points.empty(), "an accepted sweep has at least one point");
    for (const auto& point : plan.points) {
      scene::SceneConfig s = plan.scene;
      for (const auto& o : point.overrides) scene::apply_override(s, o);
      scene::validate(s);
    }
  });
  return 0;
}
