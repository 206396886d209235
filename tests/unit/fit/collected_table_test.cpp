#include "dilatancy/fit/collected_table.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "dilatancy/core/error.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::fit {
namespace {

namespace fs = std::filesystem;
const fs::path kDir = fs::temp_directory_path();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A table whose numbers and strings are hard to round-trip: -0.0, a subnormal, 1/3, NaN,
/// the int64 extremes, an empty string, a comma, a quote, a line break and non-ASCII text.
CollectedTable awkward_table() {
  CollectedTable t;
  t.tool_version = "0.1.0 (abc123)";
  t.created_by = "dilatancy-fit collect 'my sweep' --json";
  t.sweep_dir = "/data/sweeps/γ=10, run \"A\"";
  CollectedPoint a;
  a.U = 14.0;
  a.gamma = 1.0 / 3.0;
  a.law = "hooke";
  a.seed = std::numeric_limits<std::int64_t>::max();
  a.mean_delta = -0.0;
  a.mean_delta_error = std::numeric_limits<double>::denorm_min();
  a.n_effective = 123.456;
  a.f_mean = 0.1 + 0.2;
  a.f_mean_error = 1e-300;
  a.F = 2.0 / 7.0;
  a.x = 0.1;
  a.phi = kNaN;
  a.rest_height = 94.123456789012345;
  a.P = 10.0;
  a.file = "runs/U=14,gamma=0.333.h5";
  a.P0 = 0.1;
  a.N = 4000;
  a.Lx = 60.0;
  a.layer_thickness = kNaN;
  a.warning_count = 3;
  a.reduction_options = "transient= rel_error=0.05";
  CollectedPoint b = a;
  b.law = "hertz";
  b.seed = std::numeric_limits<std::int64_t>::min();
  b.mean_delta = 1e308;
  b.file = "runs/\"quoted\"\nname é.h5";
  b.reduction_options = "";
  CollectedPoint c = a;
  c.file = "";
  c.U = 0.0;
  t.points = {a, b, c};
  UcEstimate e;
  e.gamma = 1.0 / 3.0;
  e.law = "hooke";
  e.U_c = 3.14159;
  e.U_c_error = 0.2;
  e.method = "linear interpolation in (U, <delta>)";
  e.bracketed = true;
  e.estimated = true;
  e.points = 4;
  e.warning = "";
  UcEstimate f;
  f.law = "hertz";
  f.U_c = f.U_c_error = kNaN;
  f.method = "none";
  f.warning = "1 distinct U: at least 2 are needed for U_c";
  t.uc = {e, f};
  return t;
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

void expect_same(const CollectedPoint& a, const CollectedPoint& b) {
  for (auto member : {&CollectedPoint::U, &CollectedPoint::gamma, &CollectedPoint::mean_delta,
                      &CollectedPoint::mean_delta_error, &CollectedPoint::n_effective,
                      &CollectedPoint::f_mean, &CollectedPoint::f_mean_error, &CollectedPoint::F,
                      &CollectedPoint::x, &CollectedPoint::phi, &CollectedPoint::rest_height,
                      &CollectedPoint::sigma, &CollectedPoint::g, &CollectedPoint::P,
                      &CollectedPoint::P0, &CollectedPoint::Lx, &CollectedPoint::f_peak,
                      &CollectedPoint::f_max, &CollectedPoint::layer_thickness,
                      &CollectedPoint::transient_end, &CollectedPoint::steady_duration})
    EXPECT_TRUE(same_bits(a.*member, b.*member)) << a.*member << " vs " << b.*member;
  EXPECT_EQ(a.law, b.law);
  EXPECT_EQ(a.file, b.file);
  EXPECT_EQ(a.reduction_options, b.reduction_options);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.N, b.N);
  EXPECT_EQ(a.warning_count, b.warning_count);
}

TEST(CollectedTable, RoundTripsBitForBitIncludingStrings) {
  const fs::path h5 = kDir / "dilatancy_collected_roundtrip.h5";
  const fs::path csv = kDir / "dilatancy_collected_roundtrip.csv";
  const CollectedTable t = awkward_table();
  write_collected_table(t, h5, csv);
  EXPECT_FALSE(fs::exists(h5.string() + ".partial"));
  const CollectedTable back = read_collected_table(h5);
  ASSERT_EQ(back.points.size(), t.points.size());
  for (std::size_t i = 0; i < t.points.size(); ++i) expect_same(t.points[i], back.points[i]);
  ASSERT_EQ(back.uc.size(), t.uc.size());
  for (std::size_t i = 0; i < t.uc.size(); ++i) {
    const UcEstimate& a = t.uc[i];
    const UcEstimate& b = back.uc[i];
    for (auto member : {&UcEstimate::gamma, &UcEstimate::U_c, &UcEstimate::U_c_error,
                        &UcEstimate::threshold, &UcEstimate::U_below, &UcEstimate::U_above,
                        &UcEstimate::delta_below, &UcEstimate::delta_above,
                        &UcEstimate::delta_below_error, &UcEstimate::delta_above_error})
      EXPECT_TRUE(same_bits(a.*member, b.*member));
    EXPECT_EQ(a.method, b.method);
    EXPECT_EQ(a.law, b.law);
    EXPECT_EQ(a.warning, b.warning);
    EXPECT_EQ(a.bracketed, b.bracketed);
    EXPECT_EQ(a.estimated, b.estimated);
    EXPECT_EQ(a.points, b.points);
  }
  EXPECT_EQ(back.tool_version, t.tool_version);
  EXPECT_EQ(back.created_by, t.created_by);
  EXPECT_EQ(back.sweep_dir, t.sweep_dir);

  // The CSV: a header row of the column names, one line per point (the quoted line break of
  // the second point's file name makes its record span two lines), NaN spelt "nan".
  std::ifstream in(csv);
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  std::string header;
  for (const auto name : collected_column_names()) header.append(header.empty() ? "" : ",").append(name);
  EXPECT_EQ(s.substr(0, s.find('\n')), header);
  EXPECT_NE(s.find("\"runs/U=14,gamma=0.333.h5\""), std::string::npos);
  EXPECT_NE(s.find("\"runs/\"\"quoted\"\"\nname é.h5\""), std::string::npos);
  EXPECT_NE(s.find(",-0,5e-324,"), std::string::npos);  // mean_delta, its error
  EXPECT_NE(s.find(",nan,"), std::string::npos);
  EXPECT_NE(s.find(",9223372036854775807,"), std::string::npos);
}

TEST(CollectedTable, EmptyTableRoundTrips) {
  const fs::path h5 = kDir / "dilatancy_collected_empty.h5";
  CollectedTable t;
  write_collected_table(t, h5, {});
  const CollectedTable back = read_collected_table(h5);
  EXPECT_TRUE(back.points.empty());
  EXPECT_TRUE(back.uc.empty());
}

TEST(CollectedTable, RefusesAFileOfAnotherKindNamingIt) {
  const fs::path h5 = kDir / "dilatancy_collected_wrong_schema.h5";
  {
    io::H5File f = io::H5File::create(h5);
    f.root().attribute("schema", std::string_view("dilatancy.run/1"));
    f.close();
  }
  try {
    (void)read_collected_table(h5);
    FAIL() << "a run file was read as a collected table";
  } catch (const core::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(h5.string()), std::string::npos) << m;
    EXPECT_NE(m.find("not a collected table (schema 'dilatancy.run/1', expected "
                     "'dilatancy.collected/1'"),
              std::string::npos)
        << m;
  }
  const fs::path text = kDir / "dilatancy_collected_not_hdf5.h5";
  std::ofstream(text) << "U,gamma\n1,2\n";
  EXPECT_THROW((void)read_collected_table(text), core::ConfigError);
}

TEST(CollectedTable, RefusesAMissingOrShortColumnNamingIt) {
  const fs::path h5 = kDir / "dilatancy_collected_damaged.h5";
  write_collected_table(awkward_table(), h5, {});
  {
    io::H5File f = io::H5File::open_read_write(h5);
    f.root().open_group("points").remove("phi");
    f.close();
  }
  try {
    (void)read_collected_table(h5);
    FAIL() << "a table without phi was read";
  } catch (const core::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(h5.string() + ": /points/phi is missing"), std::string::npos) << m;
  }
  {
    io::H5File f = io::H5File::open_read_write(h5);
    const io::H5Group points = f.root().open_group("points");
    const std::vector<double> short_column{1.0, 2.0};
    points.write("phi", std::span<const double>(short_column), {"1", "too short"});
    f.close();
  }
  try {
    (void)read_collected_table(h5);
    FAIL() << "a short column was read";
  } catch (const core::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("/points/phi has 2 rows; the other columns have 3"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace dilatancy::fit
