#include "dilatancy/io/plot.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <cstdlib>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"

extern char** environ;

namespace dilatancy::io {

std::filesystem::path plot_script_dir() {
  if (const char* env = std::getenv("DILATANCY_SOURCE_DIR"); env != nullptr && *env != '\0')
    return env;
  return std::filesystem::path(core::build_info::source_dir);
}

void run_plot_script(const std::string& script, const std::vector<std::string>& args) {
  const std::filesystem::path path = plot_script_dir() / script;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw core::IoError("plot script " + path.string() + " not found (set DILATANCY_SOURCE_DIR to the source tree)");
  std::vector<std::string> argv_text{std::string(core::build_info::python), path.string()};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0)
    throw core::IoError("cannot start " + argv_text[0] + " for " + script +
                        " (run scripts/setup)");
  int status = 0;
  if (waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw core::IoError("plot script " + script + " failed (exit status " +
                        std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                        "); the HDF5 output is complete, the picture is not");
}

}  // namespace dilatancy::io
