// The pieces of a sweep that need no simulation (issue 6, docs/sweeps.md): the grid's points
// and their order, the preparation groups, the locks and the recorded states. The sweep run
// itself (pool, kills, resume, MPI, Slurm) is tested end to end in tests/cli/sweep_cli_test.sh.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/sweep/file_lock.hpp"
#include "dilatancy/sweep/sweep_plan.hpp"
#include "dilatancy/sweep/sweep_store.hpp"

namespace {

using namespace dilatancy;
namespace fs = std::filesystem;

/// A fresh folder per test under the build tree.
fs::path scratch(const std::string& name) {
  const fs::path dir = fs::path(DILATANCY_TEST_BINARY_DIR) / "sweep_test_work" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

fs::path write(const fs::path& file, const std::string& text) {
  std::ofstream(file) << text;
  return file;
}

constexpr const char* kGrid = R"([sweep]
U = [14, 4]
gamma = [10, 30]
law = "hooke, hertz"
seed = [2]
[grains]
N = 60
[box]
Lx = 6.0
)";

TEST(SweepPlan, PointsRunLawSeedGammaUWithUFastest) {
  const auto plan = sweep::load_sweep_plan(write(scratch("order") / "s.toml", kGrid));
  ASSERT_EQ(plan.points.size(), 8u);
  const char* expected[] = {"U14_g10_hooke_s2", "U4_g10_hooke_s2", "U14_g30_hooke_s2", "U4_g30_hooke_s2",
                            "U14_g10_hertz_s2", "U4_g10_hertz_s2", "U14_g30_hertz_s2", "U4_g30_hertz_s2"};
  for (std::size_t k = 0; k < plan.points.size(); ++k) {
    EXPECT_EQ(plan.points[k].row, k);
    EXPECT_EQ(plan.points[k].name, expected[k]);
  }
  const auto& p = plan.points[5];
  EXPECT_EQ(p.overrides, (std::vector<std::string>{"contact.law=hertz", "run.seed=2", "contact.gamma=10",
                                                   "shear.U=4"}));
  EXPECT_EQ(plan.scene.grains.N, 60);  // the sweep file's own tables are the shared scene
}

TEST(SweepPlan, OnePreparedPackingPerGammaLawSeedSharedByEveryU) {
  const auto plan = sweep::load_sweep_plan(write(scratch("groups") / "s.toml", kGrid));
  // U is not part of the preparation: the two U of a block share one packing …
  for (std::size_t k = 0; k < plan.points.size(); k += 2) {
    EXPECT_FALSE(plan.points[k].prepared_name.empty());
    EXPECT_EQ(plan.points[k].prepared_name, plan.points[k + 1].prepared_name);
  }
  // … and γ′ and the law are: four blocks, four packings.
  std::set<std::string> packings;
  for (const auto& p : plan.points) packings.insert(p.prepared_name);
  EXPECT_EQ(packings.size(), 4u);
}

TEST(SweepPlan, AxesLeftOutTakeTheScenesValueAndAreNotOverridden) {
  const fs::path dir = scratch("defaults");
  write(dir / "base.toml", "[shear]\nU = 7.5\n[contact]\nrestitution = 0.5\n[grains]\nN = 60\n[box]\nLx = 6.0\n");
  const auto plan = sweep::load_sweep_plan(write(dir / "s.toml", "[sweep]\nscene = \"base.toml\"\nseed = [1, 3]\n"));
  ASSERT_EQ(plan.points.size(), 2u);
  EXPECT_EQ(plan.points[0].U, 7.5);
  EXPECT_EQ(plan.points[1].overrides, (std::vector<std::string>{"contact.law=hooke", "run.seed=3"}));
  EXPECT_GT(plan.points[0].gamma, 0.0);  // γ′ resolved from the restitution
}

TEST(SweepPlan, BadFilesNameTheKeyTheValueAndWhatIsAllowed) {
  const fs::path dir = scratch("bad");
  auto message = [&](const std::string& text) -> std::string {
    try {
      static_cast<void>(sweep::load_sweep_plan(write(dir / "s.toml", text)));
    } catch (const core::ConfigError& e) {
      return e.what();
    }
    return "(accepted)";
  };
  EXPECT_NE(message("[sweep]\nUU = [1]\n").find("unknown key sweep.UU; did you mean sweep.U?"), std::string::npos);
  EXPECT_NE(message("[sweep]\ngamma = [1, 1]\n").find("1 appears twice"), std::string::npos);
  EXPECT_NE(message("[sweep]\nseed = [-1]\n").find("expected an integer in [0, 2^53]"), std::string::npos);
  EXPECT_NE(message("[sweep]\nlaw = \"hertz, hertzz\"\n").find("did you mean \"hertz\"?"), std::string::npos);
  EXPECT_NE(message("[sweep]\nU = [1]\n[shear]\nV = 3\n").find("unknown key shear.V"), std::string::npos);
}

TEST(FileLock, OneHolderAtATimeAndFreedWhenClosed) {
  const fs::path file = scratch("lock") / "a.lock";
  EXPECT_FALSE(sweep::FileLock::is_held(file));
  {
    auto first = sweep::FileLock::try_acquire(file);
    ASSERT_TRUE(first.has_value());
    EXPECT_TRUE(sweep::FileLock::is_held(file));
    EXPECT_FALSE(sweep::FileLock::try_acquire(file).has_value());  // another open file: refused
  }
  EXPECT_FALSE(sweep::FileLock::is_held(file));
  EXPECT_TRUE(sweep::FileLock::try_acquire(file).has_value());
}

TEST(FileLock, AChildWithADuplicateKeepsItAfterTheParentLetsGo) {
  const fs::path file = scratch("inherit") / "a.lock";
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  pid_t child = -1;
  {
    auto lock = sweep::FileLock::try_acquire(file);
    ASSERT_TRUE(lock.has_value());
    child = ::fork();
    if (child == 0) {  // holds the duplicate until the parent closes the pipe
      char c;
      ::close(ready[1]);
      static_cast<void>(::read(ready[0], &c, 1));
      ::_exit(0);
    }
  }  // the parent's descriptor is closed here
  EXPECT_TRUE(sweep::FileLock::is_held(file));
  ::close(ready[1]);
  ::close(ready[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  EXPECT_FALSE(sweep::FileLock::is_held(file));  // the kernel frees it with its last holder
}

TEST(SweepStore, RecordedStatesAreReconciledWithTheFilesAndTheLock) {
  const fs::path dir = scratch("store");
  const auto plan = sweep::load_sweep_plan(write(dir / "s.toml", kGrid));
  const sweep::SweepStore store(dir / "sweep");
  store.initialize(plan);
  const auto& p = plan.points[1];
  EXPECT_EQ(store.read(p).state, sweep::PointState::pending);

  sweep::PointRecord r;
  r.state = sweep::PointState::running;
  r.attempts = 1;
  r.host = "here";
  r.pid = 42;
  r.reason = "two\nlines";
  {
    auto lock = store.claim(p);
    ASSERT_TRUE(lock.has_value());
    store.write(p, r);
    EXPECT_EQ(store.read(p).state, sweep::PointState::running);
    EXPECT_FALSE(store.claim(p).has_value());
  }
  // Its holder is gone without recording an end: interrupted, to be resumed.
  const auto dead = store.read(p);
  EXPECT_EQ(dead.state, sweep::PointState::interrupted);
  EXPECT_EQ(dead.attempts, 1);
  // A complete run file is done, whatever was recorded.
  write(store.run_file(p), "");
  EXPECT_EQ(store.read(p).state, sweep::PointState::done);

  store.write_manifest(plan);
  std::ifstream manifest(store.manifest_file());
  std::string header, row0, row1;
  std::getline(manifest, header);
  std::getline(manifest, row0);
  std::getline(manifest, row1);
  EXPECT_EQ(header.rfind("row\tname\tU\tgamma\tlaw\tseed\tstate\t", 0), 0u);
  EXPECT_EQ(row1.rfind("1\tU4_g10_hooke_s2\t4\t10\thooke\t2\tdone\t1\t", 0), 0u) << row1;

  // The same folder with another grid is refused.
  const auto other = sweep::load_sweep_plan(write(dir / "t.toml", "[sweep]\nU = [1]\n[grains]\nN = 60\n[box]\nLx = 6.0\n"));
  EXPECT_THROW(store.initialize(other), core::ConfigError);
}

}  // namespace
