#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"

namespace fs = std::filesystem;

namespace {

fs::path TempDir() {
  char tmpl[] = "/tmp/vvc_core_test_XXXXXX";
  return fs::path(mkdtemp(tmpl));
}

TEST(AtomicFile, WritesAndReplacesWholeContents) {
  const fs::path dir = TempDir();
  const std::string path = (dir / "out.txt").string();
  vvc::core::WriteFileAtomically(path, "first version, longer than the second");
  EXPECT_EQ(vvc::core::ReadFile(path), "first version, longer than the second");
  vvc::core::WriteFileAtomically(path, "second");
  EXPECT_EQ(vvc::core::ReadFile(path), "second");
  // No temporary file is left behind.
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, UnwritableDirectoryIsAnIoErrorAndKeepsOldFile) {
  if (geteuid() == 0) {
    // root ignores directory permissions; use a path whose parent does not exist.
    EXPECT_THROW(vvc::core::WriteFileAtomically("/nonexistent_dir_vvc/x.txt", "data"), vvc::core::IoError);
    return;
  }
  const fs::path dir = TempDir();
  const std::string path = (dir / "out.txt").string();
  vvc::core::WriteFileAtomically(path, "old");
  chmod(dir.c_str(), 0500);
  EXPECT_THROW(vvc::core::WriteFileAtomically(path, "new"), vvc::core::IoError);
  EXPECT_EQ(vvc::core::ReadFile(path), "old");
  chmod(dir.c_str(), 0700);
  fs::remove_all(dir);
}

TEST(ReadFile, MissingFileNamesThePath) {
  try {
    vvc::core::ReadFile("/nonexistent/file.m");
    FAIL() << "expected IoError";
  } catch (const vvc::core::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/file.m"), std::string::npos);
  }
}

}  // namespace
