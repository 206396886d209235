#include "dilatancy/sweep/file_lock.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "dilatancy/core/error.hpp"

namespace dilatancy::sweep {

namespace {

int open_lock_file(const std::filesystem::path& file) {
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    throw core::IoError(file.string() + ": cannot open the lock file: " + std::strerror(errno));
  return fd;
}

struct flock whole_file(short type) {
  struct flock l {};
  l.l_type = type;
  l.l_whence = SEEK_SET;
  l.l_start = 0;
  l.l_len = 0;  // to the end, however long
  l.l_pid = 0;  // required for OFD locks
  return l;
}

/// True when `fd` is still the file named `file`: a holder may have removed it (remove_file)
/// after we opened it and before we got the lock, and a lock on a removed file guards nothing.
bool still_named(int fd, const std::filesystem::path& file) {
  struct stat open_file {}, named {};
  return ::fstat(fd, &open_file) == 0 && ::stat(file.c_str(), &named) == 0 &&
         open_file.st_dev == named.st_dev && open_file.st_ino == named.st_ino;
}

}  // namespace

std::optional<FileLock> FileLock::try_acquire(const std::filesystem::path& file) {
  for (;;) {
    const int fd = open_lock_file(file);
    struct flock l = whole_file(F_WRLCK);
    if (::fcntl(fd, F_OFD_SETLK, &l) == 0) {
      if (still_named(fd, file)) return FileLock(fd, file);
      ::close(fd);  // removed by its last holder meanwhile: lock the new file
      continue;
    }
    const int error = errno;
    ::close(fd);
    if (error == EAGAIN || error == EACCES) return std::nullopt;
    throw core::IoError(file.string() + ": cannot lock: " + std::strerror(error));
  }
}

FileLock FileLock::acquire(const std::filesystem::path& file) {
  for (;;) {
    const int fd = open_lock_file(file);
    struct flock l = whole_file(F_WRLCK);
    while (::fcntl(fd, F_OFD_SETLKW, &l) != 0) {
      if (errno == EINTR) continue;  // a signal: the caller checks for a stop after the lock
      const int error = errno;
      ::close(fd);
      throw core::IoError(file.string() + ": cannot lock: " + std::strerror(error));
    }
    if (still_named(fd, file)) return FileLock(fd, file);
    ::close(fd);
  }
}

void FileLock::record_holder() const {
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size()))
    throw core::IoError(file_.string() + ": cannot write the lock file: " + std::strerror(errno));
}

long FileLock::recorded_holder(const std::filesystem::path& file) {
  std::ifstream in(file);
  long pid = 0;
  return in >> pid ? pid : 0;
}

void FileLock::remove_file() {
  if (fd_ < 0) return;
  std::error_code ec;
  std::filesystem::remove(file_, ec);  // before the release: see still_named()
  ::close(fd_);
  fd_ = -1;
}

bool FileLock::is_held(const std::filesystem::path& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  struct flock l = whole_file(F_WRLCK);
  const bool held = ::fcntl(fd, F_OFD_GETLK, &l) == 0 && l.l_type != F_UNLCK;
  ::close(fd);
  return held;
}

FileLock& FileLock::operator=(FileLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    file_ = std::move(other.file_);
    other.fd_ = -1;
  }
  return *this;
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace dilatancy::sweep
