#pragma once
/// What every fuzz harness of tests/fuzz shares: the input bytes as a file (our loaders read
/// paths, and a real file exercises exactly the code the tools run), and the rule that tells a
/// clean refusal from a bug.
///
/// Clean: the loader accepts the input, or refuses it with one of the tool's own errors
/// (core::ConfigError, NumericalError, IoError: exit codes 2, 3, 4 through core::run_tool).
/// A bug: any other exception (run_tool would print "internal error", exit 1), a crash, a
/// sanitizer report, a leak, a hang. A bug aborts, so libFuzzer keeps the input as crash-*.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <typeinfo>

#include "dilatancy/core/error.hpp"

namespace dilatancy::fuzz {

/// A folder of this process's own, on tmpfs when there is one (the write is then a memcpy):
/// several harnesses (and `-jobs`) may run at once.
inline const std::filesystem::path& scratch_folder() {
  static const std::filesystem::path folder = [] {
    std::error_code ec;
    std::filesystem::path base = std::filesystem::is_directory("/dev/shm", ec)
                                     ? std::filesystem::path("/dev/shm")
                                     : std::filesystem::temp_directory_path();
    const auto path = base / ("dilatancy-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(path);
    // A harness killed by a crash leaves its folder; the next run of the same pid reuses it.
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(scratch_folder(), ignored);
    });
    return path;
  }();
  return folder;
}

/// Writes `data` to scratch_folder()/name and returns the path.
inline std::filesystem::path write_input(const std::uint8_t* data, std::size_t size,
                                         std::string_view name) {
  const auto path = scratch_folder() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz harness: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

/// The last input's outcome, for the replay driver: "accepted" or "refused: <message>".
inline std::string& last_outcome() {
  static std::string outcome;
  return outcome;
}

/// A property of an accepted input that must hold (e.g. a round trip); aborts, naming it.
inline void require(bool ok, const char* property) {
  if (ok) return;
  std::fprintf(stderr, "fuzz harness: property violated: %s\n", property);
  std::abort();
}

/// Runs `load`; the tool's own errors are clean refusals, anything else aborts (a bug).
template <class Load>
void expect_clean(Load&& load) {
  try {
    load();
    last_outcome() = "accepted";
  } catch (const core::ConfigError& e) {
    last_outcome() = std::string("refused (ConfigError): ") + e.what();
  } catch (const core::NumericalError& e) {
    last_outcome() = std::string("refused (NumericalError): ") + e.what();
  } catch (const core::IoError& e) {
    last_outcome() = std::string("refused (IoError): ") + e.what();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz harness: unexpected %s: %s\n", typeid(e).name(), e.what());
    std::abort();
  }
}

}  // namespace dilatancy::fuzz
