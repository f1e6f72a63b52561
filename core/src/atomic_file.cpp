#include "vvc/core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "vvc/core/error.h"

namespace vvc::core {
namespace {

std::string SystemReason() { return std::strerror(errno); }

std::string DirectoryOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

}  // namespace

void WriteFileAtomically(const std::string& path, std::string_view contents) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  // A new file, never through a link: a leftover of a killed process that had
  // this pid, or a planted link, is removed first (the name is ours).
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0 && errno == EEXIST && ::unlink(tmp.c_str()) == 0) {
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  }
  if (fd < 0) throw IoError("cannot write " + path + ": " + SystemReason());
  auto fail = [&](const std::string& step) {
    const std::string reason = SystemReason();
    ::close(fd);
    ::unlink(tmp.c_str());
    throw IoError("cannot write " + path + " (" + step + "): " + reason);
  };
  const char* data = contents.data();
  size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write");
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) fail("fsync");
  if (::close(fd) != 0) {
    const std::string reason = SystemReason();
    ::unlink(tmp.c_str());
    throw IoError("cannot write " + path + " (close): " + reason);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = SystemReason();
    ::unlink(tmp.c_str());
    throw IoError("cannot write " + path + " (rename): " + reason);
  }
  // Make the rename itself durable.
  const int dir_fd = ::open(DirectoryOf(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

namespace {

// Opens `path` for reading without blocking and checks it is a regular file
// within the limit; returns the descriptor and its size.
int OpenInput(const std::string& path, std::uint64_t max_bytes, const std::string& what,
              std::uint64_t* size) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT || errno == ENOTDIR) throw IoError(path + ": no such " + what + " file");
    throw IoError("cannot read " + path + ": " + SystemReason());
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const std::string reason = SystemReason();
    ::close(fd);
    throw IoError("cannot read " + path + ": " + reason);
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    const char* kind = S_ISFIFO(st.st_mode)                         ? "a FIFO"
                       : S_ISDIR(st.st_mode)                        ? "a directory"
                       : S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) ? "a device"
                                                                    : "not a regular file";
    throw InputError(path + ": " + kind + ", not a " + what + " file (vvc reads regular files only)");
  }
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    ::close(fd);
    throw InputError(path + ": " + std::to_string(st.st_size) + " bytes; a " + what + " file is at most " +
                     std::to_string(max_bytes) + " bytes");
  }
  *size = static_cast<std::uint64_t>(st.st_size);
  return fd;
}

}  // namespace

void CheckInputFile(const std::string& path, std::uint64_t max_bytes, const std::string& what) {
  std::uint64_t size = 0;
  ::close(OpenInput(path, max_bytes, what, &size));
}

std::string ReadInputFile(const std::string& path, std::uint64_t max_bytes, const std::string& what) {
  std::uint64_t size = 0;
  const int fd = OpenInput(path, max_bytes, what, &size);
  std::string out;
  out.resize(size);
  std::size_t got = 0;
  while (true) {
    if (got == out.size()) {
      // A file growing while read: take up to the limit, no further.
      if (out.size() > max_bytes) break;
      out.resize(std::min<std::uint64_t>(max_bytes + 1, out.size() + (1 << 16)));
    }
    const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string reason = SystemReason();
      ::close(fd);
      throw IoError("cannot read " + path + ": " + reason);
    }
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  out.resize(got);
  if (got > max_bytes) {
    throw InputError(path + ": over " + std::to_string(max_bytes) + " bytes; a " + what +
                     " file is at most " + std::to_string(max_bytes) + " bytes");
  }
  return out;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read " + path + ": " + SystemReason());
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw IoError("cannot read " + path + ": read error");
  return buffer.str();
}

}  // namespace vvc::core
