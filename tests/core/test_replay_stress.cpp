// Replay buffer under concurrency: several writers and a sampling reader on a
// small ring (constant overwriting), every transition's fields derived from
// one number so that a torn read shows. Run under ThreadSanitizer in CI.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "vvc/core/replay_buffer.h"

namespace vvc::core {
namespace {

constexpr int kObs = 9, kAct = 3;

void Fill(double x, std::vector<double>& obs, std::vector<double>& act, std::vector<double>& next) {
  for (int j = 0; j < kObs; ++j) {
    obs[j] = x + j;
    next[j] = -x - 2 * j;
  }
  for (int j = 0; j < kAct; ++j) act[j] = x + 100 + j;
}

TEST(ReplayBufferStress, NoTornReadsWithSeveralWritersAndAReader) {
  ReplayBufferOptions o;
  o.capacity = 32;  // tiny: writers lap the ring constantly, readers meet writes in progress
  o.obs_dim = kObs;
  o.action_dim = kAct;
  ReplayBuffer buffer(o);
  const int kWriters = 3, kPerWriter = 20000;
  std::atomic<int> writers_done{0};
  std::vector<std::thread> writers;
  for (int w = 0; w < kWriters; ++w) {
    writers.emplace_back([&, w]() {
      std::vector<double> obs(kObs), act(kAct), next(kObs);
      for (int i = 0; i < kPerWriter; ++i) {
        const double x = (w + 1) * 100000.0 + i;  // < 2^24: exact in float with the offsets
        Fill(x, obs, act, next);
        TransitionIn t{obs.data(), act.data(), x, next.data(), i % 2 == 1};
        buffer.Insert(t);
      }
      writers_done.fetch_add(1);
    });
  }
  const int kBatch = 16;
  std::vector<float> obs(kBatch * kObs), act(kBatch * kAct), rew(kBatch), next(kBatch * kObs), done(kBatch);
  std::vector<std::uint64_t> tickets(kBatch);
  BatchOut out{obs.data(), act.data(), rew.data(), next.data(), done.data(), tickets.data()};
  Rng rng(99);
  long checked = 0, torn = 0;
  while (writers_done.load() < kWriters || checked < 20000) {
    if (!buffer.Sample(kBatch, rng, out)) continue;
    for (int r = 0; r < kBatch; ++r) {
      const float x = rew[r];
      bool ok = true;
      for (int j = 0; j < kObs; ++j) {
        ok = ok && obs[r * kObs + j] == x + j && next[r * kObs + j] == -x - 2 * j;
      }
      for (int j = 0; j < kAct; ++j) ok = ok && act[r * kAct + j] == x + 100 + j;
      const int i = static_cast<int>(x) % 100000;
      ok = ok && done[r] == (i % 2 == 1 ? 1.0f : 0.0f);
      ok = ok && tickets[r] < buffer.inserted();
      torn += ok ? 0 : 1;
      ++checked;
    }
  }
  for (std::thread& t : writers) t.join();
  EXPECT_EQ(torn, 0) << "of " << checked << " sampled transitions";
  EXPECT_GT(checked, 0);
  EXPECT_EQ(buffer.inserted(), static_cast<std::uint64_t>(kWriters * kPerWriter));
  // Quiescent now: every slot holds one of the last `capacity` tickets, each
  // writer's transitions in its own increasing order.
  std::vector<float> o1(kObs), a1(kAct), r1(1), n1(kObs), d1(1);
  std::uint64_t t1;
  BatchOut one{o1.data(), a1.data(), r1.data(), n1.data(), d1.data(), &t1};
  int present = 0;
  for (std::uint64_t t = buffer.inserted() - 32; t < buffer.inserted(); ++t)
    present += buffer.Read(t, one) ? 1 : 0;
  EXPECT_EQ(present, 32);
}

TEST(ReplayBufferStress, ClaimedBatchesStoredByTwoThreadsAreNeverTorn) {
  // The rollout pool's way: one thread claims a batch, two store its halves
  // (each last first) while a reader samples; the ring is tiny, so batches
  // lap each other's slots. Every sampled row is one whole transition, and
  // afterwards every ticket holds the transition it was claimed for.
  ReplayBufferOptions o;
  o.capacity = 32;
  o.obs_dim = kObs;
  o.action_dim = kAct;
  ReplayBuffer buffer(o);
  constexpr int kBatch = 8, kBatches = 4000;
  std::atomic<std::uint64_t> claimed{0};  // the base of the batch on offer, + 1 (0: none yet)
  std::atomic<int> stored_halves{0};
  std::atomic<bool> stop{false};
  auto store_half = [&](int half, std::uint64_t base) {
    std::vector<double> obs(kObs), act(kAct), next(kObs);
    for (int k = kBatch / 2 - 1; k >= 0; --k) {
      const std::uint64_t ticket = base + half * (kBatch / 2) + k;
      const double x = 1.0 + static_cast<double>(ticket);
      Fill(x, obs, act, next);
      buffer.InsertClaimed(ticket, TransitionIn{obs.data(), act.data(), x, next.data(), ticket % 2 == 1});
    }
    stored_halves.fetch_add(1);
  };
  std::thread helper([&]() {
    for (int b = 0; b < kBatches; ++b) {
      std::uint64_t base;
      while ((base = claimed.load()) != static_cast<std::uint64_t>(b) * kBatch + 1) {
        std::this_thread::yield();
      }
      store_half(1, base - 1);
    }
  });
  std::atomic<long> checked{0}, torn{0};
  std::thread reader([&]() {
    Rng rng(5);
    std::vector<float> obs(kObs), act(kAct), rew(1), next(kObs), done(1);
    std::uint64_t ticket;
    BatchOut out{obs.data(), act.data(), rew.data(), next.data(), done.data(), &ticket};
    while (!stop.load()) {
      if (!buffer.Sample(1, rng, out)) continue;
      const float x = rew[0];
      bool ok = x == 1.0f + static_cast<float>(ticket) && done[0] == (ticket % 2 == 1 ? 1.0f : 0.0f);
      for (int j = 0; j < kObs; ++j) ok = ok && obs[j] == x + j && next[j] == -x - 2 * j;
      for (int j = 0; j < kAct; ++j) ok = ok && act[j] == x + 100 + j;
      if (!ok) torn.fetch_add(1);
      checked.fetch_add(1);
    }
  });
  for (int b = 0; b < kBatches; ++b) {
    while (stored_halves.load() < 2 * b) std::this_thread::yield();  // the previous batch is stored
    const std::uint64_t base = buffer.Claim(kBatch);
    claimed.store(base + 1);
    store_half(0, base);
  }
  helper.join();
  while (checked.load() < 1000) std::this_thread::yield();
  stop.store(true);
  reader.join();
  EXPECT_EQ(torn.load(), 0) << "of " << checked.load() << " sampled transitions";
  EXPECT_EQ(buffer.inserted(), static_cast<std::uint64_t>(kBatch) * kBatches);
  std::vector<float> o1(kObs), a1(kAct), r1(1), n1(kObs), d1(1);
  BatchOut one{o1.data(), a1.data(), r1.data(), n1.data(), d1.data(), nullptr};
  for (std::uint64_t t = buffer.inserted() - 32; t < buffer.inserted(); ++t) {
    ASSERT_TRUE(buffer.Read(t, one)) << t;
    EXPECT_EQ(r1[0], 1.0f + static_cast<float>(t));
  }
}

TEST(ReplayBufferStress, ConcurrentSamplersSeeOnlyPublishedTransitions) {
  // Two readers start on an empty buffer while one writer fills it: a sample
  // never returns a slot that was not yet written (all-zero fields would fail).
  ReplayBufferOptions o;
  o.capacity = 4096;
  o.obs_dim = kObs;
  o.action_dim = kAct;
  ReplayBuffer buffer(o);
  std::atomic<bool> stop{false};
  std::atomic<long> bad{0}, seen{0};
  auto reader = [&](std::uint64_t seed) {
    Rng rng(seed);
    std::vector<float> obs(kObs), act(kAct), rew(1), next(kObs), done(1);
    BatchOut out{obs.data(), act.data(), rew.data(), next.data(), done.data(), nullptr};
    while (!stop.load()) {
      if (!buffer.Sample(1, rng, out)) continue;
      const float x = rew[0];
      if (x < 1.0f || obs[0] != x || act[0] != x + 100) bad.fetch_add(1);
      seen.fetch_add(1);
    }
  };
  std::thread r1(reader, 1), r2(reader, 2);
  std::vector<double> ob(kObs), ac(kAct), nx(kObs);
  for (int i = 1; i <= 3000; ++i) {
    Fill(i, ob, ac, nx);
    buffer.Insert(TransitionIn{ob.data(), ac.data(), static_cast<double>(i), nx.data(), false});
  }
  while (seen.load() < 1000) std::this_thread::yield();
  stop.store(true);
  r1.join();
  r2.join();
  EXPECT_EQ(bad.load(), 0);
}

}  // namespace
}  // namespace vvc::core
