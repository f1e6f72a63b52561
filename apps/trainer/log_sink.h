// An spdlog sink that appends to a file through core::AppendFile: never
// through a symbolic link, write errors thrown as core::IoError naming the
// file. Each flush (the trainer flushes on every info line) writes the lines.
#pragma once

#include <spdlog/sinks/base_sink.h>

#include <mutex>
#include <string>
#include <string_view>

#include "vvc/core/append_file.h"

namespace vvc::apps {

class AppendFileSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  explicit AppendFileSink(const std::string& path) : file_(path) {}

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    spdlog::memory_buf_t formatted;
    formatter_->format(msg, formatted);
    file_.Append(std::string_view(formatted.data(), formatted.size()));
  }
  void flush_() override { file_.Flush(); }

 private:
  core::AppendFile file_;
};

}  // namespace vvc::apps
