#pragma once
/// `dilatancy-fit fit TABLE.h5 ...` (docs/fitting.md), kept beside dilatancy_fit.cpp so that
/// each command of the tool lives in its own file.
#include <string>

#include "dilatancy/core/command_line.hpp"

namespace dilatancy::fit_app {

/// Runs the command on the arguments after `fit`; returns the exit code.
int run_fit(core::CommandLine& arguments, const std::string& command_line);

}  // namespace dilatancy::fit_app
