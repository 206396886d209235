#pragma once
/// Error types shared by every dilatancy tool. Each one maps to one exit code, so scripts can
/// tell bad input from a numerical failure from an I/O failure.
#include <stdexcept>
#include <string>

namespace dilatancy::core {

/// Bad input: a file, key or value the user gave. Exit code 2. The message names the key,
/// the value and what is allowed.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A computation that cannot produce a number we stand behind (non-finite, unstable).
/// Exit code 3.
class NumericalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reading or writing a file failed (disk full, permissions, HDF5 error). Exit code 4.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The user asked the run to stop (SIGINT/SIGTERM) at a moment with nothing to keep, e.g.
/// during the preparation, which starts again next time. Exit code 130.
class Interrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum ExitCode : int { kOk = 0, kFailure = 1, kBadInput = 2, kNumerical = 3, kIo = 4, kInterrupted = 130 };

}  // namespace dilatancy::core
