// A fixed pool of worker threads running one job at a time on every thread.
//
// A job is a task `void(int thread_index)` that every thread runs once
// (fork-join): Launch starts it, Wait joins it, Run does both. The pool
// never interrupts a task: a job ends when every thread's task has returned.
//
// Contracts:
//  - Threads are created in the constructor and joined by Close() or the
//    destructor; their count never changes.
//  - Every blocking call takes a timeout. Close() wakes every waiter (they
//    return kClosed), lets running tasks finish, then joins the threads.
//  - An exception thrown by a task never escapes its thread: it is caught,
//    counted, and its message reported in the job's JobResult.
// Thread-safety: Launch/Wait/Run/Close may be called from any thread, but one
// job runs at a time (Launch refuses while a job is running).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "vvc/core/wait_status.h"

namespace vvc::core {

struct ThreadPoolOptions {
  int num_threads = 1;
  // Before sleeping on the condition variable, an idle worker waiting for
  // the next job and a caller in Wait poll for up to this long: a job that
  // follows within it starts, or is seen done, without a wake-up's latency
  // (tens of microseconds on a VM). 0: sleep at once. It spends the core
  // while it polls, so only pools whose jobs come back to back want it.
  std::chrono::microseconds spin{0};

  // Throws InputError naming the bad field.
  void Validate() const;
};

struct JobResult {
  int failed_threads = 0;  // threads whose task threw
  std::string error;       // the first exception's message ("" when none)
  bool ok() const { return failed_threads == 0; }
};

class ThreadPool {
 public:
  using Task = std::function<void(int thread_index)>;

  explicit ThreadPool(const ThreadPoolOptions& options);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(threads_.size()); }

  // Starts `task` on every thread. kTimeout: the previous job did not finish
  // within `timeout` (nothing started); kClosed: the pool is closed.
  WaitStatus Launch(Task task, std::chrono::nanoseconds timeout);
  // Waits for the current job to finish on every thread and, on kOk, fills
  // *result (may be null). kOk at once when no job is running.
  WaitStatus Wait(std::chrono::nanoseconds timeout, JobResult* result = nullptr);
  // Launch + Wait with one timeout each.
  WaitStatus Run(Task task, std::chrono::nanoseconds timeout, JobResult* result = nullptr);

  // Refuses further jobs, wakes every waiter, waits for running tasks to
  // return and joins the threads. Idempotent.
  void Close();
  bool closed() const;

 private:
  void ThreadMain(int index);
  // Polls `done` for up to spin_ (none when spin_ is 0).
  template <class Done>
  void Spin(Done done) const;

  std::chrono::microseconds spin_{0};
  mutable std::mutex mutex_;
  std::condition_variable work_cv_;  // threads wait for a new job or Close
  std::condition_variable done_cv_;  // callers wait for the job to finish
  Task task_;
  // Written under mutex_; atomic so that Spin may read them without it.
  std::atomic<std::uint64_t> generation_{0};  // incremented by each Launch
  std::atomic<int> remaining_{0};             // threads still running the current job
  std::atomic<bool> closed_{false};
  JobResult current_;
  std::vector<std::thread> threads_;
  std::mutex join_mutex_;
};

}  // namespace vvc::core
