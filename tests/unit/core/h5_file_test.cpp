#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <iterator>
#include <fstream>

#include "dilatancy/core/error.hpp"
#include "dilatancy/io/atomic_output.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::io {
namespace {

const std::filesystem::path kDir = std::filesystem::temp_directory_path();

TEST(H5File, DatasetsAndAttributesRoundTrip) {
  const auto path = kDir / "dilatancy_h5_roundtrip.h5";
  {
    H5File f = H5File::create(path);
    {
      const H5Group root = f.root();
      write_provenance(root, "test", "dilatancy.test/1", "test --x");
      const H5Group g = root.create_group("data");
      const std::vector<double> v{1.0, 2.5, -3.0, 4.0, 5.0, 6.0};
      g.write("v", v, {"sigma1", "six numbers"}, {2, 3});
      g.attribute("answer", 42.0);
    }
    f.close();
  }
  const H5File f = H5File::open_read(path);
  const H5Group root = f.root();
  EXPECT_EQ(root.read_string_attribute("schema"), "dilatancy.test/1");
  const H5Group g = root.open_group("data");
  EXPECT_EQ(g.read_doubles("v"), (std::vector<double>{1.0, 2.5, -3.0, 4.0, 5.0, 6.0}));
  EXPECT_EQ(g.dims("v"), (std::vector<std::uint64_t>{2, 3}));
  EXPECT_EQ(g.read_double_attribute("answer"), 42.0);
  EXPECT_THROW((void)g.read_doubles("missing"), core::ConfigError);
}

// A scene with 1000 explicit grains has a /parameters text of about 100 KB: past the 64 KiB
// of a compact attribute, which the 1.8 file format moves to dense storage.
TEST(H5File, AttributesPast64KiBRoundTrip) {
  const auto path = kDir / "dilatancy_h5_large_attribute.h5";
  std::string text;
  for (int i = 0; text.size() < 100000; ++i) text += "x = " + std::to_string(i) + ".123456789\n";
  {
    H5File f = H5File::create(path);
    f.root().create_group("parameters").attribute("toml", std::string_view(text));
    f.close();
  }
  const H5File f = H5File::open_read(path);
  EXPECT_EQ(f.root().open_group("parameters").read_string_attribute("toml"), text);
}

// An input file whose dataset or attribute has the wrong type is bad input (ConfigError, exit
// 2) naming the object's full path and what it holds, not an I/O failure (exit 4).
TEST(H5File, WrongTypesAreBadInputNamingThePath) {
  const auto path = kDir / "dilatancy_h5_wrong_types.h5";
  {
    H5File f = H5File::create(path);
    const H5Group g = f.root().create_group("points");
    const std::vector<std::string> words{"fast", "slow"};
    g.write_strings("U", words, {"sigma1/time", "speeds, wrongly as text"});
    g.attribute("gamma", std::string_view("ten"));
    f.close();
  }
  const H5File f = H5File::open_read(path);
  const H5Group g = f.root().open_group("points");
  auto message = [](auto&& read) {
    try {
      read();
    } catch (const core::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no ConfigError");
  };
  const auto has = [](const std::string& text, std::string_view part) {
    return text.find(part) != std::string::npos;
  };
  EXPECT_TRUE(has(message([&] { (void)g.read_doubles("U"); }),
                  "dataset '/points/U' holds strings: expected numbers"));
  EXPECT_TRUE(has(message([&] { (void)g.read_double_attribute("gamma"); }),
                  "attribute '/points/gamma' holds strings: expected a number"));
  EXPECT_TRUE(has(message([&] { (void)g.read_string_attribute("nope"); }),
                  "missing attribute '/points/nope'"));
  EXPECT_TRUE(has(message([&] { (void)f.root().open_group("uc"); }), "missing group '/uc'"));
}

// A damaged length of a variable-length string is refused before HDF5 allocates it: HDF5
// clears a buffer of the claimed length first (a 46 kB file took 1.9 GB, tests/fuzz).
TEST(H5File, StringLengthsBeyondTheFileAreRefusedBeforeTheRead) {
  const auto path = kDir / "dilatancy_h5_string_lengths.h5";
  {
    H5File f = H5File::create(path);
    const std::vector<std::string> words{std::string(37, 'a'), std::string(53, 'b')};
    f.root().write_strings("law", words, {"", "two strings of distinctive lengths"});
    f.close();
  }
  std::vector<char> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  // On disk each element is a 4-byte little-endian length and a 12-byte heap id.
  const auto le32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (int b = 3; b >= 0; --b) v = v << 8 | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(b)]);
    return v;
  };
  std::size_t at = 0;
  while (at + 20 <= bytes.size() && !(le32(at) == 37 && le32(at + 16) == 53)) ++at;
  ASSERT_LE(at + 20, bytes.size()) << "the two length fields were not found";
  {
    const H5File f = H5File::open_read(path);
    EXPECT_EQ(f.root().read_strings("law")[1], std::string(53, 'b'));
  }
  bytes[at + 3] = 0x7f;  // 37 -> 0x7f000025 characters, 2.1 GB
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  const H5File f = H5File::open_read(path);
  try {
    (void)f.root().read_strings("law");
    ADD_FAILURE() << "a string longer than the file was read";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("dataset '/law' claims strings of 2130706522 bytes in all"), std::string::npos)
        << e.what();
  }
}

TEST(H5File, RefusesMissingAndNonHdf5Files) {
  EXPECT_THROW((void)H5File::open_read(kDir / "dilatancy_no_such.h5"), core::ConfigError);
  const auto text = kDir / "dilatancy_not_hdf5.h5";
  std::ofstream(text) << "plain text";
  EXPECT_THROW((void)H5File::open_read(text), core::ConfigError);
}

TEST(AtomicOutput, NothingUnderTheFinalNameUnlessCommitted) {
  const auto final_path = kDir / "dilatancy_atomic.h5";
  std::ofstream(final_path) << "stale output of an earlier run";
  {
    AtomicOutput out(final_path);
    EXPECT_FALSE(std::filesystem::exists(final_path));  // the stale file is gone at once
    std::ofstream(out.temporary()) << "half written";
  }  // destroyed without commit: as if the writer threw
  EXPECT_FALSE(std::filesystem::exists(final_path));
  EXPECT_FALSE(std::filesystem::exists(final_path.string() + ".partial"));
  {
    AtomicOutput out(final_path);
    std::ofstream(out.temporary()) << "complete";
    out.commit();
  }
  EXPECT_TRUE(std::filesystem::exists(final_path));
  EXPECT_THROW(AtomicOutput(kDir / "no_such_folder" / "x.h5"), core::IoError);
}

}  // namespace
}  // namespace dilatancy::io
