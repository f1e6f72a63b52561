// A samples-per-insert rate limiter (after DeepMind Reverb's
// SampleToInsertRatio), so that the update-to-data ratio of an asynchronous
// learner does not depend on thread speed.
//
// Counters: I = inserts admitted, S = samples admitted (in whatever unit the
// caller chooses: one learner update, or one sampled item). With
// d = I * samples_per_insert - S:
//   - an insert of n is admitted when I + n <= min_size_to_sample, or when
//     (I + n) * samples_per_insert - S <= max_diff;
//   - a sample of n is admitted when I >= min_size_to_sample and
//     I * samples_per_insert - S - n >= min_diff.
// FromRatio sets min_diff / max_diff = spi * min_size -/+ error_buffer, which
// keeps d within error_buffer of its value at the minimum size: writers block
// when they run ahead, the learner blocks when it runs ahead.
//
// Admission records the operation atomically with the check (the caller then
// performs it: a replay-buffer insert after AwaitInsert, a sample after
// AwaitSample); the counters therefore lead the buffer by at most one
// in-flight operation per caller thread.
//
// Every blocking call takes a timeout; Close() wakes every waiter with
// kClosed and makes all later calls return kClosed.
// Thread-safety: all members may be called concurrently (one mutex; this is
// not the per-element hot path: one call per transition or per update).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

#include "vvc/core/wait_status.h"

namespace vvc::core {

struct RateLimiterOptions {
  double samples_per_insert = 1.0;
  std::int64_t min_size_to_sample = 1;
  double min_diff = 0.0;
  double max_diff = 0.0;

  // Reverb's SampleToInsertRatio: min/max_diff = spi * min_size -/+ error_buffer.
  // Requires error_buffer >= max(1, spi) so that neither side can deadlock.
  static RateLimiterOptions FromRatio(double samples_per_insert, std::int64_t min_size_to_sample,
                                      double error_buffer);
  // Throws InputError naming the bad field (spi > 0, min_size >= 1,
  // min_diff <= max_diff, and max_diff - min_diff >= spi + 1 so that a
  // refused sample of 1 always leaves room for an insert; callers that
  // sample n at a time need a window of spi + n).
  void Validate() const;
};

class RateLimiter {
 public:
  explicit RateLimiter(const RateLimiterOptions& options);

  WaitStatus AwaitInsert(std::int64_t n, std::chrono::nanoseconds timeout);
  WaitStatus AwaitSample(std::int64_t n, std::chrono::nanoseconds timeout);
  // Non-blocking checks (no admission).
  bool CanInsert(std::int64_t n) const;
  bool CanSample(std::int64_t n) const;

  void Close();
  bool closed() const;
  std::int64_t inserts() const;
  std::int64_t samples() const;
  const RateLimiterOptions& options() const { return options_; }

  // For checkpoints: the counters, restorable while no call is waiting.
  void SetCounters(std::int64_t inserts, std::int64_t samples);

 private:
  bool CanInsertLocked(std::int64_t n) const;
  bool CanSampleLocked(std::int64_t n) const;

  RateLimiterOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::int64_t inserts_ = 0;
  std::int64_t samples_ = 0;
  bool closed_ = false;
};

}  // namespace vvc::core
