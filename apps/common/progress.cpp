#include "progress.h"

#include <unistd.h>

#include <cstdio>

namespace vvc::apps {

Progress::Progress(int64_t total, std::string label, int64_t plain_every)
    : total_(total),
      label_(std::move(label)),
      plain_every_(plain_every > 0 ? plain_every : 1),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

std::string Progress::FormatDuration(double seconds) {
  if (!(seconds >= 0.0) || seconds > 1e8) return "--:--";
  const long s = static_cast<long>(seconds + 0.5);
  char buffer[32];
  if (s >= 3600) {
    std::snprintf(buffer, sizeof(buffer), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  } else {
    std::snprintf(buffer, sizeof(buffer), "%02ld:%02ld", s / 60, s % 60);
  }
  return buffer;
}

void Progress::Update(int64_t done, const std::string& extra) {
  const auto now = std::chrono::steady_clock::now();
  if (start_done_ < 0) {
    start_done_ = done;  // rate counts only this process's steps (resumed runs)
    start_ = now;
  }
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0.0 ? static_cast<double>(done - start_done_) / elapsed : 0.0;
  const double eta = rate > 0.0 ? static_cast<double>(total_ - done) / rate : -1.0;
  if (tty_) {
    if (done < total_ && std::chrono::duration<double>(now - last_draw_).count() < 0.2) return;
    last_draw_ = now;
    constexpr int kWidth = 30;
    const int filled = total_ > 0 ? static_cast<int>(kWidth * done / total_) : kWidth;
    std::string bar(filled, '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "\r%s [%s] %lld/%lld  %.1f steps/s  ETA %s  %s\033[K", label_.c_str(), bar.c_str(),
                 static_cast<long long>(done), static_cast<long long>(total_), rate,
                 FormatDuration(eta).c_str(), extra.c_str());
    std::fflush(stderr);
  } else if (done == total_ || last_plain_ < 0 || done - last_plain_ >= plain_every_) {
    last_plain_ = done;
    std::fprintf(stderr, "%s %lld/%lld (%.0f%%) %.1f steps/s ETA %s %s\n", label_.c_str(),
                 static_cast<long long>(done), static_cast<long long>(total_),
                 total_ > 0 ? 100.0 * done / total_ : 100.0, rate, FormatDuration(eta).c_str(),
                 extra.c_str());
  }
}

void Progress::Finish(const std::string& extra) {
  if (tty_) {
    Update(total_, extra);
    std::fprintf(stderr, "\n");
  }
}

}  // namespace vvc::apps
