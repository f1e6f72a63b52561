// Terminal progress for long runs: a one-line bar with steps/s and ETA when
// stderr is a terminal, plain periodic lines otherwise (logs, CI).
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace vvc::apps {

class Progress {
 public:
  // `total` steps; `label` prefixes every line; plain lines every
  // `plain_every` steps when not a terminal.
  Progress(int64_t total, std::string label, int64_t plain_every);
  // Reports that `done` steps are complete; `extra` is appended (e.g. reward).
  void Update(int64_t done, const std::string& extra);
  // Ends the bar line.
  void Finish(const std::string& extra);

  static std::string FormatDuration(double seconds);

 private:
  int64_t total_;
  std::string label_;
  int64_t plain_every_;
  bool tty_;
  int64_t start_done_ = -1;
  int64_t last_plain_ = -1;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace vvc::apps
