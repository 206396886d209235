#pragma once
/// `dilatancy-sim sweep SWEEP.toml --dir DIR [--jobs J] [--retry-failed] [--json] [--dry-run]
///  [--slurm] [--point K|slurm] [--quiet]` — the command line of a sweep (docs/sweeps.md).
#include <string>

#include "dilatancy/core/command_line.hpp"

namespace dilatancy::sweep {

/// Runs the command. Exit code: 0 when every point of this process is done, 1 when some
/// failed or are left, 130 when a signal stopped it, 2 for a bad sweep file or option.
int sweep_command(core::CommandLine& cl, const std::string& command_line);

}  // namespace dilatancy::sweep
