#include "dilatancy/core/tool_main.hpp"

#include <iostream>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"

namespace dilatancy::core {

int run_tool(int argc, const char* const* argv, const ToolInfo& tool,
             const std::function<int(const std::string&, CommandLine&)>& body) {
  const std::string command = argc > 1 ? argv[1] : "--help";
  if (command == "--help" || command == "-h" || command == "help") {
    std::cout << tool.usage;
    return kOk;
  }
  if (command == "--version") {
    std::cout << tool.name << " " << build_info::version << " (" << build_info::git_hash << ")\n";
    return kOk;
  }
  auto fail = [&](std::string_view what, int code) {
    std::cerr << tool.name << ": " << what << "\n";
    return code;
  };
  try {
    bool known = false;
    std::string list;
    for (const auto c : tool.commands) {
      known |= c == command;
      list.append(list.empty() ? "" : " ").append(c);
    }
    if (!known) {
      const std::string near = nearest_key(command, tool.commands);
      std::string message = "unknown command '" + command + "'";
      if (!near.empty()) message.append("; did you mean ").append(near).append("?");
      throw ConfigError(message.append(" (commands: ").append(list).append(")"));
    }
    CommandLine arguments(argc, argv, 2);
    if (arguments.take_switch("--help")) {
      std::cout << tool.usage;
      return kOk;
    }
    return body(command, arguments);
  } catch (const ConfigError& e) {
    return fail(e.what(), kBadInput);
  } catch (const NumericalError& e) {
    return fail(e.what(), kNumerical);
  } catch (const IoError& e) {
    return fail(e.what(), kIo);
  } catch (const Interrupted& e) {
    return fail(e.what(), kInterrupted);
  } catch (const std::exception& e) {
    return fail(std::string("internal error: ") + e.what(), kFailure);
  }
}

}  // namespace dilatancy::core
