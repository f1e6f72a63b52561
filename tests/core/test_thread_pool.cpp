// The fixed worker pool: every thread runs each job once, exceptions are
// reported and never escape, timeouts and Close.
#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

#include "vvc/core/error.h"
#include "vvc/core/thread_pool.h"

namespace vvc::core {
namespace {

using std::chrono::milliseconds;

ThreadPoolOptions Threads(int n) {
  ThreadPoolOptions o;
  o.num_threads = n;
  return o;
}

TEST(ThreadPool, EveryThreadRunsEveryJobOnce) {
  ThreadPool pool(Threads(3));
  EXPECT_EQ(pool.size(), 3);
  std::vector<std::atomic<int>> runs(3);
  for (int job = 0; job < 50; ++job) {
    JobResult result;
    ASSERT_EQ(pool.Run([&](int i) { runs[i].fetch_add(1); }, std::chrono::seconds(60), &result),
              WaitStatus::kOk);
    EXPECT_TRUE(result.ok());
  }
  for (auto& r : runs) EXPECT_EQ(r.load(), 50);
  // Wait with no job running returns at once.
  EXPECT_EQ(pool.Wait(milliseconds(0)), WaitStatus::kOk);
}

TEST(ThreadPool, ExceptionsAreCaughtAndReported) {
  ThreadPool pool(Threads(2));
  JobResult result;
  ASSERT_EQ(pool.Run(
                [](int i) {
                  if (i == 1) throw std::runtime_error("boom");
                },
                std::chrono::seconds(60), &result),
            WaitStatus::kOk);
  EXPECT_EQ(result.failed_threads, 1);
  EXPECT_EQ(result.error, "thread 1: boom");
  // The pool keeps working.
  std::atomic<int> n{0};
  ASSERT_EQ(pool.Run([&](int) { n.fetch_add(1); }, std::chrono::seconds(60), &result), WaitStatus::kOk);
  EXPECT_TRUE(result.ok());
  EXPECT_EQ(n.load(), 2);
  ASSERT_EQ(pool.Run([](int) { throw 42; }, std::chrono::seconds(60), &result), WaitStatus::kOk);
  EXPECT_EQ(result.failed_threads, 2);
}

TEST(ThreadPool, TimeoutsAndCloseWakeWaiters) {
  ThreadPool pool(Threads(2));
  std::atomic<bool> release{false};
  ASSERT_EQ(pool.Launch(
                [&](int) {
                  while (!release.load()) std::this_thread::yield();
                },
                milliseconds(0)),
            WaitStatus::kOk);
  // The job does not finish by itself: waits time out, a new job is refused.
  EXPECT_EQ(pool.Wait(milliseconds(5)), WaitStatus::kTimeout);
  EXPECT_EQ(pool.Launch([](int) {}, milliseconds(5)), WaitStatus::kTimeout);
  // A waiter blocked with a long timeout is woken by Close.
  WaitStatus waited = WaitStatus::kOk;
  std::thread waiter([&]() { waited = pool.Wait(std::chrono::hours(1)); });
  std::this_thread::sleep_for(milliseconds(10));
  std::thread closer([&]() { pool.Close(); });  // joins after the task returns
  waiter.join();
  EXPECT_EQ(waited, WaitStatus::kClosed);
  release.store(true);
  closer.join();
  EXPECT_TRUE(pool.closed());
  EXPECT_EQ(pool.Launch([](int) {}, milliseconds(0)), WaitStatus::kClosed);
  pool.Close();  // idempotent
}

TEST(ThreadPool, ValidatesOptions) {
  EXPECT_THROW(ThreadPool(Threads(0)), InputError);
  EXPECT_THROW(ThreadPool(Threads(1025)), InputError);
  ThreadPoolOptions o = Threads(1);
  o.spin = std::chrono::microseconds(-1);
  EXPECT_THROW(ThreadPool{o}, InputError);
  o.spin = std::chrono::seconds(2);
  EXPECT_THROW(ThreadPool{o}, InputError);
}

// Polling workers and callers: jobs back to back and jobs after a pause
// (the workers asleep again) each run once on every thread, each job sees
// the previous one's writes, and Close ends polling workers at once.
TEST(ThreadPool, SpinningWorkersRunEveryJobOnceAndClose) {
  ThreadPoolOptions o = Threads(2);
  o.spin = std::chrono::microseconds(200);
  ThreadPool pool(o);
  std::vector<int> value(2, 0);  // plain ints: the job hand-offs must order them
  for (int job = 0; job < 2000; ++job) {
    if (job % 500 == 499) std::this_thread::sleep_for(milliseconds(2));  // past the spin: asleep
    ASSERT_EQ(pool.Run([&](int i) { value[i] += 1; }, std::chrono::seconds(60)), WaitStatus::kOk);
    ASSERT_EQ(value[0], job + 1);
    ASSERT_EQ(value[1], job + 1);
  }
  const auto t0 = std::chrono::steady_clock::now();
  pool.Close();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  EXPECT_EQ(pool.Run([](int) {}, milliseconds(10)), WaitStatus::kClosed);
}

}  // namespace
}  // namespace vvc::core
