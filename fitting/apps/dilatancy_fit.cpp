// dilatancy-fit: data reduction and NLopt fits. Until they land it says so and exits 2
// for any command, rather than pretending to run.
#include <iostream>
#include <string_view>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/fit/fit_info.hpp"

int main(int argc, char** argv) {
  using namespace dilatancy;
  const std::string_view command = argc > 1 ? argv[1] : "--help";
  if (command == "--version") {
    std::cout << "dilatancy-fit " << core::build_info::version << " (" << core::build_info::git_hash
              << ")\n";
    return core::kOk;
  }
  if (command == "--help" || command == "-h") {
    std::cout << "usage: dilatancy-fit fit TABLE.h5 --out FIT.h5   (not available yet)\n"
              << "note: " << fit::capability_summary() << "\n";
    return core::kOk;
  }
  std::cerr << "dilatancy-fit: '" << command << "': " << fit::capability_summary() << "\n";
  return core::kBadInput;
}
