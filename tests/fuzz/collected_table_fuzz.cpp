// Fuzz harness: bytes as a collected table (HDF5, schema dilatancy.collected/1) through
// fit::read_collected_table, the one reader of `dilatancy-fit fit` and the U_c estimates.
#include <cstdint>

#include "dilatancy/fit/collected_table.hpp"
#include "fuzz_support.hpp"

using namespace dilatancy;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "collected.h5");
  fuzz::expect_clean([&] { (void)fit::read_collected_table(file); });
  return 0;
}
