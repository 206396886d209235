#include <gtest/gtest.h>

#include <filesystem>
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
