#pragma once
/// An output file that appears under its final name only when it is complete: it is written
/// as NAME.partial and renamed by commit() (fsynced before and after). If the writer throws
/// or the process dies, no file under NAME looks complete (a stale NAME from an earlier run is
/// removed first).
#include <filesystem>

namespace dilatancy::io {

class AtomicOutput {
 public:
  explicit AtomicOutput(std::filesystem::path final_path);
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;
  ~AtomicOutput();

  [[nodiscard]] const std::filesystem::path& temporary() const noexcept { return temporary_; }
  [[nodiscard]] const std::filesystem::path& final_path() const noexcept { return final_; }
  /// Renames the temporary file to its final name (IoError on failure).
  void commit();

 private:
  std::filesystem::path final_;
  std::filesystem::path temporary_;
  bool committed_ = false;
};

}  // namespace dilatancy::io
