#include "dilatancy/fit/collect.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <system_error>

#include "dilatancy/core/error.hpp"
#include "dilatancy/io/checkpoint.hpp"
#include "dilatancy/io/run_file.hpp"

namespace dilatancy::fit {
namespace {

namespace fs = std::filesystem;

/// The scene keys collect reads, as a run file stores them (/parameters/SECTION attributes).
struct Scene {
  double U = 1.0, gamma = 10.0, sigma1 = 1.0, g = 1.0, P = 10.0, P0 = 0.1, Lx = 8.0;
  std::int64_t N = 300, seed = 1;
  std::string law = "hooke";
};

/// A run file as dilatancy-sim writes it, with δ(t) = level + white noise of 0.05 (2000
/// samples, dt = 0.01): ⟨δ⟩ is `level` within ~0.003, known in advance. Not finished when
/// `complete` is false: then only NAME.partial exists, as for a killed run.
void make_run(const fs::path& path, Scene s, double level, bool complete = true) {
  io::RunHeader h;
  h.command_line = "synthetic";
  h.seed = s.seed;
  h.parameters = {
      {"shear", {core::FieldRef{"U", &s.U, "", {}}}},
      {"contact", {core::FieldRef{"gamma", &s.gamma, "", {}}, core::FieldRef{"law", &s.law, "", {}}}},
      {"grains", {core::FieldRef{"sigma1", &s.sigma1, "", {}}, core::FieldRef{"N", &s.N, "", {}}}},
      {"gravity", {core::FieldRef{"g", &s.g, "", {}}}},
      {"piston", {core::FieldRef{"P", &s.P, "", {}}}},
      {"prepare", {core::FieldRef{"P0", &s.P0, "", {}}}},
      {"box", {core::FieldRef{"Lx", &s.Lx, "", {}}}},
      {"run", {core::FieldRef{"seed", &s.seed, "", {}}}},
  };
  io::RunFile run = io::RunFile::create(path, h);
  const io::SeriesId delta = run.add_series("delta", "sigma1", "dilation");
  std::mt19937_64 rng(static_cast<std::uint64_t>(s.seed) * 1000 + static_cast<std::uint64_t>(s.U * 10));
  std::normal_distribution<double> noise(0.0, 0.05);
  for (std::int64_t i = 0; i < 2000; ++i) run.append(delta, i, 0.01 * double(i), level + noise(rng));
  run.set_summary("rest_height", 42.0);
  if (complete) run.finish();
  else run.flush();
}

class CollectTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // One folder per test and process: ctest runs this fixture's tests at once (-j2), and a
    // shared folder let one test's SetUp remove the files another was writing.
    dir_ = fs::temp_directory_path() / ("dilatancy_collect_test_" +
                                        std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
                                        "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "runs");
    fs::create_directories(dir_ / "prepared");
    // ⟨δ⟩(U) = 0.2, 0.6, 1.8 at U = 1, 2, 4: U_c = 2 + 2 (1 - 0.6)/1.2 = 2.667.
    const double levels[] = {0.2, 0.6, 1.8};
    const double speeds[] = {1.0, 2.0, 4.0};
    for (int i = 0; i < 3; ++i) {
      Scene s;
      s.U = speeds[i];
      make_run(dir_ / "runs" / ("u" + std::to_string(i) + ".h5"), s, levels[i]);
    }
    Scene killed;
    killed.U = 8.0;
    make_run(dir_ / "runs" / "u8.h5", killed, 3.0, /*complete=*/false);
    // What a sweep directory holds besides runs: none of it is a row.
    make_run(dir_ / "prepared" / "looks_like_a_run.h5", Scene{}, 5.0);
    io::write_checkpoint(dir_ / "runs" / "u8.h5.checkpoint", io::Checkpoint{{{"q", {1.0}}}, {}, {}});
    std::ofstream(dir_ / "manifest.toml") << "[[point]]\nU = 1\n";
    std::ofstream(dir_ / "runs" / "u0.log") << "log\n";
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  fs::path dir_;
};

TEST_F(CollectTest, CollectsCompleteRunsReducesThemOnceAndReportsTheRest) {
  const CollectResult r = collect(dir_, UcOptions{}, "dilatancy-fit collect test");
  ASSERT_EQ(r.table.points.size(), 3u);
  EXPECT_EQ(r.reduced, 3);
  EXPECT_EQ(r.stored, 0);
  ASSERT_EQ(r.skipped.size(), 1u);
  EXPECT_EQ(r.skipped[0].file, "runs/u8.h5.partial");
  EXPECT_NE(r.skipped[0].reason.find("incomplete"), std::string::npos) << r.skipped[0].reason;
  EXPECT_NE(r.skipped[0].reason.find("u8.h5.checkpoint is there to resume from"), std::string::npos)
      << r.skipped[0].reason;
  EXPECT_EQ(r.ignored, 3);  // the checkpoint, the manifest, the log
  const double levels[] = {0.2, 0.6, 1.8};
  for (std::size_t i = 0; i < 3; ++i) {
    const CollectedPoint& p = r.table.points[i];
    EXPECT_EQ(p.file, "runs/u" + std::to_string(i) + ".h5");
    EXPECT_EQ(p.law, "hooke");
    EXPECT_EQ(p.gamma, 10.0);
    EXPECT_EQ(p.N, 300);
    EXPECT_EQ(p.P, 10.0);
    EXPECT_EQ(p.P0, 0.1);
    EXPECT_EQ(p.Lx, 8.0);
    EXPECT_EQ(p.rest_height, 42.0);
    EXPECT_EQ(p.x, 0.1);
    // White noise of 0.05 over ~2000 samples: the error of the mean is ~0.0011; 5 of those.
    EXPECT_NEAR(p.mean_delta, levels[i], 0.006);
    EXPECT_GT(p.mean_delta_error, 0.0005);
    EXPECT_LT(p.mean_delta_error, 0.003);
    EXPECT_TRUE(std::isnan(p.phi));  // no profiles in these runs
  }
  ASSERT_EQ(r.table.uc.size(), 1u);
  const UcEstimate& e = r.table.uc[0];
  ASSERT_TRUE(e.estimated) << e.warning;
  EXPECT_TRUE(e.bracketed);
  // ⟨δ⟩ within ~0.003 of the levels moves U_c by ~(2/1.2) 0.003 = 0.005.
  EXPECT_NEAR(e.U_c, 2.0 + 2.0 * 0.4 / 1.2, 0.02);
  EXPECT_GT(e.U_c_error, 0.0);
  EXPECT_LT(e.U_c_error, 0.01);
  EXPECT_EQ(r.table.created_by, "dilatancy-fit collect test");
  EXPECT_FALSE(r.table.tool_version.empty());

  // A second collect reads the stored /reduction: nothing recomputed, the files untouched.
  const auto stamp = fs::last_write_time(dir_ / "runs" / "u1.h5");
  const CollectResult again = collect(dir_, UcOptions{}, "dilatancy-fit collect test");
  EXPECT_EQ(again.reduced, 0);
  EXPECT_EQ(again.stored, 3);
  EXPECT_EQ(fs::last_write_time(dir_ / "runs" / "u1.h5"), stamp);
  ASSERT_EQ(again.table.points.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(again.table.points[i].mean_delta, r.table.points[i].mean_delta);
    EXPECT_EQ(again.table.points[i].F, r.table.points[i].F);
  }
}

TEST_F(CollectTest, DuplicatePointsAndMixedScenesAreWarnedAbout) {
  Scene twin;
  twin.U = 2.0;
  twin.N = 200;  // the same (law, γ', U, seed) as runs/u1.h5, another scene
  make_run(dir_ / "runs" / "u1_again.h5", twin, 0.6);
  const CollectResult r = collect(dir_, UcOptions{}, "test");
  ASSERT_EQ(r.table.points.size(), 4u);
  std::string all;
  for (const auto& w : r.warnings) all += w + "\n";
  EXPECT_NE(all.find("two runs of the same point"), std::string::npos) << all;
  EXPECT_NE(all.find("differ in N"), std::string::npos) << all;
}

TEST(Collect, RefusesAMissingDirectory) {
  EXPECT_THROW((void)collect(fs::temp_directory_path() / "dilatancy_no_such_sweep", UcOptions{}, ""),
               core::ConfigError);
}

}  // namespace
}  // namespace dilatancy::fit
