// The lock of a run's output (RUN.h5.lock, issue 8): the holder's process id is recorded for
// the message of the process refused, and removing the lock file while holding it never lets
// two processes hold it (a process that opened the old file locks the new one instead). The
// end-to-end checks are in tests/cli/lock_test.sh.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "dilatancy/sweep/file_lock.hpp"

namespace {

namespace fs = std::filesystem;
using dilatancy::sweep::FileLock;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::path(DILATANCY_TEST_BINARY_DIR) / "run_lock_test_work" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(RunLock, TheHoldersProcessIdIsRecordedForTheRefusedOne) {
  const fs::path file = scratch("pid") / "run.h5.lock";
  EXPECT_EQ(FileLock::recorded_holder(file), 0);  // no file yet
  std::ofstream(file) << "12345678\n";            // a stale id of a killed holder: replaced
  auto lock = FileLock::try_acquire(file);
  ASSERT_TRUE(lock.has_value());
  lock->record_holder();
  EXPECT_EQ(FileLock::recorded_holder(file), static_cast<long>(::getpid()));
  EXPECT_FALSE(FileLock::try_acquire(file).has_value());
}

TEST(RunLock, RemovingTheFileWhileHoldingItLeavesOneHolderAtATime) {
  const fs::path file = scratch("remove") / "run.h5.lock";
  auto first = FileLock::try_acquire(file);
  ASSERT_TRUE(first.has_value());
  first->remove_file();  // removed, then released
  EXPECT_FALSE(fs::exists(file));
  auto second = FileLock::try_acquire(file);  // creates and locks a new file
  ASSERT_TRUE(second.has_value());
  EXPECT_TRUE(fs::exists(file));
  EXPECT_TRUE(FileLock::is_held(file));
  EXPECT_FALSE(FileLock::try_acquire(file).has_value());
  second->remove_file();
  EXPECT_FALSE(FileLock::is_held(file));
}

}  // namespace
