// The outcome of a blocking call of the concurrent objects (thread pool, rate
// limiter, rollout pool). Every blocking call takes a timeout and every
// concurrent object has Close(), which wakes all waiters with kClosed.
#pragma once

namespace vvc::core {

enum class WaitStatus {
  kOk,       // the awaited condition held; the operation was performed
  kTimeout,  // the timeout expired first; nothing was performed
  kClosed,   // the object was closed (before or while waiting); nothing was performed
};

inline const char* ToString(WaitStatus status) {
  switch (status) {
    case WaitStatus::kOk:
      return "ok";
    case WaitStatus::kTimeout:
      return "timeout";
    case WaitStatus::kClosed:
      return "closed";
  }
  return "unknown";
}

}  // namespace vvc::core
