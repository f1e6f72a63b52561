#include "vvc/core/owned_files.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <sstream>

#include "vvc/core/atomic_file.h"
#include "vvc/core/dir_lock.h"
#include "vvc/core/error.h"

namespace vvc::core {
namespace {

constexpr char kHeader[] =
    "# vvc: the files vvc wrote in this directory; it deletes or replaces only these "
    "(docs/RUN_DIRECTORY.md)\n";

std::string Join(const std::string& dir, const std::string& relative) {
  return relative.empty() ? dir : dir + "/" + relative;
}

// lstat: the entry itself, never a link's target.
bool Lstat(const std::string& path, struct stat* st) { return ::lstat(path.c_str(), st) == 0; }

// Names in a directory, "." and ".." left out; IoError when it cannot be read.
std::vector<std::string> ListDirectory(const std::string& path) {
  DIR* d = ::opendir(path.c_str());
  if (d == nullptr) throw IoError("cannot read the directory " + path + ": " + std::strerror(errno));
  std::vector<std::string> names;
  while (const dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    if (name != "." && name != "..") names.push_back(name);
  }
  ::closedir(d);
  std::sort(names.begin(), names.end());
  return names;
}

// A relative path inside the directory: components that are names, no "."
// or "..", no empty component, no leading '/'.
bool IsInsidePath(std::string_view relative) {
  if (relative.empty() || relative.front() == '/' || relative.back() == '/') return false;
  size_t start = 0;
  while (start <= relative.size()) {
    const size_t slash = relative.find('/', start);
    const std::string_view part =
        relative.substr(start, slash == std::string_view::npos ? std::string_view::npos : slash - start);
    if (part.empty() || part == "." || part == "..") return false;
    for (const char c : part) {
      if (static_cast<unsigned char>(c) < 0x20) return false;
    }
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  return true;
}

// "<base>.tmp.<digits>": a temporary file of WriteFileAtomically; `base` set.
bool SplitTemporary(const std::string& name, std::string* base) {
  const size_t at = name.rfind(".tmp.");
  if (at == std::string::npos || at == 0) return false;
  const std::string digits = name.substr(at + 5);
  if (digits.empty() || digits.size() > 10 || digits.find_first_not_of("0123456789") != std::string::npos)
    return false;
  *base = name.substr(0, at);
  return true;
}

// The lock file vvc writes: a regular file, empty or holding a pid line.
bool IsVvcLockFile(const std::string& path) {
  struct stat st {};
  if (!Lstat(path, &st) || !S_ISREG(st.st_mode) || st.st_size > 32) return false;
  std::string text;
  try {
    text = ReadFile(path);
  } catch (const IoError&) {
    return false;
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text.find_first_not_of("0123456789") == std::string::npos;
}

void Walk(const std::string& dir, const std::string& prefix, const Manifest* manifest,
          std::vector<std::string>& foreign) {
  for (const std::string& name : ListDirectory(Join(dir, prefix))) {
    const std::string rel = prefix.empty() ? name : prefix + "/" + name;
    const std::string path = Join(dir, rel);
    struct stat st {};
    if (!Lstat(path, &st)) continue;  // gone meanwhile
    const bool is_dir = S_ISDIR(st.st_mode);
    if (prefix.empty() && name == DirectoryLock::kFileName && IsVvcLockFile(path)) continue;
    if (prefix.empty() && name == Manifest::kFileName && manifest != nullptr) continue;
    if (manifest != nullptr && !is_dir) {
      std::string base;
      if (manifest->HasFile(rel)) continue;
      if (SplitTemporary(rel, &base) && manifest->HasFile(base)) continue;
    }
    if (is_dir && manifest != nullptr && manifest->HasDir(rel)) {
      Walk(dir, rel, manifest, foreign);
      continue;
    }
    if (is_dir && manifest != nullptr) {
      std::optional<Manifest> nested;
      try {
        nested = Manifest::Read(path);
      } catch (const InputError&) {
        nested.reset();
      }
      if (nested) {
        for (const std::string& f : ForeignEntries(path, &*nested)) foreign.push_back(rel + "/" + f);
        continue;
      }
    }
    foreign.push_back(is_dir ? rel + "/" : rel);
  }
}

void RemovePath(const std::string& path) {
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) {
    throw IoError("cannot remove " + path + ": " + std::strerror(errno));
  }
}

// Temporary files of listed files and (unless `temporary_only`) nested owned
// directories, in `dir`/`prefix` (a listed directory, or the top).
void RemoveLeftovers(const std::string& dir, const std::string& prefix, const Manifest& manifest,
                     bool temporary_only) {
  for (const std::string& name : ListDirectory(Join(dir, prefix))) {
    const std::string rel = prefix.empty() ? name : prefix + "/" + name;
    const std::string path = Join(dir, rel);
    struct stat st {};
    if (!Lstat(path, &st)) continue;
    std::string base;
    if (!S_ISDIR(st.st_mode)) {
      if (SplitTemporary(rel, &base) && manifest.HasFile(base)) RemovePath(path);
      continue;
    }
    if (manifest.HasDir(rel)) {
      RemoveLeftovers(dir, rel, manifest, temporary_only);
      continue;
    }
    if (temporary_only) continue;
    std::optional<Manifest> nested;
    try {
      nested = Manifest::Read(path);
    } catch (const InputError&) {
      continue;  // not vvc's: left alone
    }
    if (!nested) continue;
    if (const std::optional<pid_t> holder = DirectoryLock::Holder(path)) {
      throw IoError(path + " is in use by process " + std::to_string(*holder) + "; it was not removed");
    }
    RemoveOwned(path, *nested);
    RemovePath(Join(path, Manifest::kFileName));
    if (IsVvcLockFile(Join(path, DirectoryLock::kFileName))) RemovePath(Join(path, DirectoryLock::kFileName));
    ::rmdir(path.c_str());  // stays when it holds foreign files
  }
}

}  // namespace

void CheckPathComponent(std::string_view name, const std::string& what) {
  auto fail = [&](const std::string& why) {
    throw InputError(what + " '" + std::string(name.substr(0, 80)) + (name.size() > 80 ? "..." : "") +
                     "': " + why);
  };
  if (name.empty()) fail("is empty");
  if (name.size() > kMaxNameLength) {
    fail("is " + std::to_string(name.size()) + " bytes long; names of files and directories are at most " +
         std::to_string(kMaxNameLength));
  }
  for (const char c : name) {
    if (c == '/') fail("must not hold '/': it names one file or directory, not a path");
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) fail("must not hold control characters");
  }
  if (name == "." || name == "..") fail("would name a directory outside of its own");
  if (name.front() == '.') fail("must not start with '.' (hidden names are vvc's own)");
}

int OpenForWriting(const std::string& path, int flags, unsigned mode) {
  const int fd = ::open(path.c_str(), flags | O_NOFOLLOW | O_CLOEXEC, static_cast<mode_t>(mode));
  if (fd >= 0) return fd;
  const int err = errno;
  struct stat st {};
  if (err == ELOOP || (Lstat(path, &st) && S_ISLNK(st.st_mode))) {
    throw IoError("cannot write " + path + ": it is a symbolic link, and vvc does not write through links");
  }
  throw IoError("cannot write " + path + ": " + std::strerror(err));
}

void RequireRealDirectory(const std::string& path, bool may_be_missing) {
  struct stat st {};
  if (!Lstat(path, &st)) {
    if (errno == ENOENT && may_be_missing) return;
    throw IoError("cannot use the directory " + path + ": " + std::strerror(errno));
  }
  if (S_ISLNK(st.st_mode)) {
    throw IoError(path +
                  " is a symbolic link: vvc writes only into directories of its own, not through links");
  }
  if (!S_ISDIR(st.st_mode)) throw IoError(path + " is not a directory");
}

std::optional<Manifest> Manifest::Read(const std::string& dir) {
  const std::string path = Join(dir, kFileName);
  struct stat st {};
  if (!Lstat(path, &st)) {
    if (errno == ENOENT || errno == ENOTDIR) return std::nullopt;
    throw IoError("cannot read " + path + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) throw InputError(path + ": not a vvc manifest (not a regular file)");
  if (st.st_size > (1 << 20)) throw InputError(path + ": not a vvc manifest (over 1 MiB)");
  std::istringstream in(ReadFile(path));
  Manifest m;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    auto fail = [&](const std::string& why) { throw InputError(Located(path, number, why)); };
    const size_t colon = line.find(": ");
    if (colon == std::string::npos) fail("expected 'kind: ', 'file: ' or 'dir: '");
    const std::string key = line.substr(0, colon), value = line.substr(colon + 2);
    if (key == "kind") {
      m.kind_ = value;
    } else if (key == "file" || key == "dir") {
      if (!IsInsidePath(value)) fail("'" + value + "' is not a path inside the directory");
      key == "file" ? m.AddFile(value) : m.AddDir(value);
    } else {
      fail("unknown key '" + key + "'");
    }
  }
  if (m.kind_.empty()) throw InputError(path + ": not a vvc manifest (no 'kind:' line)");
  return m;
}

void Manifest::Write(const std::string& dir) const {
  std::string text = kHeader;
  text += "kind: " + kind_ + "\n";
  for (const std::string& d : dirs_) text += "dir: " + d + "\n";
  for (const std::string& f : files_) text += "file: " + f + "\n";
  WriteFileAtomically(Join(dir, kFileName), text);
}

bool Manifest::HasFile(std::string_view relative) const {
  return std::find(files_.begin(), files_.end(), relative) != files_.end();
}

bool Manifest::HasDir(std::string_view relative) const {
  return std::find(dirs_.begin(), dirs_.end(), relative) != dirs_.end();
}

bool Manifest::AddFile(const std::string& relative) {
  if (!IsInsidePath(relative)) throw InputError("'" + relative + "' is not a path inside the directory");
  if (HasFile(relative)) return false;
  files_.push_back(relative);
  return true;
}

bool Manifest::AddDir(const std::string& relative) {
  if (!IsInsidePath(relative)) throw InputError("'" + relative + "' is not a path inside the directory");
  if (HasDir(relative)) return false;
  dirs_.push_back(relative);
  return true;
}

std::vector<std::string> ForeignEntries(const std::string& dir, const Manifest* manifest) {
  struct stat st {};
  if (!Lstat(dir, &st) && errno == ENOENT) return {};
  std::vector<std::string> foreign;
  Walk(dir, "", manifest, foreign);
  std::sort(foreign.begin(), foreign.end());
  return foreign;
}

void RemoveOwned(const std::string& dir, const Manifest& manifest) {
  for (const std::string& f : manifest.files()) RemovePath(Join(dir, f));
  RemoveLeftovers(dir, "", manifest, /*temporary_only=*/false);
  // Listed directories, deepest first, when nothing foreign is left in them.
  std::vector<std::string> dirs = manifest.dirs();
  std::sort(dirs.begin(), dirs.end(), [](const std::string& a, const std::string& b) {
    return std::count(a.begin(), a.end(), '/') > std::count(b.begin(), b.end(), '/');
  });
  for (const std::string& d : dirs) {
    const std::string path = Join(dir, d);
    struct stat st {};
    if (Lstat(path, &st) && S_ISDIR(st.st_mode)) ::rmdir(path.c_str());
  }
}

void RemoveTemporaryFiles(const std::string& dir, const Manifest& manifest) {
  RemoveLeftovers(dir, "", manifest, /*temporary_only=*/true);
}

std::string NameList(const std::vector<std::string>& names, std::size_t shown) {
  std::string out;
  for (size_t i = 0; i < names.size() && i < shown; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > shown) out += " and " + std::to_string(names.size() - shown) + " more";
  return out;
}

}  // namespace vvc::core
