#pragma once
/// `dilatancy-sim precision [SCENE.toml] --out DIR [--json] [--quick] [--set ...]`: the
/// work-precision study of SPEC §6 (dynamics/precision.hpp measures; this file analyses —
/// observed orders, ⟨δ⟩ with its error bar through the fitting library, the error bar against
/// the averaging window — and writes DIR/precision.h5, DIR/precision.md, DIR/precision.png).
#include <string>

#include "dilatancy/core/command_line.hpp"

namespace dilatancy::app {

/// Runs the command; returns the exit code (throws the core errors for core::run_tool).
int precision_command(core::CommandLine& cl, const std::string& command_line);

}  // namespace dilatancy::app
