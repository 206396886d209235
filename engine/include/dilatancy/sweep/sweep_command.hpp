#pragma once
/// `dilatancy-sim sweep SWEEP.toml --dir DIR [--jobs J] [--retry-failed] [--json] [--dry-run]
///  [--slurm] [--point K|slurm] [--quiet]` — the command line of a sweep (docs/sweeps.md).
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "dilatancy/core/command_line.hpp"
#include "dilatancy/sweep/sweep_plan.hpp"

namespace dilatancy::sweep {

/// The refinement's data side (the fitting library's U_c, which the engine does not link):
/// given the sweep folder, the new U to run per (law, γ'); empty when U_c is pinned down.
using RefinementHook = std::function<std::vector<RefinementRequest>(const std::filesystem::path& dir)>;

/// Runs the command. With [sweep] refine = R > 0 and a hook, a local sweep whose points are all
/// done runs up to R refinement rounds, each a sub-sweep DIR/refine-r/ (resumable like any
/// sweep; the U it runs are fixed in DIR/refine-r/request.tsv the first time, so a resumed
/// round runs the same points). Exit code: 0 when every point of this process is done, 1 when some
/// failed or are left, 130 when a signal stopped it, 2 for a bad sweep file or option.
int sweep_command(core::CommandLine& cl, const std::string& command_line, const RefinementHook& refine = {});

}  // namespace dilatancy::sweep
