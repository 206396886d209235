#pragma once
/// The frame every command-line tool shares, so that all of them treat --help, --version,
/// unknown commands and errors the same way: each error type maps to one exit code (2 bad
/// input, 3 numerical, 4 I/O, 130 interrupted, 1 internal) with a one-line message.
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "dilatancy/core/command_line.hpp"

namespace dilatancy::core {

struct ToolInfo {
  std::string_view name;   // "dilatancy-sim"
  std::string_view usage;  // printed by --help
  std::vector<std::string_view> commands;
};

/// Runs body(command, arguments after the command) inside the shared frame.
int run_tool(int argc, const char* const* argv, const ToolInfo& tool,
             const std::function<int(const std::string&, CommandLine&)>& body);

}  // namespace dilatancy::core
