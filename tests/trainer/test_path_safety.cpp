// The attacks of the hardening pass (docs/RUN_DIRECTORY.md, "What vvc
// deletes"), each against a dry home directory the real trainer must leave
// exactly as it was: names that leave their directory, symbolic links where
// vvc writes, and files vvc did not write in the directories it is given.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "test_process.h"
#include "tree_snapshot.h"

namespace fs = std::filesystem;

namespace {

const std::string kTrainer = std::string(VVC_BIN_DIR) + "/trainer";
const std::string kReport = std::string(VVC_BIN_DIR) + "/report";
const std::string kConfig = std::string(VVC_SOURCE_DIR) + "/configs/quickstart.yaml";
const std::string kCache = std::string(VVC_BIN_DIR) + "/../test-refcache";

using vvc::test::CommandRun;
using vvc::test::RunCommand;
using vvc::test::TreeSnapshot;

void WriteText(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// One day of a small SAC run, no baselines (no OPF): a second or two.
std::string SmallArgs(int train_days = 1) {
  return " --config " + kConfig + " -q --set algorithm.cache_dir=" + kCache +
         " --set scenario.train_days=" + std::to_string(train_days) +
         " --set scenario.test_days=1 --set agent.hidden=[16,16] --set agent.initial_random_steps=48"
         " --set run.baselines=false --set algorithm.name=sac";
}

// A user's home: files that must survive every attack byte for byte.
class PathSafety : public testing::Test {
 protected:
  void SetUp() override {
    root_ = "/tmp/vvc_path_safety_" + std::to_string(::getpid()) + "_" +
            testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(root_);
    home_ = root_ + "/home";
    WriteText(home_ + "/thesis.tex", "years of work\n");
    WriteText(home_ + "/.bashrc", "export PATH\n");
    WriteText(home_ + "/notes/ideas.txt", "λ = 0.3?\n");
  }
  void TearDown() override { fs::remove_all(root_); }

  // Runs a command from the home directory, with HOME set to it (matplotlib's
  // own cache, which is not vvc's doing, elsewhere).
  CommandRun InHome(const std::string& command) const {
    return RunCommand("cd " + home_ + " && HOME=" + home_ + " MPLCONFIGDIR=" + root_ + "/mpl " + command);
  }
  void ExpectRefused(const CommandRun& r, const std::string& words) const {
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(words), std::string::npos) << "expected '" << words << "' in:\n" << r.output;
  }

  std::string root_, home_;
};

TEST_F(PathSafety, NamesThatWouldLeaveTheirDirectoryAreRefusedBeforeAnythingIsWritten) {
  WriteText(root_ + "/specs/base.yaml", "run: {name: t}\nscenario: {train_days: 1, test_days: 1}\n");
  // The reported attack: an axis key ending in '.' gave a trial named "..",
  // whose warm-up removed <out>/warmup/.. = <out> itself.
  WriteText(root_ + "/specs/dotdot.yaml",
            "base: base.yaml\nset:\n  run.max_steps: 100\naxes:\n  \"a.\": [\"..\"]\n");
  WriteText(root_ + "/specs/long.yaml",
            "base: base.yaml\naxes:\n  agent.batch_size: [" + std::string(300, '7') + "]\n");
  const auto before = TreeSnapshot(home_);
  for (const std::string& out : {home_, home_ + "/sweep", std::string(".")}) {
    ExpectRefused(InHome(kTrainer + " --sweep " + root_ + "/specs/dotdot.yaml --jobs 1 --out " + out),
                  "dotted config key");
  }
  ExpectRefused(InHome(kTrainer + " --sweep " + root_ + "/specs/long.yaml --jobs 1 --out sweep"),
                "bytes long");
  // run.name is the default run directory runs/<run.name>.
  ExpectRefused(InHome(kTrainer + SmallArgs() + " --set run.name=../../escape"), "run.name");
  ExpectRefused(InHome(kTrainer + SmallArgs() + " --set run.name=.."), "run.name");
  EXPECT_EQ(TreeSnapshot(home_), before);
  EXPECT_FALSE(fs::exists(root_ + "/escape"));
}

TEST_F(PathSafety, SymbolicLinksAreNeverWrittenThrough) {
  const auto before = TreeSnapshot(home_);
  // A .lock linked to a user's file, and a dangling one, in every kind of directory.
  const std::string run = root_ + "/run", dangling = root_ + "/dangling", sweep = root_ + "/sweep";
  for (const std::string& d : {run, sweep}) {
    fs::create_directories(d);
    fs::create_symlink(home_ + "/thesis.tex", d + "/.lock");
  }
  fs::create_directories(dangling);
  fs::create_symlink(home_ + "/created-by-vvc.txt", dangling + "/.lock");
  ExpectRefused(InHome(kTrainer + SmallArgs() + " --out " + run), ".lock");
  ExpectRefused(InHome(kTrainer + SmallArgs() + " --out " + run + " --overwrite"), ".lock");
  ExpectRefused(InHome(kTrainer + SmallArgs() + " --out " + dangling), ".lock");
  WriteText(root_ + "/spec.yaml", "base: " + kConfig + "\nset: {scenario.train_days: 1}\n");
  ExpectRefused(InHome(kTrainer + " --sweep " + root_ + "/spec.yaml --jobs 1 --out " + sweep), ".lock");

  // A finished run with a policy, then an evaluation into a directory with a linked .lock.
  const std::string trained = root_ + "/trained";
  ASSERT_EQ(InHome(kTrainer + SmallArgs(2) + " --set run.max_steps=96 --out " + trained).exit_code, 0);
  const std::string eval = root_ + "/eval";
  fs::create_directories(eval);
  fs::create_symlink(home_ + "/thesis.tex", eval + "/.lock");
  ExpectRefused(InHome(kTrainer + " --evaluate " + trained + " --out " + eval + " -q"), ".lock");

  // The run's own files replaced by links: a resume refuses to append through
  // them; --overwrite removes the link itself, never its target.
  fs::remove(trained + "/log.txt");
  fs::create_symlink(home_ + "/thesis.tex", trained + "/log.txt");
  ExpectRefused(InHome(kTrainer + " --resume " + trained + " -q --set run.max_steps=192"), "symbolic link");
  fs::remove(trained + "/log.txt");
  fs::remove_all(trained + "/tb");
  fs::create_symlink(home_ + "/notes", trained + "/tb");
  ExpectRefused(InHome(kTrainer + " --resume " + trained + " -q --set run.max_steps=192"), "symbolic link");
  EXPECT_EQ(TreeSnapshot(home_), before);
  EXPECT_FALSE(fs::exists(home_ + "/created-by-vvc.txt"));
}

TEST_F(PathSafety, FilesVvcDidNotWriteAreNeverDeletedOrReplaced) {
  // A directory holding only a tb/ folder of the user's lost it without --overwrite.
  WriteText(home_ + "/only_tb/tb/events.out.tfevents.1.mine", "my curves");
  // --overwrite removed a user's config.yaml, log.txt and tb/ logs from a directory with no vvc run.
  WriteText(home_ + "/mine/config.yaml", "my config\n");
  WriteText(home_ + "/mine/log.txt", "my log\n");
  WriteText(home_ + "/mine/tb/events.out.tfevents.2.mine", "my curves");
  // --evaluate --out truncated an existing log.txt.
  WriteText(home_ + "/evaluated/log.txt", "my log\n");
  const auto before = TreeSnapshot(home_);
  for (const std::string& flags : {std::string(""), std::string(" --overwrite")}) {
    ExpectRefused(InHome(kTrainer + SmallArgs() + " --out only_tb" + flags), "did not write (tb/)");
    ExpectRefused(InHome(kTrainer + SmallArgs() + " --out mine" + flags), "config.yaml, log.txt, tb/");
    ExpectRefused(InHome(kTrainer + SmallArgs() + " --out ." + flags), "did not write");
  }
  WriteText(root_ + "/spec.yaml", "base: " + kConfig + "\nset: {scenario.train_days: 1}\n");
  ExpectRefused(InHome(kTrainer + " --sweep " + root_ + "/spec.yaml --jobs 1 --out ."), "did not write");

  const std::string trained = root_ + "/trained";
  ASSERT_EQ(InHome(kTrainer + SmallArgs() + " --out " + trained).exit_code, 0);
  const auto run_before = TreeSnapshot(trained);
  for (const std::string& flags : {std::string(""), std::string(" --overwrite")}) {
    ExpectRefused(InHome(kTrainer + " --evaluate " + trained + " --out evaluated -q" + flags), "log.txt");
    // --evaluate R --out R replaced the run's days, config and summary and broke its --resume.
    ExpectRefused(InHome(kTrainer + " --evaluate " + trained + " --out " + trained + " -q" + flags),
                  "directory of its own");
    ExpectRefused(InHome(kTrainer + " --evaluate " + trained + " --out " + root_ + "/trained/. -q" + flags),
                  "directory of its own");
  }
  // Nor does an evaluation replace another training run.
  const std::string other = root_ + "/other";
  ASSERT_EQ(InHome(kTrainer + SmallArgs() + " --out " + other).exit_code, 0);
  ExpectRefused(InHome(kTrainer + " --evaluate " + trained + " --out " + other + " --overwrite -q"),
                "not an evaluation");
  EXPECT_EQ(TreeSnapshot(trained), run_before);

  // report: a file as --out is a message, not a traceback; a user's directory is refused.
  const CommandRun to_file = InHome(kReport + " " + trained + " --out thesis.tex");
  ExpectRefused(to_file, "not a directory");
  EXPECT_EQ(to_file.output.find("Traceback"), std::string::npos) << to_file.output;
  ExpectRefused(InHome(kReport + " " + trained + " --out notes"), "did not write (ideas.txt)");
  EXPECT_EQ(TreeSnapshot(home_), before);
}

// What vvc wrote is still its to replace: a run with a report drawn into it is
// replaced whole by --overwrite, a run of before manifests too; a file the
// user added to a run directory makes --overwrite refuse.
TEST_F(PathSafety, OverwriteReplacesVvcsOwnFilesAndOnlyThose) {
  const std::string run = root_ + "/run";
  ASSERT_EQ(InHome(kTrainer + SmallArgs() + " --out " + run).exit_code, 0);
  ASSERT_EQ(InHome(kReport + " " + run + " --out " + run + "/report").exit_code, 0);
  ASSERT_TRUE(fs::exists(run + "/report/summary.md"));
  const CommandRun again = InHome(kTrainer + SmallArgs() + " --set run.seed=1 --out " + run + " --overwrite");
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_FALSE(fs::exists(run + "/report"));
  EXPECT_NE(ReadAll(run + "/config.yaml").find("seed: 1"), std::string::npos);

  WriteText(run + "/notes.txt", "what I saw\n");
  ExpectRefused(InHome(kTrainer + SmallArgs() + " --out " + run + " --overwrite"),
                "did not write (notes.txt)");
  EXPECT_EQ(ReadAll(run + "/notes.txt"), "what I saw\n");
  EXPECT_TRUE(fs::exists(run + "/checkpoint.bin"));
  fs::remove(run + "/notes.txt");

  // A run directory of before manifests: recognised by its resolved
  // config.yaml and status.txt, and replaced.
  fs::remove(run + "/.vvc-manifest");
  const CommandRun legacy = InHome(kTrainer + SmallArgs() + " --out " + run + " --overwrite");
  ASSERT_EQ(legacy.exit_code, 0) << legacy.output;
  EXPECT_NE(ReadAll(run + "/config.yaml").find("seed: 0"), std::string::npos);
  EXPECT_TRUE(fs::exists(run + "/.vvc-manifest"));
}

}  // namespace
