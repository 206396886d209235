#pragma once
/// Pictures are drawn by small matplotlib scripts (reduced-model/plots, ...) run under the
/// Debian Python that has matplotlib and h5py. The tools call them on their own HDF5 output;
/// users can run the same scripts by hand on any file.
#include <filesystem>
#include <string>
#include <vector>

namespace dilatancy::io {

/// The folder the plotting scripts' paths are relative to ("reduced-model/plots/phase.py"):
/// $DILATANCY_SOURCE_DIR if set, else the source tree this binary was built from.
std::filesystem::path plot_script_dir();

/// Runs `python3 SCRIPT ARGS...`; the PNG is written to OUT.partial and renamed by the script.
/// Throws IoError with the script's exit status when it fails.
void run_plot_script(const std::string& script, const std::vector<std::string>& args);

}  // namespace dilatancy::io
