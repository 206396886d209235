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
///
/// The same lock guards a run's output (`dilatancy-sim run`, RUN.h5.lock): its holder records
/// its process id in the file, so the process refused can name it, and removes the file when
/// done. A lock taken on a file that was removed meanwhile is dropped and taken again on the
/// new file, so removing a lock file never lets two processes hold "the same" lock.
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

  FileLock(FileLock&& other) noexcept : fd_(other.fd_), file_(std::move(other.file_)) { other.fd_ = -1; }
  FileLock& operator=(FileLock&& other) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  ~FileLock();

  /// The descriptor, to duplicate into a child that must keep the lock while it runs.
  [[nodiscard]] int descriptor() const noexcept { return fd_; }

  /// Writes this process's id into the lock file (replacing its contents): OFD locks do not
  /// report their holder. IoError when the write fails.
  void record_holder() const;
  /// The process id last recorded in `file` by record_holder(), or 0 when there is none.
  [[nodiscard]] static long recorded_holder(const std::filesystem::path& file);
  /// Removes the lock file while still holding the lock (then releases it).
  void remove_file();

 private:
  FileLock(int fd, std::filesystem::path file) noexcept : fd_(fd), file_(std::move(file)) {}
  int fd_ = -1;
  std::filesystem::path file_;
};

}  // namespace dilatancy::sweep
