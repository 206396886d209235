#pragma once
/// A sweep over the (U, γ') plane (issue 6): the grid a sweep file names and the points it
/// expands to. One point = one run = one HDF5 file.
///
/// A sweep file is a scene file with one more table, [sweep], naming the axes:
///   [sweep]
///   scene = "scene.toml"      # optional base scene, relative to this file (default: built-in)
///   U = [4, 8, 14]            # shear.U
///   gamma = [10, 30]          # contact.gamma (γ')
///   law = "hooke"             # contact.law: "hooke", "hertz" or "hooke, hertz"
///   seed = [1, 2]             # run.seed
///   [grains]                  # any scene table: overrides of the base, shared by every point
///   N = 200
/// An axis left out takes the scene's one value (and is not overridden). The run length is the
/// scene's run.duration. Points are ordered law, seed, γ', U with U fastest, so the points that
/// share a prepared packing (same γ', law, seed and preparation) are one contiguous block.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "dilatancy/core/parameter.hpp"
#include "dilatancy/scene/scene_config.hpp"

namespace dilatancy::sweep {

/// [sweep] — the axes of the grid. Lists keep the order given; duplicates are refused.
struct SweepAxes {
  std::string scene;           // base scene file, relative to the sweep file ("" = built-in default)
  std::vector<double> U;       // shear.U values [σ1/time]
  std::vector<double> gamma;   // contact.gamma values (γ')
  std::string law;             // "hooke", "hertz" or a comma-separated list of both
  std::vector<double> seed;    // run.seed values (integers >= 0)
  std::int64_t refine = 0;     // rounds of automatic U refinement near U_c (docs/sweeps.md)
};
template <class F>
void describe(SweepAxes& a, F&& field) {
  field("scene", a.scene, "base scene file, relative to the sweep file (\"\" = built-in default)");
  field("U", a.U, "piston speeds U (shear.U), a list", core::bounds::non_negative);
  field("gamma", a.gamma, "damping values gamma' (contact.gamma), a list", core::bounds::non_negative);
  field("law", a.law, "contact law(s): \"hooke\", \"hertz\" or \"hooke, hertz\"");
  field("seed", a.seed, "random seeds (run.seed), a list of integers",
        core::Bound{0.0, 9007199254740992.0, false, false, "an integer in [0, 2^53]"});
  field("refine", a.refine, "rounds of automatic refinement of the U grid near U_c (0: none)",
        core::Bound{0.0, 10.0, false, false, "an integer in [0, 10]"});
}

struct SweepPoint {
  std::size_t row = 0;  // its manifest row (0-based): `--point K` and SLURM_ARRAY_TASK_ID
  double U = 0.0;
  double gamma = 0.0;   // γ' as the run resolves it
  std::string law;
  std::int64_t seed = 0;
  std::string name;                    // "U14_g10_hooke_s1": the run file's and the log's name
  std::vector<std::string> overrides;  // "table.key=value" passed to `run --set`
  /// The prepared packing this point starts from (prepare.hpp): its file name, and the folder
  /// the scene keeps it in ("" = the engine's default, prepared/ beside the run file). Empty
  /// name when the scene has no preparation.
  std::string prepared_name;
  std::filesystem::path prepared_folder;
};

struct SweepPlan {
  std::filesystem::path file;        // the sweep file
  scene::SceneConfig scene;          // the shared scene: base file, then the sweep file's tables
  std::string scene_toml;            // its resolved text: the children's scene file
  std::vector<SweepPoint> points;    // in row order
  std::int64_t refine_rounds = 0;    // [sweep] refine
};

/// New U values for one (law, γ') group of a sweep, chosen near its U_c.
struct RefinementRequest {
  std::string law;
  double gamma = 0.0;
  std::vector<double> U;  // not yet run in that group, ascending
};

/// The sub-sweep of one refinement round: for each request and each seed of the base plan's
/// points of that (law, γ'), a point at each new U, with the overrides of the base points and
/// their prepared packing (`packing_folder(p)`, the base sweep's folder, so no packing is made
/// twice). Rows are numbered from 0 in request order.
[[nodiscard]] SweepPlan refinement_plan(const SweepPlan& base, const std::vector<RefinementRequest>& requests,
                                        const std::function<std::filesystem::path(const SweepPoint&)>& packing_folder);

/// Reads and validates a sweep file like the scene loader does: unknown tables and keys are
/// refused with a suggestion, values outside their bounds name key, value and what is allowed,
/// and every point's scene is validated (ConfigError naming the point). No file is written.
[[nodiscard]] SweepPlan load_sweep_plan(const std::filesystem::path& file);

/// "U14_g10_hooke_s1": shortest round-trip numbers, so every point has its own name.
[[nodiscard]] std::string point_name(double U, double gamma, const std::string& law, std::int64_t seed);

}  // namespace dilatancy::sweep
