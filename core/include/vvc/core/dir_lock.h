// Exclusive ownership of a directory by one process: a run directory, a
// sweep's output directory.
//
// DirectoryLock takes flock(LOCK_EX) on "<dir>/.lock" (created if missing)
// and writes its pid there. The lock file is never opened through a symbolic
// link, and one that holds anything but a pid (a user's file of that name) is
// refused rather than truncated. The OS releases the lock when the process ends,
// however it ends (exit, signal, SIGKILL, crash), so a lock is never stale:
// a directory whose lock nobody holds belongs to nobody. The descriptor is
// close-on-exec (an exec'd child does not inherit the lock); a child made by
// fork without exec shares it until it exits.
//
// Not thread-safe per object; two objects of one process on the same
// directory conflict like two processes.
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>

namespace vvc::core {

class DirectoryLock {
 public:
  static constexpr const char* kFileName = ".lock";

  // Takes the lock at once or throws InputError naming the directory and the
  // holder's pid ("... is in use by process 1234") or when ".lock" is not a
  // vvc lock file; IoError when the lock file cannot be created (a missing or
  // unwritable directory, a symbolic link in its place). `what` names the
  // directory's role in the message ("run directory", "sweep directory").
  static DirectoryLock Acquire(const std::string& dir, const std::string& what = "directory");

  // The pid of the process that holds the directory's lock now, or nullopt
  // when nobody does (no lock file, or its lock is free). Takes no lock that
  // outlives the call and creates nothing.
  static std::optional<pid_t> Holder(const std::string& dir);

  DirectoryLock(DirectoryLock&& other) noexcept;
  DirectoryLock& operator=(DirectoryLock&& other) noexcept;
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;
  ~DirectoryLock();  // releases the lock (the file stays)

  const std::string& dir() const { return dir_; }

 private:
  DirectoryLock(std::string dir, int fd) : dir_(std::move(dir)), fd_(fd) {}
  std::string dir_;
  int fd_ = -1;
};

}  // namespace vvc::core
