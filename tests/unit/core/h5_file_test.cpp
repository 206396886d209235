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
