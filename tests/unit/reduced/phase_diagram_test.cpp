// The phase diagram: same bits as the library and the single-point command, no NaN anywhere
// on the extreme grid, and bad input refused.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/io/h5_file.hpp"
#include "dilatancy/reduced/phase_diagram.hpp"

namespace dilatancy::reduced {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::string run(const std::string& command) {
  std::string out;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  char buf[4096];
  while (pipe && std::fgets(buf, sizeof buf, pipe.get()) != nullptr) out += buf;
  return out;
}

double json_number(const std::string& json, const std::string& key) {
  const std::string needle = "\"" + key + "\":";
  const auto at = json.find(needle);
  if (at == std::string::npos) return std::nan("");
  double v = std::nan("");
  const char* begin = json.data() + at + needle.size();
  std::from_chars(begin, json.data() + json.size(), v);
  return v;
}

TEST(PhaseDiagram, LibraryHdf5AndPointCommandAgreeBitForBit) {
  const ModelParameters params;
  const GridConfig grid;
  const PhaseDiagram pd = compute_phase_diagram(params, grid);
  const auto file = std::filesystem::temp_directory_path() / "dilatancy_phase_bits.h5";
  write_phase_diagram(file, pd, params, grid, {"test"});
  const io::H5File h5 = io::H5File::open_read(file);
  const io::H5Group root = h5.root();
  const auto U = root.open_group("grid").read_doubles("U");
  const auto gamma = root.open_group("grid").read_doubles("gamma");
  const auto delta_plus = root.open_group("phase").read_doubles("delta_plus");
  const auto slope_U = root.open_group("phase").read_doubles("dlndelta_dlnU");
  const auto U_c = root.open_group("per_gamma").read_doubles("U_c");
  ASSERT_EQ(delta_plus.size(), U.size() * gamma.size());

  // Points on both sides of U_c, at the corners and in the middle.
  int dilated_points = 0;
  for (const auto& [j, i] : {std::pair<std::size_t, std::size_t>{0, 0}, {0, 199}, {199, 0},
                             {199, 199}, {100, 150}, {60, 120}, {150, 30}, {20, 180}}) {
    const GammaState g = evaluate_gamma(params, gamma[j]);
    const PointState p = evaluate_point(g, U[i]);
    const std::size_t k = j * U.size() + i;
    EXPECT_TRUE(same_bits(p.delta_plus, delta_plus[k]));
    EXPECT_TRUE(same_bits(p.dlndelta_dlnU.value_or(0.0), slope_U[k]));
    EXPECT_TRUE(same_bits(g.U_c, U_c[j]));
    EXPECT_TRUE(same_bits(pd.delta_plus[k], delta_plus[k]));
    dilated_points += p.delta_plus > 0;

    const std::string json = run(std::string(DILATANCY_MODEL_TOOL) + " point --json --U " +
                                 core::format_double(U[i]) + " --gamma " +
                                 core::format_double(gamma[j]));
    EXPECT_TRUE(same_bits(json_number(json, "delta_plus"), delta_plus[k])) << json;
    EXPECT_TRUE(same_bits(json_number(json, "U_c"), U_c[j])) << json;
    if (p.dlndelta_dlnU) {
      EXPECT_TRUE(same_bits(json_number(json, "dlndelta_dlnU"), slope_U[k])) << json;
    }
  }
  EXPECT_GE(dilated_points, 3);
  EXPECT_LE(dilated_points, 6);
}

TEST(PhaseDiagram, NoNonFiniteValueOverTheWholeExtremeRange) {
  // U and γ over 1e-3 … 1e4 (the range), the paper's F and its sign-flipped variant.
  for (const double c2 : {1.942, -1.942}) {
    ModelParameters params;
    params.F.c2 = c2;
    GridConfig grid{1e-3, 1e4, 301, 1e-3, 1e4, 301};
    const PhaseDiagram pd = compute_phase_diagram(params, grid);
    for (const auto* field : {&pd.delta_plus, &pd.delta_minus, &pd.asymptote, &pd.dlndelta_dlnU,
                              &pd.dlndelta_dlngamma})
      for (const double v : *field) ASSERT_TRUE(std::isfinite(v));
    for (std::size_t k = 0; k < pd.delta_plus.size(); ++k) {
      EXPECT_EQ(pd.dilated[k] == 1, pd.delta_plus[k] > 0);
      if (pd.dilated[k]) {
        EXPECT_LT(pd.delta_minus[k], pd.delta_plus[k]);
      }
    }
  }
}

TEST(PhaseDiagram, EmptyOrInvertedGridIsRefused) {
  const ModelParameters params;
  GridConfig inverted;
  inverted.U_min = 10;
  inverted.U_max = 1;
  EXPECT_THROW((void)compute_phase_diagram(params, inverted), core::ConfigError);
  GridConfig flat;
  flat.gamma_min = flat.gamma_max = 5;
  EXPECT_THROW((void)compute_phase_diagram(params, flat), core::ConfigError);
}

TEST(PhaseDiagram, GridEndpointsAreExact) {
  const auto v = log_spaced(0.1, 100.0, 200);
  EXPECT_EQ(v.front(), 0.1);
  EXPECT_EQ(v.back(), 100.0);
  for (std::size_t i = 1; i < v.size(); ++i) EXPECT_GT(v[i], v[i - 1]);
}

}  // namespace
}  // namespace dilatancy::reduced
