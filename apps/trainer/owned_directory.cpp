#include "owned_directory.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "sweep_index.h"
#include "vvc/core/error.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;
using core::InputError;
using core::IoError;

constexpr char kResolvedConfigHeader[] = "# Resolved configuration";
constexpr char kEventFilePrefix[] = "events.out.tfevents.";

bool Exists(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0;
}

bool FileStartsWith(const std::string& path, const std::string& prefix) {
  std::ifstream in(path, std::ios::binary);
  std::string head(prefix.size(), '\0');
  return in.read(head.data(), static_cast<std::streamsize>(head.size())) && head == prefix;
}

bool FileHasLineStartingWith(const std::string& path, const std::string& prefix) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

bool IsVvcStatus(const std::string& status) {
  return status == "running" || status == "done" || status == "interrupted" || status.rfind("failed", 0) == 0;
}

// The manifest of a directory a vvc of before manifests wrote, from its files.
std::optional<core::Manifest> RecognisedManifest(const std::string& dir) {
  if (!FileStartsWith(dir + "/config.yaml", kResolvedConfigHeader)) return std::nullopt;
  core::Manifest m;
  if (IsVvcStatus(ReadStatusLine(dir))) {
    m = core::Manifest(kRunKind);
    for (const std::string& f : RunFileNames()) m.AddFile(f);
    m.AddDir("tb");
    std::error_code ec;
    for (fs::directory_iterator it(dir + "/tb", ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (name.rfind(kEventFilePrefix, 0) == 0 && name.find(".tmp.") == std::string::npos)
        m.AddFile("tb/" + name);
    }
    return m;
  }
  if (FileHasLineStartingWith(dir + "/summary.yaml", "evaluation_of:")) {
    m = core::Manifest(kEvaluationKind);
    for (const std::string& f : EvaluationFileNames()) m.AddFile(f);
    return m;
  }
  return std::nullopt;
}

std::string Article(const std::string& kind) { return kind == kEvaluationKind ? "an " : "a "; }

// Everything that refuses the directory, before and again under the lock.
void CheckTakeable(const std::string& dir, const std::string& kind, OwnedDirectory::Mode mode,
                   const std::optional<core::Manifest>& m) {
  if (m && m->kind() != kind) {
    throw InputError(dir + " holds " + Article(m->kind()) + "vvc " + m->kind() + ", not " + Article(kind) +
                     kind + "; choose another directory");
  }
  if (mode == OwnedDirectory::Mode::kResume) {
    if (!m)
      throw InputError(dir + ": not a vvc " + kind + " directory (no " + core::Manifest::kFileName + ")");
    return;
  }
  const std::vector<std::string> foreign = core::ForeignEntries(dir, m ? &*m : nullptr);
  if (!foreign.empty()) {
    throw InputError(dir + " holds files that vvc did not write (" + core::NameList(foreign) +
                     "); vvc never deletes or replaces those: choose another directory, or move them away");
  }
}

}  // namespace

const std::vector<std::string>& RunFileNames() {
  static const std::vector<std::string> names = {"config.yaml",  "log.txt",    "metrics.csv",    "days.csv",
                                                 "summary.yaml", "status.txt", "checkpoint.bin", "policy.pt"};
  return names;
}

const std::vector<std::string>& EvaluationFileNames() {
  static const std::vector<std::string> names = {"config.yaml", "log.txt", "days.csv", "summary.yaml"};
  return names;
}

std::optional<core::Manifest> ReadOwnership(const std::string& dir) {
  std::optional<core::Manifest> m = core::Manifest::Read(dir);
  return m ? m : RecognisedManifest(dir);
}

OwnedDirectory OwnedDirectory::Take(const std::string& dir, const std::string& kind, Mode mode,
                                    const std::string& what) {
  if (Exists(dir)) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw IoError("the " + what + " " + dir + " is not a directory");
  }
  CheckTakeable(dir, kind, mode, ReadOwnership(dir));
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw IoError("cannot create the " + what + " " + dir + ": " + (ec ? ec.message() : "not a directory"));
  }
  if (::access(dir.c_str(), W_OK) != 0) throw IoError("the " + what + " " + dir + " is not writable");
  core::DirectoryLock lock = core::DirectoryLock::Acquire(dir, what);
  std::optional<core::Manifest> m = ReadOwnership(dir);  // again: it may have changed before the lock
  CheckTakeable(dir, kind, mode, m);
  if (m) core::RemoveTemporaryFiles(dir, *m);

  core::Manifest next(kind);
  if (mode == Mode::kResume) {
    next = *m;
  } else if (m) {
    std::vector<std::string> present;
    for (const std::string& f : m->files()) {
      if (Exists(dir + "/" + f)) present.push_back(f);
    }
    if (!present.empty() && mode == Mode::kNew) {
      if (kind == kRunKind) {
        const std::string status = ReadStatusLine(dir);
        const std::string said =
            status == "running" ? status + ", but no process holds it: it was interrupted" : status;
        throw InputError(dir + " already holds a run" + (said.empty() ? "" : " (status: " + said + ")") +
                         "; continue it with --resume " + dir + ", or replace it with --overwrite");
      }
      throw InputError(dir + " already holds " + Article(kind) + kind + " (" + core::NameList(present) +
                       "); choose another --out, or --overwrite");
    }
    if (!present.empty()) core::RemoveOwned(dir, *m);  // kOverwrite
  }
  for (const std::string& f : kind == kRunKind ? RunFileNames() : EvaluationFileNames()) next.AddFile(f);
  if (kind == kRunKind) next.AddDir("tb");
  next.Write(dir);
  return OwnedDirectory(dir, std::move(lock), std::move(next));
}

std::string OwnedDirectory::Claim(const std::string& relative) {
  const std::string path = dir_ + "/" + relative;
  if (!manifest_.HasFile(relative)) {
    if (Exists(path)) {
      throw IoError("cannot write " + path + ": a file of that name is there, and vvc did not write it");
    }
    manifest_.AddFile(relative);
    manifest_.Write(dir_);
  }
  return path;
}

std::string OwnedDirectory::ClaimDir(const std::string& relative) {
  const std::string path = dir_ + "/" + relative;
  core::RequireRealDirectory(path, /*may_be_missing=*/true);
  if (!manifest_.HasDir(relative)) {
    if (Exists(path)) {
      throw IoError("cannot use " + path + ": a directory of that name is there, and vvc did not make it");
    }
    manifest_.AddDir(relative);
    manifest_.Write(dir_);
  }
  if (::mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
    throw IoError("cannot create " + path + ": " + std::strerror(errno));
  }
  core::RequireRealDirectory(path, /*may_be_missing=*/false);
  return path;
}

void ClearRunDirectory(const std::string& dir) {
  if (!Exists(dir)) return;
  core::RequireRealDirectory(dir, /*may_be_missing=*/false);
  const std::optional<core::Manifest> m = ReadOwnership(dir);
  if (m && m->kind() == kRunKind) core::RemoveOwned(dir, *m);
}

}  // namespace vvc::apps
