#include "dilatancy/sweep/file_lock.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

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

}  // namespace

std::optional<FileLock> FileLock::try_acquire(const std::filesystem::path& file) {
  const int fd = open_lock_file(file);
  struct flock l = whole_file(F_WRLCK);
  if (::fcntl(fd, F_OFD_SETLK, &l) == 0) return FileLock(fd);
  const int error = errno;
  ::close(fd);
  if (error == EAGAIN || error == EACCES) return std::nullopt;
  throw core::IoError(file.string() + ": cannot lock: " + std::strerror(error));
}

FileLock FileLock::acquire(const std::filesystem::path& file) {
  const int fd = open_lock_file(file);
  struct flock l = whole_file(F_WRLCK);
  while (::fcntl(fd, F_OFD_SETLKW, &l) != 0) {
    if (errno == EINTR) continue;  // a signal: the caller checks for a stop after the lock
    const int error = errno;
    ::close(fd);
    throw core::IoError(file.string() + ": cannot lock: " + std::strerror(error));
  }
  return FileLock(fd);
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
    other.fd_ = -1;
  }
  return *this;
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace dilatancy::sweep
