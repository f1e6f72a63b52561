// What vvc may touch in a directory: names that become path components are
// checked, files are opened for writing without following symbolic links, and
// a directory vvc writes into (a run, an evaluation, a sweep, a report) lists
// the files it wrote in a manifest, the only files it will ever delete,
// truncate or replace there (docs/RUN_DIRECTORY.md, "What vvc deletes").
//
// The manifest, "<dir>/.vvc-manifest", is a text file written atomically:
//
//   # vvc: the files vvc wrote in this directory; it deletes or replaces only these
//   kind: run
//   file: config.yaml
//   dir: tb
//   file: tb/events.out.tfevents.1765000000.host
//
// Paths are relative to the directory and never hold "." or ".." components.
// Besides its listed files and directories, vvc owns in such a directory its
// lock (".lock", core/dir_lock.h), the manifest itself, the temporary files of
// its atomic writes ("<listed file>.tmp.<pid>") and subdirectories that are
// owned directories of their own (a report drawn into a run directory).
//
// Nothing here follows a symbolic link it finds inside the directory: a
// listed name that is a link is removed as a link (its target is untouched),
// and a link where vvc expects its own subdirectory makes the directory's
// contents foreign. Not thread-safe; the caller holds the directory's lock
// for anything that changes it.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace vvc::core {

// The longest name vvc makes a path component of (run names, trial names):
// room for suffixes (".txt", ".tmp.<pid>", "warmup-") within NAME_MAX (255).
constexpr std::size_t kMaxNameLength = 160;

// Throws InputError, "<what> '<name>': <why>", unless `name` can be one path
// component that stays inside its parent directory: not empty, no '/', no NUL
// or other control character, not "." or "..", no leading '.', at most
// kMaxNameLength bytes.
void CheckPathComponent(std::string_view name, const std::string& what);

// open(2) for writing with O_NOFOLLOW | O_CLOEXEC added to `flags`: a
// symbolic link at `path` (even a dangling one) is refused, never written
// through. Returns the descriptor; IoError naming the path otherwise ("... is
// a symbolic link: vvc does not write through links").
int OpenForWriting(const std::string& path, int flags, unsigned mode = 0644);

// Throws IoError unless `path` is a directory that is not a symbolic link (or
// does not exist, when `may_be_missing`).
void RequireRealDirectory(const std::string& path, bool may_be_missing);

class Manifest {
 public:
  static constexpr const char* kFileName = ".vvc-manifest";

  Manifest() = default;
  explicit Manifest(std::string kind) : kind_(std::move(kind)) {}

  // `<dir>/.vvc-manifest`, or nullopt when there is none; InputError naming
  // the file when it is not a manifest (a bad line, a path leaving the
  // directory), IoError when it cannot be read.
  static std::optional<Manifest> Read(const std::string& dir);
  // Writes `<dir>/.vvc-manifest` atomically (IoError on failure).
  void Write(const std::string& dir) const;

  const std::string& kind() const { return kind_; }
  const std::vector<std::string>& files() const { return files_; }
  const std::vector<std::string>& dirs() const { return dirs_; }
  bool HasFile(std::string_view relative) const;
  bool HasDir(std::string_view relative) const;
  // Adds a path (checked: relative, inside the directory, no "." or ".."
  // components; InputError otherwise); true when it was not listed yet.
  bool AddFile(const std::string& relative);
  bool AddDir(const std::string& relative);

 private:
  std::string kind_;
  std::vector<std::string> files_;
  std::vector<std::string> dirs_;
};

// A directory's entries that vvc does not own by the rules above, as paths
// relative to `dir` (a foreign directory once, with a trailing '/'), sorted;
// `manifest` null: every entry but a lock file is foreign. A missing `dir`
// has none. IoError when `dir` cannot be read.
std::vector<std::string> ForeignEntries(const std::string& dir, const Manifest* manifest);

// Removes what `manifest` lists in `dir` (files, then their directories when
// empty), the temporary files of listed files, and owned subdirectories with
// manifests of their own (recursively, then the subdirectory when empty).
// Never removes anything else: foreign entries stay, and so do the lock and
// the manifest file (the caller rewrites or keeps them). IoError naming the
// path when a removal fails.
void RemoveOwned(const std::string& dir, const Manifest& manifest);

// Removes only the temporary files of listed files ("<file>.tmp.<pid>" of an
// atomic write cut short by a kill), in `dir` and its listed directories.
void RemoveTemporaryFiles(const std::string& dir, const Manifest& manifest);

// "a, b, c and 4 more": up to `shown` names of a list for a message.
std::string NameList(const std::vector<std::string>& names, std::size_t shown = 6);

}  // namespace vvc::core
