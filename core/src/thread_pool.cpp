#include "vvc/core/thread_pool.h"

#include <exception>
#include <utility>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

#include "vvc/core/error.h"

namespace vvc::core {

void ThreadPoolOptions::Validate() const {
  if (num_threads < 1 || num_threads > 1024) {
    throw InputError("thread pool num_threads must be in [1, 1024], got " + std::to_string(num_threads));
  }
  if (spin < std::chrono::microseconds(0) || spin > std::chrono::seconds(1)) {
    throw InputError("thread pool spin must be in [0, 1 s], got " + std::to_string(spin.count()) + " us");
  }
}

ThreadPool::ThreadPool(const ThreadPoolOptions& options) : spin_(options.spin) {
  options.Validate();
  threads_.reserve(options.num_threads);
  for (int i = 0; i < options.num_threads; ++i) {
    threads_.emplace_back([this, i]() { ThreadMain(i); });
  }
}

ThreadPool::~ThreadPool() { Close(); }

template <class Done>
void ThreadPool::Spin(Done done) const {
  if (spin_.count() == 0) return;
  const auto until = std::chrono::steady_clock::now() + spin_;
  for (int i = 0; !done(); ++i) {
#if defined(__x86_64__) || defined(__i386__)
    _mm_pause();
#endif
    if ((i & 63) == 63 && std::chrono::steady_clock::now() >= until) return;
  }
}

void ThreadPool::ThreadMain(int index) {
  std::uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    if (spin_.count() > 0 && !closed_ && generation_ == seen) {
      lock.unlock();
      Spin([&]() { return closed_.load() || generation_.load() != seen; });
      lock.lock();
    }
    work_cv_.wait(lock, [&]() { return closed_ || generation_ != seen; });
    if (generation_ == seen) return;  // closed with no new job
    seen = generation_;
    Task task = task_;  // a copy: the caller may launch the next job only after we finish
    lock.unlock();
    std::string error;
    bool failed = false;
    try {
      task(index);
    } catch (const std::exception& e) {
      failed = true;
      error = e.what();
    } catch (...) {
      failed = true;
      error = "unknown exception";
    }
    lock.lock();
    if (failed) {
      if (current_.failed_threads++ == 0) current_.error = "thread " + std::to_string(index) + ": " + error;
    }
    if (--remaining_ == 0) done_cv_.notify_all();
    if (closed_) return;
  }
}

WaitStatus ThreadPool::Launch(Task task, std::chrono::nanoseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!done_cv_.wait_for(lock, timeout, [&]() { return closed_ || remaining_ == 0; })) {
    return WaitStatus::kTimeout;
  }
  if (closed_) return WaitStatus::kClosed;
  task_ = std::move(task);
  current_ = JobResult{};
  remaining_ = static_cast<int>(threads_.size());
  ++generation_;
  work_cv_.notify_all();
  return WaitStatus::kOk;
}

WaitStatus ThreadPool::Wait(std::chrono::nanoseconds timeout, JobResult* result) {
  Spin([&]() { return closed_.load() || remaining_.load() == 0; });
  std::unique_lock<std::mutex> lock(mutex_);
  if (!done_cv_.wait_for(lock, timeout, [&]() { return closed_ || remaining_ == 0; })) {
    return WaitStatus::kTimeout;
  }
  if (remaining_ != 0) return WaitStatus::kClosed;
  if (result != nullptr) *result = current_;
  return WaitStatus::kOk;
}

WaitStatus ThreadPool::Run(Task task, std::chrono::nanoseconds timeout, JobResult* result) {
  const WaitStatus launched = Launch(std::move(task), timeout);
  if (launched != WaitStatus::kOk) return launched;
  return Wait(timeout, result);
}

void ThreadPool::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  work_cv_.notify_all();
  done_cv_.notify_all();
  std::lock_guard<std::mutex> join_lock(join_mutex_);
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
}

bool ThreadPool::closed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_;
}

}  // namespace vvc::core
