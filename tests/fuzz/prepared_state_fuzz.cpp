// Fuzz harness: bytes as a prepared state (HDF5, schema dilatancy.prepared/1) through
// dynamics::load_prepared, as a run reads the packing its preparation cached. The scene is
// fixed (the one the seeds were prepared for: tests/fuzz/make_seeds.sh), so the stored key
// matches and the reader goes past it into q, v, radius and the attributes.
#include <cstdint>
#include <string>

#include "dilatancy/dynamics/prepare.hpp"
#include "dilatancy/scene/scene_config.hpp"
#include "fuzz_support.hpp"

using namespace dilatancy;

namespace {

struct Scene {
  scene::SceneConfig config;
  dynamics::SceneGeometry geometry;
  std::string key;
};

/// tests/fuzz/seeds/scene.toml's scene, as make_seeds.sh prepares it.
const Scene& seed_scene() {
  static const Scene s = [] {
    Scene out;
    out.config.grains.N = 20;
    out.config.box.Lx = 6.0;
    out.config.run.duration = 3.0;
    out.config.run.sample_dt = 0.01;
    out.config.run.snapshot_dt = 1.0;
    out.config.run.checkpoint_interval = 1.0;
    out.config.prepare.max_time = 50.0;
    scene::validate(out.config);
    dynamics::SceneRandom random(static_cast<std::uint64_t>(out.config.run.seed));
    out.geometry = dynamics::build_geometry(out.config, random);
    out.key = dynamics::preparation_key(out.config);
    return out;
  }();
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const Scene& s = seed_scene();
  const auto file = fuzz::write_input(data, size, "prepared.h5");
  bool read = false;
  fuzz::expect_clean([&] { read = dynamics::load_prepared(file, s.key, s.geometry).has_value(); });
  if (!read && fuzz::last_outcome() == "accepted")
    fuzz::last_outcome() = "accepted, not read (another scene's key)";
  return 0;
}
