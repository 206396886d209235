#pragma once
/// `dilatancy-fit collect DIR ...` (docs/reduction.md §7-8), kept beside dilatancy_fit.cpp so
/// that each command of the tool lives in its own file.
#include <string>

#include "dilatancy/core/command_line.hpp"

namespace dilatancy::fit_app {

/// Runs the command on the arguments after `collect`; returns the exit code.
int run_collect(core::CommandLine& arguments, const std::string& command_line);

}  // namespace dilatancy::fit_app
