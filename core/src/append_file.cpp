#include "vvc/core/append_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"

namespace vvc::core {
namespace {

constexpr size_t kFlushThreshold = 64 * 1024;

// Writes all of `data` to `fd`; false (errno set) when a write fails.
bool WriteAll(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data.remove_prefix(static_cast<size_t>(n));
  }
  return true;
}

}  // namespace

AppendFile::AppendFile(const std::string& path) : path_(path) {
  fd_ = OpenForWriting(path, O_WRONLY | O_CREAT | O_APPEND);
}

AppendFile::AppendFile(AppendFile&& other) noexcept
    : path_(std::move(other.path_)), pending_(std::move(other.pending_)), fd_(std::exchange(other.fd_, -1)) {}

AppendFile& AppendFile::operator=(AppendFile&& other) noexcept {
  if (this != &other) {
    Close();
    path_ = std::move(other.path_);
    pending_ = std::move(other.pending_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

AppendFile::~AppendFile() { Close(); }

void AppendFile::Close() noexcept {
  if (fd_ < 0) return;
  if (!pending_.empty()) WriteAll(fd_, pending_);
  pending_.clear();
  ::close(fd_);
  fd_ = -1;
}

void AppendFile::Append(std::string_view text) {
  pending_.append(text);
  if (pending_.size() >= kFlushThreshold) Flush();
}

void AppendFile::Flush() {
  if (fd_ < 0) throw IoError("cannot append to " + path_ + ": the file is not open");
  if (pending_.empty()) return;
  if (!WriteAll(fd_, pending_)) {
    const std::string reason = std::strerror(errno);
    // What was not written is dropped: retrying after a full disk would
    // append a second copy of the rows that did reach the file.
    pending_.clear();
    throw IoError("cannot append to " + path_ + ": " + reason);
  }
  pending_.clear();
}

void AppendFile::Sync() {
  Flush();
  if (::fsync(fd_) != 0) throw IoError("cannot append to " + path_ + " (fsync): " + std::strerror(errno));
}

}  // namespace vvc::core
