#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <iterator>
#include <fstream>

#include <hdf5.h>

#include "dilatancy/core/error.hpp"
#include "dilatancy/io/atomic_output.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::io {
namespace {

const std::filesystem::path kDir = std::filesystem::temp_directory_path();

/// The message of the core::ConfigError that read() throws, or "no ConfigError".
template <class Read>
std::string config_error_of(Read&& read) {
  try {
    read();
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "no ConfigError";
}

bool has(const std::string& text, std::string_view part) { return text.find(part) != std::string::npos; }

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
  EXPECT_TRUE(has(config_error_of([&] { (void)g.read_doubles("U"); }),
                  "dataset '/points/U' holds strings: expected numbers"));
  EXPECT_TRUE(has(config_error_of([&] { (void)g.read_double_attribute("gamma"); }),
                  "attribute '/points/gamma' holds strings: expected a number"));
  EXPECT_TRUE(has(config_error_of([&] { (void)g.read_string_attribute("nope"); }),
                  "missing attribute '/points/nope'"));
  EXPECT_TRUE(has(config_error_of([&] { (void)f.root().open_group("uc"); }), "missing group '/uc'"));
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

// A damaged character size of a variable-length string is refused before HDF5 allocates
// length × size bytes for it (a 25 kB table claiming 4.3e9-byte characters took 78 s and
// 21 GB, tests/fuzz). Both string readers are checked: a dataset's (our writer's) and an
// attribute's (h5py writes a str attribute as a variable-length string).
TEST(H5File, WideCharactersOfVariableLengthStringsAreRefusedBeforeTheRead) {
  const auto path = kDir / "dilatancy_h5_character_size.h5";
  {
    // HDF5's default (earliest) format, as h5py writes: version-1 object headers carry no
    // checksum, so a damaged message is read as it is (our writer's headers have checksums).
    const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    const hsize_t one = 1;
    const hid_t line = H5Screate_simple(1, &one, nullptr);
    const hid_t set = H5Dcreate2(file, "law", type, line, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const char* law = "hooke";
    ASSERT_GE(H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, &law), 0);
    const hid_t scalar = H5Screate(H5S_SCALAR);
    const hid_t attr = H5Acreate2(file, "name", type, scalar, H5P_DEFAULT, H5P_DEFAULT);
    const char* name = "hertz";
    ASSERT_GE(H5Awrite(attr, type, &name), 0);
    H5Aclose(attr);
    H5Sclose(scalar);
    H5Dclose(set);
    H5Sclose(line);
    H5Tclose(type);
    H5Fclose(file);
  }
  std::vector<char> pristine;
  {
    std::ifstream in(path, std::ios::binary);
    pristine.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  {
    const H5File f = H5File::open_read(path);
    ASSERT_EQ(f.root().read_strings("law"), std::vector<std::string>{"hooke"});
    ASSERT_EQ(f.root().read_string_attribute("name"), "hertz");
  }
  // A variable-length string type on disk: class 9 version 1 (0x19), three bytes of bit fields
  // (the second the character set), size 16; then its base type, class 0 version 1 (0x10),
  // three bytes, size 1 (4 bytes little-endian).
  const auto is_string_type = [&](std::size_t at) {
    const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(pristine[at + i]); };
    return byte(0) == 0x19 && byte(4) == 0x10 && byte(5) == 0 && byte(6) == 0 && byte(7) == 0 &&
           byte(8) == 0x10 && byte(12) == 1 && byte(13) == 0 && byte(14) == 0 && byte(15) == 0;
  };
  std::vector<std::size_t> found;
  for (std::size_t at = 0; at + 16 <= pristine.size(); ++at)
    if (is_string_type(at)) found.push_back(at);
  ASSERT_EQ(found.size(), 2u) << "expected the dataset's and the attribute's datatype messages";
  for (const std::size_t at : found) {
    std::vector<char> bytes = pristine;
    bytes[at + 14] = static_cast<char>(0xfb);  // a base size of 0xfffb0001 bytes, as the fuzzer made it
    bytes[at + 15] = static_cast<char>(0xff);
    std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    const H5File f = H5File::open_read(path);
    int refused = 0, read = 0;
    const auto attempt = [&](auto&& read_it) {
      try {
        read_it();
        ++read;
      } catch (const core::ConfigError& e) {
        EXPECT_NE(std::string(e.what()).find("of 4294639617-byte characters: expected 1-byte characters"),
                  std::string::npos) << e.what();
        ++refused;
      }
    };
    attempt([&] { (void)f.root().read_strings("law"); });
    attempt([&] { (void)f.root().read_string_attribute("name"); });
    EXPECT_EQ(refused, 1) << "one of the two types was damaged";
    EXPECT_EQ(read, 1);
  }
}

// A number type wider than any writer stores is refused before HDF5 allocates a conversion
// buffer for it: a damaged size (1.6e9 bytes a double) made a 15 kB checkpoint take 1.6 GB
// for a dataset of no elements (tests/fuzz). HDF5 lets a float type be padded to any size,
// so such files can be written whole, without damaging bytes.
TEST(H5File, NumbersWiderThanSixteenBytesAreRefusedBeforeTheRead) {
  const auto path = kDir / "dilatancy_h5_number_width.h5";
  {
    const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t huge = H5Tcopy(H5T_IEEE_F64LE);
    ASSERT_GE(H5Tset_size(huge, std::size_t{1} << 30), 0);  // 1 GiB a number, the fuzzer's kind
    const hsize_t none = 0;
    const hid_t empty = H5Screate_simple(1, &none, nullptr);
    const hid_t set = H5Dcreate2(file, "window", huge, empty, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(set, 0);
    // 32 bytes: the smallest width refused, small enough for an attribute in the header.
    const hid_t wide = H5Tcopy(H5T_IEEE_F64LE);
    ASSERT_GE(H5Tset_size(wide, 32), 0);
    const hid_t scalar = H5Screate(H5S_SCALAR);
    const hid_t attr = H5Acreate2(file, "gamma", wide, scalar, H5P_DEFAULT, H5P_DEFAULT);
    const double gamma = 10;
    ASSERT_GE(H5Awrite(attr, H5T_NATIVE_DOUBLE, &gamma), 0);
    const hid_t wide_int = H5Tcopy(H5T_STD_I64LE);
    ASSERT_GE(H5Tset_size(wide_int, 32), 0);
    const hid_t steps_attr = H5Acreate2(file, "steps", wide_int, scalar, H5P_DEFAULT, H5P_DEFAULT);
    const std::int64_t steps = 7;
    ASSERT_GE(H5Awrite(steps_attr, H5T_NATIVE_INT64, &steps), 0);
    for (const hid_t id : {steps_attr, attr}) H5Aclose(id);
    H5Dclose(set);
    H5Sclose(scalar);
    H5Sclose(empty);
    for (const hid_t id : {wide_int, wide, huge}) H5Tclose(id);
    H5Fclose(file);
  }
  const H5File f = H5File::open_read(path);
  EXPECT_TRUE(has(config_error_of([&] { (void)f.root().read_doubles("window"); }),
                  "dataset '/window' holds 1073741824-byte numbers: expected numbers of at most 16 bytes"));
  EXPECT_TRUE(has(config_error_of([&] { (void)f.root().read_double_attribute("gamma"); }),
                  "attribute '/gamma' holds 32-byte numbers: expected numbers of at most 16 bytes"));
  EXPECT_TRUE(has(config_error_of([&] { (void)f.root().read_int64_attribute("steps"); }),
                  "attribute '/steps' holds 32-byte numbers: expected numbers of at most 16 bytes"));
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
