// Replay buffer (single thread): ring semantics, snapshots, and the
// statistical uniformity of Sample.
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <vector>

#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"
#include "vvc/core/replay_buffer.h"

namespace vvc::core {
namespace {

ReplayBufferOptions Small(std::int64_t capacity, int obs_dim = 2, int action_dim = 1) {
  ReplayBufferOptions o;
  o.capacity = capacity;
  o.obs_dim = obs_dim;
  o.action_dim = action_dim;
  return o;
}

// Inserts a transition whose fields all derive from x, into `ticket` when
// given (claimed), else a new one.
std::uint64_t InsertX(ReplayBuffer& b, double x, const std::uint64_t* ticket = nullptr) {
  std::vector<double> obs(b.obs_dim()), act(b.action_dim()), next(b.obs_dim());
  for (int j = 0; j < b.obs_dim(); ++j) {
    obs[j] = x + j;
    next[j] = x + 1000 + j;
  }
  for (int j = 0; j < b.action_dim(); ++j) act[j] = -x - j;
  TransitionIn t;
  t.obs = obs.data();
  t.action = act.data();
  t.reward = 0.5 * x;
  t.next_obs = next.data();
  t.done = static_cast<long>(x) % 3 == 0;
  if (ticket == nullptr) return b.Insert(t);
  b.InsertClaimed(*ticket, t);
  return *ticket;
}

struct Batch {
  std::vector<float> obs, action, reward, next_obs, done;
  std::vector<std::uint64_t> tickets;
  Batch(const ReplayBuffer& b, int n)
      : obs(n * b.obs_dim()),
        action(n * b.action_dim()),
        reward(n),
        next_obs(n * b.obs_dim()),
        done(n),
        tickets(n) {}
  BatchOut Out() {
    return BatchOut{obs.data(), action.data(), reward.data(), next_obs.data(), done.data(), tickets.data()};
  }
};

TEST(ReplayBuffer, RingOverwritesTheOldestAndReadByTicket) {
  ReplayBuffer b(Small(5));
  EXPECT_EQ(b.size(), 0);
  Rng rng(1);
  Batch one(b, 1);
  EXPECT_FALSE(b.Sample(1, rng, one.Out()));
  for (int k = 0; k < 8; ++k) EXPECT_EQ(InsertX(b, 10.0 * k), static_cast<std::uint64_t>(k));
  EXPECT_EQ(b.size(), 5);
  EXPECT_EQ(b.inserted(), 8u);
  EXPECT_FALSE(b.Read(2, one.Out()));  // overwritten by ticket 7
  EXPECT_FALSE(b.Read(8, one.Out()));  // not inserted yet
  ASSERT_TRUE(b.Read(7, one.Out()));
  EXPECT_EQ(one.obs[0], 70.0f);
  EXPECT_EQ(one.obs[1], 71.0f);
  EXPECT_EQ(one.action[0], -70.0f);
  EXPECT_EQ(one.reward[0], 35.0f);
  EXPECT_EQ(one.next_obs[1], 1071.0f);
  EXPECT_EQ(one.done[0], 0.0f);
  EXPECT_EQ(one.tickets[0], 7u);
  ASSERT_TRUE(b.Read(3, one.Out()));
  EXPECT_EQ(one.done[0], 1.0f);  // x = 30
  // Every sample is one of tickets 3..7, with matching fields.
  Batch batch(b, 200);
  ASSERT_TRUE(b.Sample(200, rng, batch.Out()));
  for (int r = 0; r < 200; ++r) {
    ASSERT_GE(batch.tickets[r], 3u);
    ASSERT_LE(batch.tickets[r], 7u);
    EXPECT_EQ(batch.obs[r * 2], 10.0f * batch.tickets[r]);
  }
}

// Without next_obs and done (a single-period learner's batch) Sample draws
// the same slots and copies the same rows, and writes nothing where those
// fields would go; every row is the transition of its ticket (the oracle:
// InsertX's fields of that ticket), for batches shorter and longer than the
// rows Sample draws ahead.
TEST(ReplayBuffer, SamplingWithoutNextStatesGivesTheSameRows) {
  ReplayBuffer b(Small(50, 3, 2));
  for (int k = 0; k < 70; ++k) InsertX(b, k);
  for (const int n : {1, 3, 4, 5, 128}) {
    Rng r1(9), r2(9);
    Batch full(b, n), part(b, n);
    ASSERT_TRUE(b.Sample(n, r1, full.Out()));
    BatchOut out = part.Out();
    out.next_obs = nullptr;
    out.done = nullptr;
    std::fill(part.next_obs.begin(), part.next_obs.end(), -7.0f);
    ASSERT_TRUE(b.Sample(n, r2, out));
    EXPECT_EQ(part.tickets, full.tickets) << n;
    EXPECT_EQ(part.obs, full.obs) << n;
    EXPECT_EQ(part.action, full.action) << n;
    EXPECT_EQ(part.reward, full.reward) << n;
    EXPECT_EQ(r1.NextU64(), r2.NextU64()) << "both drew as many numbers";
    for (const float x : part.next_obs) EXPECT_EQ(x, -7.0f);
    for (int r = 0; r < n; ++r) {
      const float x = static_cast<float>(full.tickets[r]);
      EXPECT_EQ(full.obs[r * 3 + 2], x + 2) << n;
      EXPECT_EQ(full.next_obs[r * 3 + 1], x + 1001) << n;
      EXPECT_EQ(full.action[r * 2 + 1], -x - 1) << n;
      EXPECT_EQ(full.done[r], static_cast<long>(x) % 3 == 0 ? 1.0f : 0.0f) << n;
    }
  }
}

TEST(ReplayBuffer, SnapshotRoundTripIsExact) {
  ReplayBuffer a(Small(7, 3, 2));
  for (int k = 0; k < 11; ++k) InsertX(a, k + 0.25);
  const ReplayBuffer::Snapshot s = a.Export();
  ReplayBuffer b(Small(7, 3, 2));
  b.Import(s);
  EXPECT_EQ(b.inserted(), 11u);
  const ReplayBuffer::Snapshot t = b.Export();
  EXPECT_EQ(t.sequence, s.sequence);
  EXPECT_EQ(t.obs, s.obs);
  EXPECT_EQ(t.next_obs, s.next_obs);
  EXPECT_EQ(t.reward, s.reward);
  // Same sampling afterwards.
  Rng r1(3), r2(3);
  Batch x(a, 50), y(b, 50);
  a.Sample(50, r1, x.Out());
  b.Sample(50, r2, y.Out());
  EXPECT_EQ(x.tickets, y.tickets);
  EXPECT_EQ(x.obs, y.obs);
  // And the next insert continues the ring.
  EXPECT_EQ(InsertX(b, 1.0), 11u);
  ReplayBuffer c(Small(8, 3, 2));
  EXPECT_THROW(c.Import(s), InputError);
  ReplayBuffer::Snapshot broken = s;
  broken.sequence[2] += 2;
  EXPECT_THROW(b.Import(broken), InputError);
}

// SaveState writes straight from the slots what Export's snapshot holds,
// field by field as RecordWriter::Vector writes them (the oracle below), in
// StateBytes() bytes, also when its arrays are longer than one part.
TEST(ReplayBuffer, SaveStateIsTheSnapshotsRecord) {
  for (const std::int64_t capacity : {std::int64_t{7}, std::int64_t{40000}}) {
    ReplayBuffer a(Small(capacity, 3, 2));
    for (int i = 0; i < capacity + capacity / 3; ++i) InsertX(a, 0.25 * i);
    const ReplayBuffer::Snapshot s = a.Export();
    RecordWriter oracle;
    oracle.I64(s.capacity);
    oracle.I32(s.obs_dim);
    oracle.I32(s.action_dim);
    oracle.U64(s.next_ticket);
    oracle.Vector(s.sequence);
    for (const std::vector<float>* v : {&s.obs, &s.action, &s.reward, &s.next_obs, &s.done})
      oracle.Vector(*v);
    const std::string state = a.SaveState();
    EXPECT_EQ(state, oracle.bytes()) << capacity;
    EXPECT_EQ(state.size(), a.StateBytes()) << capacity;
    ReplayBuffer b(Small(capacity, 3, 2));
    b.LoadState(state);
    EXPECT_EQ(b.SaveState(), state) << capacity;
  }
}

// The optional cost field: kept per transition, sampled with its row, in the
// snapshot and the state (after the five fields); a buffer without it saves
// exactly the five, and states of one kind do not load into the other.
TEST(ReplayBuffer, TheCostFieldTravelsWithItsTransition) {
  ReplayBufferOptions o = Small(6, 2, 1);
  o.cost = true;
  ReplayBuffer a(o);
  EXPECT_TRUE(a.has_cost());
  std::vector<double> obs(2), act(1), next(2);
  for (int k = 0; k < 9; ++k) {
    obs[0] = k;
    TransitionIn t;
    t.obs = obs.data();
    t.action = act.data();
    t.next_obs = next.data();
    t.reward = -k;
    t.cost = 0.125 * k;
    a.Insert(t);
  }
  Batch batch(a, 100);
  std::vector<float> cost(100, -1.0f);
  BatchOut out = batch.Out();
  out.cost = cost.data();
  Rng rng(2);
  ASSERT_TRUE(a.Sample(100, rng, out));
  for (int r = 0; r < 100; ++r) EXPECT_EQ(cost[r], 0.125f * batch.obs[r * 2]) << r;
  const ReplayBuffer::Snapshot s = a.Export();
  ASSERT_EQ(s.cost.size(), 6u);
  RecordWriter oracle;
  oracle.I64(s.capacity);
  oracle.I32(s.obs_dim);
  oracle.I32(s.action_dim);
  oracle.U64(s.next_ticket);
  oracle.Vector(s.sequence);
  for (const std::vector<float>* v : {&s.obs, &s.action, &s.reward, &s.next_obs, &s.done, &s.cost})
    oracle.Vector(*v);
  const std::string state = a.SaveState();
  EXPECT_EQ(state, oracle.bytes());
  EXPECT_EQ(state.size(), a.StateBytes());
  ReplayBuffer b(o);
  b.LoadState(state);
  EXPECT_EQ(b.Export().cost, s.cost);
  ReplayBuffer plain(Small(6, 2, 1));
  EXPECT_THROW(plain.LoadState(state), InputError);
  EXPECT_THROW(b.LoadState(plain.SaveState()), InputError);
}

TEST(ReplayBuffer, ClaimedTicketsStoredOutOfOrderGiveTheSequentialBuffer) {
  // The oracle: the same transitions inserted one by one. The claimed
  // batches (5 tickets, stored last first) lap the 12-slot ring twice.
  ReplayBuffer sequential(Small(12)), claimed(Small(12));
  for (int x = 0; x < 30; ++x) InsertX(sequential, x);
  for (int first = 0; first < 30; first += 5) {
    const std::uint64_t base = claimed.Claim(5);
    ASSERT_EQ(base, static_cast<std::uint64_t>(first));
    for (int k = 4; k >= 0; --k) {
      const std::uint64_t ticket = base + k;
      InsertX(claimed, first + k, &ticket);
    }
  }
  const ReplayBuffer::Snapshot a = sequential.Export(), b = claimed.Export();
  EXPECT_EQ(a.next_ticket, b.next_ticket);
  EXPECT_EQ(a.sequence, b.sequence);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.action, b.action);
  EXPECT_EQ(a.reward, b.reward);
  EXPECT_EQ(a.next_obs, b.next_obs);
  EXPECT_EQ(a.done, b.done);

  EXPECT_THROW(claimed.Claim(0), InputError);
  const std::uint64_t unclaimed = claimed.inserted();
  EXPECT_THROW(InsertX(claimed, 1, &unclaimed), InputError);
  EXPECT_EQ(claimed.inserted(), unclaimed);
}

TEST(ReplayBuffer, RejectsBadOptions) {
  EXPECT_THROW(ReplayBuffer(Small(0)), InputError);
  EXPECT_THROW(ReplayBuffer(Small(10, 0)), InputError);
  EXPECT_THROW(ReplayBuffer(Small(10, 1, 0)), InputError);
  EXPECT_EQ(ReplayBufferOptions{}.capacity, 30000);
}

// Pearson's chi-square of slot counts against the uniform distribution.
double ChiSquare(const std::vector<long>& counts) {
  long total = 0;
  for (long c : counts) total += c;
  const double expected = static_cast<double>(total) / counts.size();
  double chi2 = 0.0;
  for (long c : counts) chi2 += (c - expected) * (c - expected) / expected;
  return chi2;
}

// Accept at 6 standard deviations above the mean of chi-square(dof):
// p ~ 1e-9 for a correct sampler, so the test is not flaky (and the seed is
// fixed anyway); a sampler that misses a slot or doubles a few fails by far.
bool LooksUniform(const std::vector<long>& counts) {
  const double dof = counts.size() - 1.0;
  return ChiSquare(counts) < dof + 6.0 * std::sqrt(2.0 * dof);
}

TEST(ReplayBuffer, SampleIsUniformOverTheFilledSlotsChiSquare) {
  // Full buffer after wrapping (tickets 1500..2499 present).
  ReplayBuffer b(Small(1000, 1, 1));
  for (int k = 0; k < 2500; ++k) InsertX(b, k);
  Rng rng(2024);
  const int kBatch = 500, kBatches = 4000;  // 2e6 draws, 2000 per slot
  Batch batch(b, kBatch);
  std::vector<long> counts(1000, 0);
  for (int i = 0; i < kBatches; ++i) {
    ASSERT_TRUE(b.Sample(kBatch, rng, batch.Out()));
    for (int r = 0; r < kBatch; ++r) {
      ASSERT_GE(batch.tickets[r], 1500u);
      ASSERT_LT(batch.tickets[r], 2500u);
      ASSERT_EQ(batch.obs[r], static_cast<float>(batch.tickets[r]));
      ++counts[batch.tickets[r] % 1000];
    }
  }
  EXPECT_TRUE(LooksUniform(counts)) << "chi2 = " << ChiSquare(counts);

  // Partly filled: only the 300 inserted slots, uniformly.
  ReplayBuffer p(Small(1000, 1, 1));
  for (int k = 0; k < 300; ++k) InsertX(p, k);
  std::vector<long> part(300, 0);
  for (int i = 0; i < 1200; ++i) {
    ASSERT_TRUE(p.Sample(kBatch, rng, batch.Out()));
    for (int r = 0; r < kBatch; ++r) {
      ASSERT_LT(batch.tickets[r], 300u);
      ++part[batch.tickets[r]];
    }
  }
  EXPECT_TRUE(LooksUniform(part)) << "chi2 = " << ChiSquare(part);
}

TEST(ReplayBuffer, ChiSquareCriterionRejectsBrokenSamplers) {
  // The same criterion on three broken index samplers over 1000 slots.
  Rng rng(7);
  const long draws = 2000000;
  auto run = [&](const std::function<std::uint64_t()>& draw) {
    std::vector<long> counts(1000, 0);
    for (long i = 0; i < draws; ++i) ++counts[draw()];
    return counts;
  };
  // Off by one: never the last slot.
  EXPECT_FALSE(LooksUniform(run([&]() { return rng.UniformInt(999); })));
  // Modulo bias of a 10-bit draw: slots 0..23 twice as likely.
  EXPECT_FALSE(LooksUniform(run([&]() { return (rng() >> 54) % 1000; })));
  // A sampler favouring recent slots slightly (5 % of draws from the last 100).
  EXPECT_FALSE(LooksUniform(
      run([&]() { return rng.Uniform01() < 0.05 ? 900 + rng.UniformInt(100) : rng.UniformInt(1000); })));
  // And the correct one passes.
  EXPECT_TRUE(LooksUniform(run([&]() { return rng.UniformInt(1000); })));
}

}  // namespace
}  // namespace vvc::core
