#include "dilatancy/io/checkpoint.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "dilatancy/core/error.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::io {
namespace {

const std::filesystem::path kDir = std::filesystem::temp_directory_path();

/// Doubles whose bits are easy to lose: signed zero, subnormals, extremes, and many finite
/// random bit patterns (a decimal or float round trip would change some of them).
Checkpoint awkward_checkpoint() {
  Checkpoint c;
  std::vector<double> q{-0.0, 0.0, std::numeric_limits<double>::denorm_min(),
                        std::numeric_limits<double>::max(), -std::numeric_limits<double>::min(),
                        1.0 / 3.0, 0.1};
  std::mt19937_64 bits(42);
  while (q.size() < 5000) {
    const double d = std::bit_cast<double>(bits());
    if (std::isfinite(d)) q.push_back(d);
  }
  c.arrays["q"] = q;
  c.arrays["a"] = std::vector<double>(q.rbegin(), q.rend());
  c.arrays["empty"] = {};
  c.integers["step"] = 123'456'789'012;
  c.integers["min"] = std::numeric_limits<std::int64_t>::min();
  c.integers["max"] = std::numeric_limits<std::int64_t>::max();
  c.integers["run_file/observables/delta"] = 400;
  std::mt19937_64 rng(7);
  rng.discard(1000);
  std::ostringstream rng_text;
  rng_text << rng;
  c.texts["rng"] = rng_text.str();
  c.texts["binary"] = std::string("a\0b", 3);
  c.texts["long"] = std::string(100'000, 'x');  // past HDF5's 64 KiB attribute limit
  return c;
}

bool same_bits(const Checkpoint& a, const Checkpoint& b) {
  if (a.integers != b.integers || a.texts != b.texts || a.arrays.size() != b.arrays.size())
    return false;
  for (const auto& [key, values] : a.arrays) {
    const auto it = b.arrays.find(key);
    if (it == b.arrays.end() || it->second.size() != values.size()) return false;
    // memcmp must not see the null data() of an empty vector (UBSan: nonnull argument).
    if (!values.empty() &&
        std::memcmp(values.data(), it->second.data(), values.size() * sizeof(double)) != 0)
      return false;
  }
  return true;
}

TEST(Checkpoint, RoundTripsBitForBit) {
  const auto path = kDir / "dilatancy_checkpoint_roundtrip.h5";
  const Checkpoint c = awkward_checkpoint();
  write_checkpoint(path, c);
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));
  const Checkpoint back = read_checkpoint(path);
  EXPECT_TRUE(same_bits(c, back));
  EXPECT_TRUE(std::signbit(back.arrays.at("q")[0]));  // -0.0 stayed negative
  std::mt19937_64 rng;
  std::istringstream(back.texts.at("rng")) >> rng;
  std::mt19937_64 expected(7);
  expected.discard(1000);
  EXPECT_EQ(rng(), expected());  // the RNG resumes where it stopped
}

TEST(Checkpoint, InterruptedWriteLeavesThePreviousCheckpointIntact) {
  const auto path = kDir / "dilatancy_checkpoint_interrupted.h5";
  Checkpoint first;
  first.arrays["q"] = {1.0, 2.0};
  first.integers["step"] = 1000;
  write_checkpoint(path, first);
  // A kill in the middle of the next write leaves a half-written NAME.tmp behind.
  std::ofstream(path.string() + ".tmp", std::ios::binary) << "\x89HDF\r\n\x1a\n half";
  EXPECT_TRUE(same_bits(read_checkpoint(path), first));

  Checkpoint second = first;
  second.integers["step"] = 2000;
  write_checkpoint(path, second);  // the stale .tmp is simply overwritten
  EXPECT_TRUE(same_bits(read_checkpoint(path), second));
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));

  // A refused write (non-finite state) leaves the last good checkpoint too.
  Checkpoint bad = second;
  bad.arrays["v"] = {0.0, std::numeric_limits<double>::quiet_NaN()};
  try {
    write_checkpoint(path, bad);
    FAIL() << "NaN checkpointed";
  } catch (const core::NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("'v'"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(same_bits(read_checkpoint(path), second));
}

void expect_refused(const std::filesystem::path& path) {
  try {
    (void)read_checkpoint(path);
    ADD_FAILURE() << path << " accepted";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
}

TEST(Checkpoint, RefusesMissingForeignAndTruncatedFiles) {
  expect_refused(kDir / "dilatancy_checkpoint_no_such.h5");

  const auto text = kDir / "dilatancy_checkpoint_text.h5";
  std::ofstream(text) << "step = 1000";
  expect_refused(text);

  const auto foreign = kDir / "dilatancy_checkpoint_foreign.h5";
  {
    H5File f = H5File::create(foreign);
    f.root().attribute("kind", std::string_view("someone.else/1"));
    f.close();
  }
  expect_refused(foreign);
  const auto unmarked = kDir / "dilatancy_checkpoint_unmarked.h5";
  {
    H5File f = H5File::create(unmarked);
    f.close();
  }
  expect_refused(unmarked);

  const auto good = kDir / "dilatancy_checkpoint_good.h5";
  write_checkpoint(good, awkward_checkpoint());
  const auto truncated = kDir / "dilatancy_checkpoint_truncated.h5";
  std::filesystem::copy_file(good, truncated, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::resize_file(truncated, std::filesystem::file_size(good) / 2);
  expect_refused(truncated);
}

TEST(Checkpoint, RefusesKeysHdf5CannotName) {
  Checkpoint c;
  c.arrays["a/b"] = {1.0};
  EXPECT_THROW(write_checkpoint(kDir / "dilatancy_checkpoint_badkey.h5", c), core::IoError);
}

}  // namespace
}  // namespace dilatancy::io
