#pragma once
/// Checkpoints: the complete state of a run (grains, piston, the stepper's stored
/// acceleration, RNG, step counter, the run file's lengths) as named arrays, integers and
/// texts in one small HDF5 file (docs/output.md, "Checkpoint").
///
/// write_checkpoint() writes NAME.tmp, fsyncs it, renames it over NAME and fsyncs the folder,
/// so a kill at any moment leaves either the previous checkpoint or the new one under NAME —
/// never a mixture. Doubles are stored as IEEE F64LE and come back bit for bit.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace dilatancy::io {

/// The `kind` attribute of a checkpoint's root; read_checkpoint() refuses anything else.
inline constexpr std::string_view kCheckpointKind = "dilatancy.checkpoint/1";

/// What the engine saves; the keys are its own (no '/' in a key).
struct Checkpoint {
  std::map<std::string, std::vector<double>> arrays;   // e.g. "q", "v", "a" (state::Coords)
  std::map<std::string, std::int64_t> integers;        // e.g. "step", "run_file/..."
  std::map<std::string, std::string> texts;            // e.g. "rng" (operator<< of the engine)

  friend bool operator==(const Checkpoint&, const Checkpoint&) = default;
};

/// Writes `c` atomically to `path` (see above). Throws NumericalError naming the array and the
/// index if an array holds a non-finite number (a state we could not resume from honestly),
/// IoError if the disk refuses.
void write_checkpoint(const std::filesystem::path& path, const Checkpoint& c);

/// Reads a checkpoint written by write_checkpoint(). Refuses, with ConfigError naming the
/// file, a missing, non-HDF5, truncated or foreign file (wrong or missing `kind`).
[[nodiscard]] Checkpoint read_checkpoint(const std::filesystem::path& path);

/// Forces the file's data to the disk (fsync), so that a rename after it is durable.
/// Throws IoError naming the file.
void sync_to_disk(const std::filesystem::path& path);

}  // namespace dilatancy::io
