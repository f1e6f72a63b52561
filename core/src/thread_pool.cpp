#include "vvc/core/thread_pool.h"

#include <exception>
#include <utility>

#include "vvc/core/error.h"

namespace vvc::core {

void ThreadPoolOptions::Validate() const {
  if (num_threads < 1 || num_threads > 1024) {
    throw InputError("thread pool num_threads must be in [1, 1024], got " + std::to_string(num_threads));
  }
}

ThreadPool::ThreadPool(const ThreadPoolOptions& options) {
  options.Validate();
  threads_.reserve(options.num_threads);
  for (int i = 0; i < options.num_threads; ++i) {
    threads_.emplace_back([this, i]() { ThreadMain(i); });
  }
}

ThreadPool::~ThreadPool() { Close(); }

void ThreadPool::ThreadMain(int index) {
  std::uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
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
