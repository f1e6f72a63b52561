// DirectoryLock: one holder at a time, across processes; released by the OS
// when the holder dies, SIGKILL included.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "vvc/core/dir_lock.h"
#include "vvc/core/error.h"

namespace vvc::core {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const std::string dir = "/tmp/vvc_dir_lock_" + std::to_string(::getpid()) + "_" + name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string ErrorOf(const std::string& dir) {
  try {
    DirectoryLock::Acquire(dir, "run directory");
  } catch (const InputError& e) {
    return e.what();
  }
  return "acquired";
}

TEST(DirectoryLock, OneHolderAtATimeAndTheMessageNamesIt) {
  const std::string dir = TempDir("one");
  EXPECT_FALSE(DirectoryLock::Holder(dir).has_value());  // no lock file yet
  {
    DirectoryLock lock = DirectoryLock::Acquire(dir, "run directory");
    ASSERT_TRUE(DirectoryLock::Holder(dir).has_value());
    EXPECT_EQ(*DirectoryLock::Holder(dir), ::getpid());
    const std::string error = ErrorOf(dir);
    EXPECT_NE(error.find("run directory " + dir), std::string::npos) << error;
    EXPECT_NE(error.find("process " + std::to_string(::getpid())), std::string::npos) << error;
    DirectoryLock moved = std::move(lock);  // the lock moves with the object
    EXPECT_TRUE(DirectoryLock::Holder(dir).has_value());
  }
  EXPECT_FALSE(DirectoryLock::Holder(dir).has_value());
  EXPECT_EQ(ErrorOf(dir), "acquired");
  fs::remove_all(dir);
}

TEST(DirectoryLock, AnotherProcessIsRefusedAndAKilledHolderReleasesIt) {
  const std::string dir = TempDir("fork");
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    DirectoryLock lock = DirectoryLock::Acquire(dir);
    (void)!::write(ready[1], "x", 1);
    ::pause();  // until SIGKILL
    ::_exit(0);
  }
  char byte;
  ASSERT_EQ(::read(ready[0], &byte, 1), 1);
  ASSERT_TRUE(DirectoryLock::Holder(dir).has_value());
  EXPECT_EQ(*DirectoryLock::Holder(dir), child);
  EXPECT_NE(ErrorOf(dir).find("in use by process " + std::to_string(child)), std::string::npos);
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  EXPECT_FALSE(DirectoryLock::Holder(dir).has_value());
  EXPECT_EQ(ErrorOf(dir), "acquired");
  ::close(ready[0]);
  ::close(ready[1]);
  fs::remove_all(dir);
}

TEST(DirectoryLock, MissingDirectoryIsAnIoError) {
  EXPECT_THROW(DirectoryLock::Acquire("/tmp/vvc_dir_lock_no_such_dir/x"), IoError);
}

}  // namespace
}  // namespace vvc::core
