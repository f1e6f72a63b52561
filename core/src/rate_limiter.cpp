#include "vvc/core/rate_limiter.h"

#include <cmath>
#include <string>

#include "vvc/core/error.h"

namespace vvc::core {

RateLimiterOptions RateLimiterOptions::FromRatio(double samples_per_insert, std::int64_t min_size_to_sample,
                                                 double error_buffer) {
  RateLimiterOptions o;
  o.samples_per_insert = samples_per_insert;
  o.min_size_to_sample = min_size_to_sample;
  const double offset = samples_per_insert * static_cast<double>(min_size_to_sample);
  o.min_diff = offset - error_buffer;
  o.max_diff = offset + error_buffer;
  return o;
}

void RateLimiterOptions::Validate() const {
  if (!(samples_per_insert > 0.0) || !std::isfinite(samples_per_insert)) {
    throw InputError("rate limiter samples_per_insert must be a positive number, got " +
                     std::to_string(samples_per_insert));
  }
  if (min_size_to_sample < 1) {
    throw InputError("rate limiter min_size_to_sample must be >= 1, got " +
                     std::to_string(min_size_to_sample));
  }
  if (!std::isfinite(min_diff) || !std::isfinite(max_diff) || min_diff > max_diff) {
    throw InputError("rate limiter needs finite min_diff <= max_diff, got " + std::to_string(min_diff) +
                     " and " + std::to_string(max_diff));
  }
  // Progress: when a sample of 1 is refused (d - 1 < min_diff) an insert must
  // be admitted (d + spi <= max_diff), which needs max_diff - min_diff >= spi + 1.
  if (max_diff - min_diff < samples_per_insert + 1.0) {
    throw InputError("rate limiter window max_diff - min_diff = " + std::to_string(max_diff - min_diff) +
                     " is below samples_per_insert + 1: inserts and samples could both block");
  }
}

RateLimiter::RateLimiter(const RateLimiterOptions& options) : options_(options) { options_.Validate(); }

bool RateLimiter::CanInsertLocked(std::int64_t n) const {
  if (inserts_ + n <= options_.min_size_to_sample) return true;
  const double diff =
      static_cast<double>(inserts_ + n) * options_.samples_per_insert - static_cast<double>(samples_);
  return diff <= options_.max_diff;
}

bool RateLimiter::CanSampleLocked(std::int64_t n) const {
  if (inserts_ < options_.min_size_to_sample) return false;
  const double diff =
      static_cast<double>(inserts_) * options_.samples_per_insert - static_cast<double>(samples_ + n);
  return diff >= options_.min_diff;
}

WaitStatus RateLimiter::AwaitInsert(std::int64_t n, std::chrono::nanoseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!cv_.wait_for(lock, timeout, [&]() { return closed_ || CanInsertLocked(n); }))
    return WaitStatus::kTimeout;
  if (closed_) return WaitStatus::kClosed;
  inserts_ += n;
  lock.unlock();
  cv_.notify_all();
  return WaitStatus::kOk;
}

WaitStatus RateLimiter::AwaitSample(std::int64_t n, std::chrono::nanoseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!cv_.wait_for(lock, timeout, [&]() { return closed_ || CanSampleLocked(n); }))
    return WaitStatus::kTimeout;
  if (closed_) return WaitStatus::kClosed;
  samples_ += n;
  lock.unlock();
  cv_.notify_all();
  return WaitStatus::kOk;
}

bool RateLimiter::CanInsert(std::int64_t n) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !closed_ && CanInsertLocked(n);
}

bool RateLimiter::CanSample(std::int64_t n) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !closed_ && CanSampleLocked(n);
}

void RateLimiter::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool RateLimiter::closed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_;
}

std::int64_t RateLimiter::inserts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return inserts_;
}

std::int64_t RateLimiter::samples() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return samples_;
}

void RateLimiter::SetCounters(std::int64_t inserts, std::int64_t samples) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    inserts_ = inserts;
    samples_ = samples;
  }
  cv_.notify_all();
}

}  // namespace vvc::core
