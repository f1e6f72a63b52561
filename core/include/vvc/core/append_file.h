// Appending rows to a file (the trainer's CSVs) without losing write errors.
//
// std::ofstream reports a full disk only through a stream state that is easy
// to forget; AppendFile throws IoError naming the path and the system's reason
// on the write that fails. Appended text is buffered in memory and reaches the
// file on Flush() (or when the buffer passes 64 KiB); Sync() flushes and then
// fsyncs, so a checkpoint written after Sync() never counts rows that are not
// on disk. After a failed write the file may end in a partial row; the trainer
// cuts files back to the checkpoint's row count on resume.
#pragma once

#include <string>
#include <string_view>

namespace vvc::core {

class AppendFile {
 public:
  AppendFile() = default;
  // Opens `path` for appending (creating it if needed), never through a
  // symbolic link (core::OpenForWriting); IoError on failure.
  explicit AppendFile(const std::string& path);
  AppendFile(AppendFile&& other) noexcept;
  AppendFile& operator=(AppendFile&& other) noexcept;
  AppendFile(const AppendFile&) = delete;
  AppendFile& operator=(const AppendFile&) = delete;
  // Writes what is buffered (errors are ignored here: call Flush() to see
  // them) and closes the file.
  ~AppendFile();

  void Append(std::string_view text);
  void Flush();
  void Sync();
  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }

 private:
  void Close() noexcept;

  std::string path_;
  std::string pending_;
  int fd_ = -1;
};

}  // namespace vvc::core
