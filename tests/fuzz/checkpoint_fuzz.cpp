// Fuzz harness: bytes as a checkpoint (HDF5, kind dilatancy.checkpoint/1) through
// io::read_checkpoint, the reader `dilatancy-sim run --resume` starts from.
// Property: an accepted checkpoint, written again and read back, is the same checkpoint
// (write_checkpoint refuses non-finite arrays: then the refusal must be a NumericalError).
#include <cstdint>

#include "dilatancy/io/checkpoint.hpp"
#include "fuzz_support.hpp"

using namespace dilatancy;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "run.h5.checkpoint");
  fuzz::expect_clean([&] {
    const io::Checkpoint c = io::read_checkpoint(file);
    const auto copy = fuzz::scratch_folder() / "copy.checkpoint";
    io::write_checkpoint(copy, c);
    fuzz::require(io::read_checkpoint(copy) == c, "read(write(checkpoint)) == checkpoint");
  });
  return 0;
}
