#pragma once
/// An exclusive lock on a file, the way several processes (pool children, MPI ranks, Slurm
/// tasks) agree on who runs a sweep point or makes a prepared packing.
///
/// It is a Linux open-file-description lock (fcntl F_OFD_SETLK): it belongs to the open file,
/// not to the process, so a child that receives a duplicate of the descriptor keeps the lock
/// held for as long as either of them lives, and the kernel drops it when the last one dies
/// (SIGKILL included) — a lock can never outlive its holders. `is_held` asks without taking
/// it, so looking at a sweep never disturbs one that runs. The descriptor is close-on-exec:
/// only a child given an explicit duplicate inherits it. Over NFS the kernel maps these to
/// POSIX byte-range locks (lockd / NFSv4), which is what cluster file systems support.
#include <filesystem>
#include <optional>

namespace dilatancy::sweep {

class FileLock {
 public:
  /// The lock, or nullopt when another open file holds it. Creates the file. IoError when the
  /// file cannot be opened.
  [[nodiscard]] static std::optional<FileLock> try_acquire(const std::filesystem::path& file);
  /// Waits for the lock.
  [[nodiscard]] static FileLock acquire(const std::filesystem::path& file);
  /// True when some open file holds the lock (false also when the file does not exist).
  [[nodiscard]] static bool is_held(const std::filesystem::path& file);

  FileLock(FileLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  FileLock& operator=(FileLock&& other) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  ~FileLock();

  /// The descriptor, to duplicate into a child that must keep the lock while it runs.
  [[nodiscard]] int descriptor() const noexcept { return fd_; }

 private:
  explicit FileLock(int fd) noexcept : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace dilatancy::sweep
