#include "dilatancy/io/atomic_output.hpp"

#include "dilatancy/core/error.hpp"
#include "dilatancy/io/checkpoint.hpp"  // sync_to_disk

namespace dilatancy::io {

AtomicOutput::AtomicOutput(std::filesystem::path final_path)
    : final_(std::move(final_path)), temporary_(final_.string() + ".partial") {
  std::error_code ec;
  if (final_.has_parent_path() && !std::filesystem::is_directory(final_.parent_path(), ec))
    throw core::IoError(final_.string() + ": folder " + final_.parent_path().string() +
                        " does not exist");
  // A stale complete-looking file from an earlier run must not survive a failed rerun.
  std::filesystem::remove(final_, ec);
  std::filesystem::remove(temporary_, ec);
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(temporary_, ec);
  }
}

void AtomicOutput::commit() {
  // On the disk before it has its name, and the name on the disk after: a power cut then
  // leaves no file under the final name that is not complete.
  sync_to_disk(temporary_);
  std::error_code ec;
  std::filesystem::rename(temporary_, final_, ec);
  if (ec) throw core::IoError(final_.string() + ": cannot move the finished file into place: " +
                              ec.message());
  committed_ = true;
  sync_to_disk(final_.has_parent_path() ? final_.parent_path() : std::filesystem::path("."));
}

}  // namespace dilatancy::io
