// The samples-per-insert rate limiter: admission rules, timeouts, Close, and
// the ratio under a concurrent producer and consumer.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "vvc/core/error.h"
#include "vvc/core/rate_limiter.h"

namespace vvc::core {
namespace {

using std::chrono::milliseconds;

TEST(RateLimiter, AdmissionFollowsTheDocumentedRules) {
  // spi 2, min size 3, error buffer 4: diff window [2, 10] once 3 inserts are in.
  RateLimiter rl(RateLimiterOptions::FromRatio(2.0, 3, 4.0));
  EXPECT_EQ(rl.options().min_diff, 2.0);
  EXPECT_EQ(rl.options().max_diff, 10.0);
  EXPECT_FALSE(rl.CanSample(1));  // below the minimum size
  for (int i = 0; i < 3; ++i) EXPECT_EQ(rl.AwaitInsert(1, milliseconds(0)), WaitStatus::kOk);
  // I = 3, S = 0: diff 6. Inserts up to diff 10 (I = 5), samples down to diff 2.
  EXPECT_TRUE(rl.CanInsert(1));
  EXPECT_TRUE(rl.CanInsert(2));
  EXPECT_FALSE(rl.CanInsert(3));
  EXPECT_TRUE(rl.CanSample(4));
  EXPECT_FALSE(rl.CanSample(5));
  EXPECT_EQ(rl.AwaitSample(4, milliseconds(0)), WaitStatus::kOk);  // diff 2
  EXPECT_EQ(rl.AwaitSample(1, milliseconds(1)), WaitStatus::kTimeout);
  EXPECT_EQ(rl.samples(), 4);
  EXPECT_EQ(rl.AwaitInsert(1, milliseconds(0)), WaitStatus::kOk);  // diff 4
  EXPECT_EQ(rl.AwaitSample(2, milliseconds(0)), WaitStatus::kOk);  // diff 2
  EXPECT_EQ(rl.AwaitInsert(4, milliseconds(0)), WaitStatus::kOk);  // diff 10
  EXPECT_EQ(rl.AwaitInsert(1, milliseconds(1)), WaitStatus::kTimeout);
  EXPECT_EQ(rl.inserts(), 8);
}

TEST(RateLimiter, ValidatesOptions) {
  EXPECT_THROW(RateLimiter(RateLimiterOptions::FromRatio(0.0, 1, 5.0)), InputError);
  EXPECT_THROW(RateLimiter(RateLimiterOptions::FromRatio(4.0, 0, 5.0)), InputError);
  EXPECT_THROW(RateLimiter(RateLimiterOptions::FromRatio(4.0, 10, 2.0)), InputError);  // window 4 < spi + 1
  EXPECT_NO_THROW(RateLimiter(RateLimiterOptions::FromRatio(4.0, 10, 4.0)));
}

TEST(RateLimiter, CloseWakesBlockedWaitersAndRefusesLaterCalls) {
  // A sampler can never be admitted (no inserts) and an inserter can never be
  // admitted (the window is full and nobody samples): both wait with a long
  // timeout until Close wakes them with kClosed.
  RateLimiter samples_blocked(RateLimiterOptions::FromRatio(1.0, 5, 2.0));
  RateLimiter inserts_blocked(RateLimiterOptions::FromRatio(1.0, 5, 2.0));
  for (int i = 0; i < 7; ++i) ASSERT_EQ(inserts_blocked.AwaitInsert(1, milliseconds(0)), WaitStatus::kOk);
  ASSERT_FALSE(inserts_blocked.CanInsert(1));
  WaitStatus sample_status = WaitStatus::kOk, insert_status = WaitStatus::kOk;
  std::thread sampler([&]() { sample_status = samples_blocked.AwaitSample(1, std::chrono::hours(1)); });
  std::thread inserter([&]() { insert_status = inserts_blocked.AwaitInsert(1, std::chrono::hours(1)); });
  std::this_thread::sleep_for(milliseconds(20));  // let them block (the outcome is the same if they have not)
  samples_blocked.Close();
  inserts_blocked.Close();
  sampler.join();
  inserter.join();
  EXPECT_EQ(sample_status, WaitStatus::kClosed);
  EXPECT_EQ(insert_status, WaitStatus::kClosed);
  EXPECT_TRUE(samples_blocked.closed());
  EXPECT_EQ(samples_blocked.AwaitInsert(1, milliseconds(0)), WaitStatus::kClosed);
  EXPECT_EQ(inserts_blocked.AwaitSample(1, milliseconds(0)), WaitStatus::kClosed);
  EXPECT_FALSE(samples_blocked.CanInsert(1));
  EXPECT_EQ(inserts_blocked.inserts(), 7);
}

TEST(RateLimiter, ConcurrentProducerAndConsumerKeepTheRatio) {
  const double spi = 4.0;
  const std::int64_t min_size = 20;
  const double error_buffer = 8.0;
  RateLimiter rl(RateLimiterOptions::FromRatio(spi, min_size, error_buffer));
  const std::int64_t kInserts = 3000;
  std::atomic<bool> violated{false};
  std::thread producer([&]() {
    for (std::int64_t i = 0; i < kInserts; ++i) {
      while (rl.AwaitInsert(1, milliseconds(50)) == WaitStatus::kTimeout) {
      }
    }
  });
  // The most samples the limiter can admit after all inserts: once they are
  // admitted the producer has necessarily finished (S <= I * spi - min_diff).
  const std::int64_t target = static_cast<std::int64_t>(spi * kInserts - rl.options().min_diff);
  std::int64_t samples = 0;
  while (samples < target) {
    if (rl.AwaitSample(1, milliseconds(50)) != WaitStatus::kOk) continue;
    ++samples;
    // Invariants at any moment: I * spi - S within [min_diff - spi, max_diff + spi].
    const double diff = rl.inserts() * spi - rl.samples();
    if (diff < rl.options().min_diff - spi - 1 || diff > rl.options().max_diff + spi + 1) violated = true;
  }
  producer.join();
  EXPECT_FALSE(violated.load());
  EXPECT_EQ(rl.inserts(), kInserts);
  EXPECT_EQ(rl.samples(), target);
  EXPECT_FALSE(rl.CanSample(1));
  // Final ratio: samples per insert within (min_diff + error_buffer) / inserts of spi.
  const double ratio = static_cast<double>(rl.samples()) / static_cast<double>(rl.inserts());
  EXPECT_NEAR(ratio, spi, (spi * min_size + error_buffer) / kInserts);
}

}  // namespace
}  // namespace vvc::core
