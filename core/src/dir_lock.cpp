#include "vvc/core/dir_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"

namespace vvc::core {

namespace {

std::string LockPath(const std::string& dir) { return dir + "/" + DirectoryLock::kFileName; }

// The pid the holder wrote into the lock file ("" when unreadable).
std::string ReadPid(int fd) {
  char buf[32] = {0};
  const ssize_t n = ::pread(fd, buf, sizeof(buf) - 1, 0);
  if (n <= 0) return "";
  std::string s(buf, static_cast<size_t>(n));
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

DirectoryLock DirectoryLock::Acquire(const std::string& dir, const std::string& what) {
  const std::string path = LockPath(dir);
  // Never through a link: a planted "<dir>/.lock" -> <a user's file> would be
  // truncated below.
  const int fd = OpenForWriting(path, O_RDWR | O_CREAT);
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw IoError("cannot use the lock file " + path + ": not a regular file");
  }
  // A Holder() check elsewhere holds a shared lock for microseconds: a few
  // short retries keep it from being taken for an owner.
  int rc = -1, err = 0;
  for (int attempt = 0; attempt < 10; ++attempt) {
    rc = ::flock(fd, LOCK_EX | LOCK_NB);
    err = errno;
    if (rc == 0 || err != EWOULDBLOCK) break;
    ::usleep(10000);
  }
  if (rc != 0) {
    std::string pid = ReadPid(fd);
    ::close(fd);
    if (err == EWOULDBLOCK) {
      throw InputError("the " + what + " " + dir + " is in use by process " + (pid.empty() ? "?" : pid) +
                       " (it holds " + path + "); wait for it to end or stop it, or use another directory");
    }
    throw IoError("cannot lock " + path + ": " + std::strerror(err));
  }
  // A lock file holds a pid or nothing; anything else is a user's file of
  // that name, which vvc does not truncate.
  const std::string old = ReadPid(fd);
  if (!old.empty() && old.find_first_not_of("0123456789") != std::string::npos) {
    ::close(fd);
    throw InputError(path + " is not a vvc lock file (it holds text other than a process id); the " + what +
                     " " + dir + " is not vvc's to use: choose another directory");
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 ||
      ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int write_err = errno;
    ::close(fd);
    throw IoError("cannot write " + path + ": " + std::strerror(write_err));
  }
  return DirectoryLock(dir, fd);
}

std::optional<pid_t> DirectoryLock::Holder(const std::string& dir) {
  const int fd = ::open(LockPath(dir).c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  std::optional<pid_t> holder;
  if (::flock(fd, LOCK_SH | LOCK_NB) != 0) {
    const std::string pid = ReadPid(fd);
    holder = pid_t{-1};  // held, pid unknown (being written, or not a number)
    if (!pid.empty() && pid.find_first_not_of("0123456789") == std::string::npos && pid.size() < 10) {
      holder = static_cast<pid_t>(std::stol(pid));
    }
  }
  ::close(fd);  // releases the shared lock taken, if any
  return holder;
}

DirectoryLock::DirectoryLock(DirectoryLock&& other) noexcept
    : dir_(std::move(other.dir_)), fd_(std::exchange(other.fd_, -1)) {}

DirectoryLock& DirectoryLock::operator=(DirectoryLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    dir_ = std::move(other.dir_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

DirectoryLock::~DirectoryLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace vvc::core
