// Fuzz harness: bytes as a fit file (HDF5, schema dilatancy.fit/1, from `dilatancy-fit fit`)
// through `dilatancy-model point --fit FIT.h5 --json --no-plot`. The reader (read_fit) lives
// in the tool's own source file, in an anonymous namespace; the harness compiles that file
// with its main() renamed, so it fuzzes exactly the code the tool runs.
// Clean: exit codes 0, 2, 3 and 4; exit 1 is run_tool's "internal error" (an unexpected
// exception), a bug.
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <sstream>

#define main dilatancy_model_main
#include "../../reduced-model/apps/dilatancy_model.cpp"
#undef main

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = dilatancy::fuzz::write_input(data, size, "fit.h5");
  std::string path = file.string();
  std::string args[] = {"dilatancy-model", "point", "--fit", path, "--json", "--no-plot"};
  char* argv[] = {args[0].data(), args[1].data(), args[2].data(), args[3].data(),
                  args[4].data(), args[5].data(), nullptr};
  // The tool prints its JSON and its one-line errors; the fuzzer only needs the exit code.
  std::ostringstream sink;
  std::streambuf* const out = std::cout.rdbuf(sink.rdbuf());
  std::streambuf* const err = std::cerr.rdbuf(sink.rdbuf());
  const int code = dilatancy_model_main(6, argv);
  std::cout.rdbuf(out);
  std::cerr.rdbuf(err);
  dilatancy::fuzz::last_outcome() =
      (code == 0 ? std::string("accepted") : "refused (exit " + std::to_string(code) + "): ") +
      (code == 0 ? "" : sink.str().substr(0, sink.str().find('\n')));
  if (code == dilatancy::core::kFailure) {
    std::fprintf(stderr, "fuzz harness: dilatancy-model exit 1: %s\n", sink.str().c_str());
    std::abort();
  }
  return 0;
}
