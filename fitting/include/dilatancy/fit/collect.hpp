#pragma once
/// `dilatancy-fit collect DIR`: one table of every complete run under a sweep directory
/// (docs/reduction.md §7). DIR is scanned recursively; a run file without /reduction is reduced
/// once with the default ReductionOptions and the results are written into it (write_reduction),
/// one with /reduction is only read (read_summary), so a second collect recomputes nothing.
///
///   const CollectResult r = collect(dir, {}, command_line);
///   write_collected_table(r.table, dir / "collected.h5", dir / "collected.csv");
///
/// What is not a row: folders named `prepared` (the cached packings) are not entered; files
/// that are not HDF5 (manifest, logs, pictures), HDF5 files of another kind (checkpoints,
/// prepared states, a collected table) and the writers' temporaries (*.flush, *.reducing,
/// *.tmp) are ignored; run files that are incomplete (*.partial, complete ≠ 1), of another
/// schema version, or that the reduction refuses are listed in `skipped` with the reason.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "dilatancy/fit/collected_table.hpp"
#include "dilatancy/fit/uc_estimate.hpp"

namespace dilatancy::fit {

struct SkippedRun {
  std::string file;    // relative to the sweep directory
  std::string reason;  // one line
};

struct CollectResult {
  CollectedTable table;              // rows sorted by law, γ', U, seed, file; U_c per group
  std::vector<SkippedRun> skipped;   // run files that gave no row
  std::int64_t reduced = 0;          // reduced now and written into the run file
  std::int64_t stored = 0;           // read from an existing /reduction
  std::int64_t ignored = 0;          // files that are not run files
  std::vector<std::string> warnings;  // about the sweep as a whole (duplicates, mixed scenes)
};

/// Collects `dir`. ConfigError when `dir` is not a folder. `command_line` goes into the table's
/// provenance and into the /reduction of the runs reduced now.
[[nodiscard]] CollectResult collect(const std::filesystem::path& dir, const UcOptions& uc,
                                    std::string_view command_line);

}  // namespace dilatancy::fit
