// What vvc may touch in a directory (core/owned_files.h): path components,
// writes that never follow a symbolic link, manifests, foreign entries and
// removal of listed files only.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tree_snapshot.h"
#include "vvc/core/append_file.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/dir_lock.h"
#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"

namespace vvc::core {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const std::string dir = "/tmp/vvc_owned_files_" + std::to_string(::getpid()) + "_" + name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void WriteText(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}

std::string Read(const std::string& path) { return ReadFile(path); }

std::string ComponentError(const std::string& name) {
  try {
    CheckPathComponent(name, "run.name");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(PathComponent, NamesThatStayInTheirDirectoryPassAndOthersAreRefused) {
  for (const std::string ok : {"quickstart", "wm_sac-ieee33-lambda0.3-seed0", "a.b", "x-1e-05"}) {
    EXPECT_EQ(ComponentError(ok), "") << ok;
  }
  EXPECT_NE(ComponentError("..").find("outside"), std::string::npos);
  EXPECT_NE(ComponentError(".").find("outside"), std::string::npos);
  EXPECT_NE(ComponentError("../../escape").find("'/'"), std::string::npos);
  EXPECT_NE(ComponentError("a/b").find("'/'"), std::string::npos);
  EXPECT_NE(ComponentError(".hidden").find("start with '.'"), std::string::npos);
  EXPECT_NE(ComponentError("").find("empty"), std::string::npos);
  EXPECT_NE(ComponentError(std::string("a\nb")).find("control"), std::string::npos);
  EXPECT_NE(ComponentError(std::string(300, 'x')).find("300 bytes"), std::string::npos);
  EXPECT_EQ(ComponentError(std::string(kMaxNameLength, 'x')), "");
  EXPECT_NE(ComponentError("..").find("run.name '..'"), std::string::npos);  // names the key and the value
}

// Each writer refuses a link (dangling or not) where it would write, and the
// link's target is left as it was (or not created).
TEST(NoFollow, WritersRefuseLinksAndLeaveTheirTargets) {
  const std::string dir = TempDir("nofollow");
  const std::string target = dir + "/precious.txt";
  WriteText(target, "the user's");
  fs::create_symlink(target, dir + "/append.csv");
  EXPECT_THROW(AppendFile(dir + "/append.csv"), IoError);
  fs::create_symlink(dir + "/created-by-nobody.txt", dir + "/dangling.csv");
  try {
    AppendFile f(dir + "/dangling.csv");
    ADD_FAILURE() << "a dangling link was opened";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("symbolic link"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir + "/created-by-nobody.txt"));

  // The lock file: a link to a user's file is never truncated.
  const std::string locked = dir + "/run";
  fs::create_directories(locked);
  fs::create_symlink(target, locked + "/.lock");
  EXPECT_THROW(DirectoryLock::Acquire(locked), IoError);
  // A user's own file named .lock (text, not a pid) is refused, not truncated.
  const std::string users = dir + "/users";
  WriteText(users + "/.lock", "my notes\n");
  EXPECT_THROW(DirectoryLock::Acquire(users), InputError);
  EXPECT_EQ(Read(users + "/.lock"), "my notes\n");

  // An atomic write's temporary name planted as a link: the link is replaced,
  // its target untouched; a link at the final name is replaced by the file.
  const std::string planted = dir + "/out.yaml.tmp." + std::to_string(::getpid());
  fs::create_symlink(target, planted);
  fs::create_symlink(target, dir + "/out.yaml");
  WriteFileAtomically(dir + "/out.yaml", "new\n");
  EXPECT_EQ(Read(dir + "/out.yaml"), "new\n");
  EXPECT_FALSE(fs::is_symlink(dir + "/out.yaml"));
  EXPECT_FALSE(fs::exists(fs::symlink_status(planted)));
  EXPECT_EQ(Read(target), "the user's");

  EXPECT_THROW(RequireRealDirectory(dir + "/append.csv", false), IoError);
  fs::create_symlink(dir, dir + "/linkdir");
  EXPECT_THROW(RequireRealDirectory(dir + "/linkdir", false), IoError);
  EXPECT_NO_THROW(RequireRealDirectory(dir + "/missing", /*may_be_missing=*/true));
  EXPECT_THROW(RequireRealDirectory(dir + "/missing", /*may_be_missing=*/false), IoError);
}

TEST(Manifest, WritesAndReadsBackAndRefusesPathsThatLeave) {
  const std::string dir = TempDir("manifest");
  EXPECT_FALSE(Manifest::Read(dir).has_value());
  Manifest m("run");
  EXPECT_TRUE(m.AddFile("config.yaml"));
  EXPECT_FALSE(m.AddFile("config.yaml"));
  EXPECT_TRUE(m.AddDir("tb"));
  EXPECT_TRUE(m.AddFile("tb/events.out.tfevents.1.host"));
  for (const std::string bad : {"../x", "/etc/passwd", "a/../../b", "", "tb/", "./x"}) {
    EXPECT_THROW(m.AddFile(bad), InputError) << bad;
  }
  m.Write(dir);
  const std::optional<Manifest> back = Manifest::Read(dir);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->kind(), "run");
  EXPECT_EQ(back->files(), m.files());
  EXPECT_EQ(back->dirs(), m.dirs());
  // A manifest naming a path outside its directory is refused, with the line.
  WriteText(dir + "/" + Manifest::kFileName, "kind: run\nfile: ../../home/user/thesis.tex\n");
  try {
    Manifest::Read(dir);
    ADD_FAILURE() << "read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(":2:"), std::string::npos) << e.what();
  }
  WriteText(dir + "/" + Manifest::kFileName, "file: a\n");
  EXPECT_THROW(Manifest::Read(dir), InputError);  // no kind
}

TEST(Ownership, ForeignEntriesAreEverythingNotListed) {
  const std::string dir = TempDir("foreign");
  EXPECT_TRUE(ForeignEntries(dir + "/missing", nullptr).empty());
  EXPECT_TRUE(ForeignEntries(dir, nullptr).empty());
  WriteText(dir + "/.lock", "1234\n");  // a vvc lock
  EXPECT_TRUE(ForeignEntries(dir, nullptr).empty());
  WriteText(dir + "/config.yaml", "x");
  WriteText(dir + "/tb/mine", "x");
  EXPECT_EQ(ForeignEntries(dir, nullptr), (std::vector<std::string>{"config.yaml", "tb/"}));

  Manifest m("run");
  m.AddFile("config.yaml");
  m.AddFile("days.csv");
  m.AddDir("tb");
  m.AddFile("tb/events.1");
  m.Write(dir);
  WriteText(dir + "/days.csv.tmp.99", "x");   // a temporary file of a listed file
  WriteText(dir + "/notes.txt.tmp.99", "x");  // not of a listed one
  WriteText(dir + "/tb/events.1", "x");
  WriteText(dir + "/report/.vvc-manifest", "kind: report\nfile: a.png\n");
  WriteText(dir + "/report/a.png", "x");
  WriteText(dir + "/report/b.png", "x");  // foreign inside an owned subdirectory
  fs::create_symlink("/tmp", dir + "/linked");
  EXPECT_EQ(ForeignEntries(dir, &m),
            (std::vector<std::string>{"linked", "notes.txt.tmp.99", "report/b.png", "tb/mine"}));
}

TEST(Ownership, RemoveOwnedRemovesListedFilesOnlyAndNeverFollowsLinks) {
  const std::string home = TempDir("home");
  WriteText(home + "/thesis.tex", "years of work");
  const auto before = test::TreeSnapshot(home);

  const std::string dir = TempDir("remove");
  Manifest m("run");
  for (const char* f : {"config.yaml", "days.csv", "log.txt", "tb/events.1"}) m.AddFile(f);
  m.AddDir("tb");
  m.Write(dir);
  WriteText(dir + "/config.yaml", "x");
  WriteText(dir + "/days.csv", "x");
  WriteText(dir + "/days.csv.tmp.7", "x");
  fs::create_symlink(home + "/thesis.tex", dir + "/log.txt");  // a listed name that is a link
  WriteText(dir + "/tb/events.1", "x");
  WriteText(dir + "/notes.txt", "the user's");
  WriteText(dir + "/report/.vvc-manifest", "kind: report\nfile: a.png\n");
  WriteText(dir + "/report/a.png", "x");
  RemoveOwned(dir, m);
  EXPECT_EQ(test::TreeSnapshot(home), before);
  const auto left = test::TreeSnapshot(dir);
  EXPECT_EQ(left, (std::map<std::string, std::string>{{".vvc-manifest", left.at(".vvc-manifest")},
                                                      {"notes.txt", "file: the user's"}}));

  // Only temporary files.
  WriteText(dir + "/config.yaml", "x");
  WriteText(dir + "/config.yaml.tmp.3", "x");
  RemoveTemporaryFiles(dir, m);
  EXPECT_TRUE(fs::exists(dir + "/config.yaml"));
  EXPECT_FALSE(fs::exists(dir + "/config.yaml.tmp.3"));
  EXPECT_EQ(NameList({"a", "b", "c"}, 2), "a, b and 1 more");
}

}  // namespace
}  // namespace vvc::core
