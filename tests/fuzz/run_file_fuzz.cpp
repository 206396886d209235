// Fuzz harness: bytes as a run file (HDF5, schema dilatancy.run/1), through what
// `dilatancy-fit reduce RUN --allow-incomplete` does with it: open_run_for_reading (schema and
// completion checks), fit::read_run (δ(t), the piston, the profiles, γ' from /parameters) and,
// when the series is short enough to reduce in a moment, the reduction and its summary.
// Seeds: tests/fuzz/seeds/run_file (tiny real runs, see tests/fuzz/make_seeds.sh).
#include <cstdint>

#include "dilatancy/fit/reduction.hpp"
#include "dilatancy/io/run_file.hpp"
#include "fuzz_support.hpp"

using namespace dilatancy;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "run.h5");
  fuzz::expect_clean([&] {
    const io::H5File h5 = io::open_run_for_reading(file, /*allow_incomplete=*/true);
    const fit::RunData run = fit::read_run(h5);
    // The reduction is O(n log n) in the samples; a long run is valid, not a bug.
    if (run.time.size() <= 4096 && run.y.size() <= 4096) {
      const fit::ReductionOptions options;
      const fit::Reduction r = fit::reduce(run, options);
      (void)fit::summarize(run, r, options);
    }
  });
  return 0;
}
