#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>

#include "vvc/core/append_file.h"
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

// Runs `write` with the process's file-size limit at `limit_bytes` (the
// kernel then fails a write that would pass it, as on a full disk). Meant for
// a death-test child: prints the IoError's message and exits 0, or exits 1 if
// nothing was thrown.
[[noreturn]] void WriteUnderSizeLimit(rlim_t limit_bytes, const std::function<void()>& write) {
  std::signal(SIGXFSZ, SIG_IGN);  // the write returns EFBIG instead of killing us
  const rlimit limit{limit_bytes, limit_bytes};
  if (setrlimit(RLIMIT_FSIZE, &limit) != 0) std::_Exit(2);
  try {
    write();
  } catch (const vvc::core::IoError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    std::_Exit(0);
  }
  std::_Exit(1);
}

TEST(AtomicFile, FullDiskKeepsTheOldFileAndLeavesNoTemporary) {
  const fs::path dir = TempDir();
  const std::string path = (dir / "checkpoint.bin").string();
  const std::string old_contents(1000, 'o');
  vvc::core::WriteFileAtomically(path, old_contents);
  EXPECT_EXIT(
      WriteUnderSizeLimit(4096, [&] { vvc::core::WriteFileAtomically(path, std::string(100000, 'n')); }),
      ::testing::ExitedWithCode(0), "cannot write .*checkpoint.bin \\(write\\): File too large");
  EXPECT_EQ(vvc::core::ReadFile(path), old_contents);
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1) << "a temporary file was left behind";
  fs::remove_all(dir);
}

// Input files are regular files within their limit: /dev/zero (16.9 GB read
// before), a FIFO (a hang) and a directory are refused at once.
TEST(ReadInputFile, RegularFilesWithinTheirLimitOnly) {
  const fs::path dir = TempDir();
  const std::string small = (dir / "small.txt").string();
  vvc::core::WriteFileAtomically(small, "12345");
  EXPECT_EQ(vvc::core::ReadInputFile(small, 5, "test"), "12345");
  try {
    vvc::core::ReadInputFile(small, 4, "test");
    ADD_FAILURE() << "read past the limit";
  } catch (const vvc::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("at most 4 bytes"), std::string::npos) << e.what();
  }
  auto error = [](const std::string& path) {
    try {
      vvc::core::ReadInputFile(path, 1 << 20, "MATPOWER case");
    } catch (const vvc::core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("read");
  };
  EXPECT_NE(error("/dev/zero").find("a device"), std::string::npos);
  const std::string fifo = (dir / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(error(fifo).find("a FIFO"), std::string::npos);  // returns: no writer needed, no hang
  EXPECT_NE(error(dir.string()).find("a directory"), std::string::npos);
  // A missing file is an I/O error (Python's OSError), naming the file and its kind.
  try {
    vvc::core::ReadInputFile((dir / "missing.m").string(), 1 << 20, "MATPOWER case");
    ADD_FAILURE() << "read a missing file";
  } catch (const vvc::core::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("no such MATPOWER case file"), std::string::npos) << e.what();
  }
  EXPECT_THROW(vvc::core::CheckInputFile("/dev/zero", 1 << 20, "policy"), vvc::core::InputError);
  fs::remove_all(dir);
}

TEST(AppendFile, AppendsAcrossReopens) {
  const fs::path dir = TempDir();
  const std::string path = (dir / "rows.csv").string();
  {
    vvc::core::AppendFile f(path);
    f.Append("a,b\n");
    f.Append("1,2\n");
    f.Sync();
    EXPECT_EQ(vvc::core::ReadFile(path), "a,b\n1,2\n");
    f.Append("3,4\n");  // written when the file is closed
  }
  vvc::core::AppendFile again(path);
  again.Append("5,6\n");
  again.Flush();
  EXPECT_EQ(vvc::core::ReadFile(path), "a,b\n1,2\n3,4\n5,6\n");
  fs::remove_all(dir);
}

TEST(AppendFile, FullDiskIsAnIoErrorNamingThePath) {
  const fs::path dir = TempDir();
  const std::string path = (dir / "metrics.csv").string();
  EXPECT_EXIT(WriteUnderSizeLimit(4096,
                                  [&] {
                                    vvc::core::AppendFile f(path);
                                    for (int i = 0; i < 1000; ++i) f.Append("0.123456789,0.987654321\n");
                                    f.Sync();
                                  }),
              ::testing::ExitedWithCode(0), "cannot append to .*metrics.csv: File too large");
  fs::remove_all(dir);
}

TEST(AppendFile, UnopenablePathNamesIt) {
  try {
    vvc::core::AppendFile f("/nonexistent_dir_vvc/rows.csv");
    FAIL() << "expected IoError";
  } catch (const vvc::core::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_dir_vvc/rows.csv"), std::string::npos);
  }
}

}  // namespace
