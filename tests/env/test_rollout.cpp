// The rollout pool: synchronous rounds bit-identical across runs and thread
// counts, the paper's sequential algorithm with one environment, per-env
// trajectories under random day order, asynchronous mode with the rate
// limiter, and errors reported instead of escaping worker threads.
//
// "Across worker counts" means: for a fixed number of environments (each with
// its seed base_seed + id) and a fixed number of rounds, the replay buffer
// (every slot, every ticket) and the step records are bit-identical whatever
// the number of threads; and under DayOrder::kRandom environment e's own
// sequence of transitions is identical whatever the number of environments.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <set>
#include <stdexcept>
#include <thread>

#include "env_test_util.h"
#include "vvc/core/error.h"
#include "vvc/core/rate_limiter.h"
#include "vvc/core/replay_buffer.h"
#include "vvc/grid/rollout.h"

namespace vvc::grid {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

core::ReplayBufferOptions BufferFor(const Environment& env, std::int64_t capacity) {
  core::ReplayBufferOptions o;
  o.capacity = capacity;
  o.obs_dim = env.StateDim();
  o.action_dim = env.ActionDim();
  return o;
}

Environment MakeEnv(int days = 3, int episode_steps = 96, const std::string& feeder = "ieee33") {
  const Network net = BuiltinFeeder(feeder);
  EnvironmentOptions o;
  o.episode_steps = episode_steps;
  return Environment(net, test::NoisyScenario(net, days, 21), o);
}

struct SyncRun {
  core::ReplayBuffer::Snapshot snapshot;
  std::vector<StepRecord> records;
};

SyncRun RunSync(const Environment& proto, int envs, int threads, int rounds, DayOrder order) {
  core::ReplayBuffer buffer(BufferFor(proto, 4096));
  UniformRandomActions policy;
  RolloutOptions o;
  o.num_envs = envs;
  o.num_threads = threads;
  o.base_seed = 1000;
  o.day_order = order;
  RolloutPool pool(proto, policy, buffer, o);
  SyncRun run;
  std::vector<StepRecord> round;
  for (int r = 0; r < rounds; ++r) {
    const RolloutResult res = pool.RunRound(seconds(120), &round);
    EXPECT_TRUE(res.ok()) << res.error;
    run.records.insert(run.records.end(), round.begin(), round.end());
  }
  run.snapshot = buffer.Export();
  return run;
}

void ExpectSameRuns(const SyncRun& a, const SyncRun& b) {
  EXPECT_EQ(a.snapshot.next_ticket, b.snapshot.next_ticket);
  EXPECT_EQ(a.snapshot.sequence, b.snapshot.sequence);
  EXPECT_EQ(a.snapshot.obs, b.snapshot.obs);
  EXPECT_EQ(a.snapshot.action, b.snapshot.action);
  EXPECT_EQ(a.snapshot.reward, b.snapshot.reward);
  EXPECT_EQ(a.snapshot.next_obs, b.snapshot.next_obs);
  EXPECT_EQ(a.snapshot.done, b.snapshot.done);
  ASSERT_EQ(a.records.size(), b.records.size());
  for (size_t i = 0; i < a.records.size(); ++i) {
    EXPECT_EQ(a.records[i].env_id, b.records[i].env_id);
    EXPECT_EQ(a.records[i].ticket, b.records[i].ticket);
    EXPECT_EQ(a.records[i].info.step, b.records[i].info.step);
    EXPECT_EQ(a.records[i].info.reward, b.records[i].info.reward);  // bit for bit
    EXPECT_EQ(a.records[i].info.loss_mw, b.records[i].info.loss_mw);
    EXPECT_EQ(a.records[i].info.done, b.records[i].info.done);
  }
}

TEST(RolloutSync, BitIdenticalAcrossRunsAndThreadCounts) {
  // 4 environments, short episodes (24 steps) over 3 days so that resets and
  // continuations both happen within the 60 rounds.
  const Environment proto = MakeEnv(/*days=*/3, /*episode_steps=*/24);
  const SyncRun one = RunSync(proto, 4, 1, 60, DayOrder::kStrided);
  const SyncRun two = RunSync(proto, 4, 2, 60, DayOrder::kStrided);
  const SyncRun four = RunSync(proto, 4, 4, 60, DayOrder::kStrided);
  const SyncRun two_again = RunSync(proto, 4, 2, 60, DayOrder::kStrided);
  ExpectSameRuns(one, two);
  ExpectSameRuns(one, four);
  ExpectSameRuns(two, two_again);
  // Tickets follow environment order within a round.
  for (size_t i = 0; i < one.records.size(); ++i) {
    EXPECT_EQ(one.records[i].ticket, i);
    EXPECT_EQ(one.records[i].env_id, static_cast<int>(i % 4));
  }
  // Environments start on days 0, 1, 2, 0 (strided over 3 days).
  EXPECT_EQ(one.records[0].info.step, 0);
  EXPECT_EQ(one.records[1].info.step, 96);
  EXPECT_EQ(one.records[2].info.step, 192);
  EXPECT_EQ(one.records[3].info.step, 0);
  // After its first 24-step episode environment 1 starts its second episode
  // on day (1 + 4) mod 3 = 2: a Reset to step 192.
  EXPECT_TRUE(one.records[23 * 4 + 1].info.done);
  EXPECT_EQ(one.records[24 * 4 + 1].info.step, 192);
}

TEST(RolloutSync, OneEnvironmentIsThePapersSequentialAlgorithm) {
  // Rounds with one environment against a hand-written loop: observe, act,
  // step, store. Strided days with one environment are consecutive, so the
  // trajectory runs straight through the day boundary without a Reset.
  const Environment proto = MakeEnv(/*days=*/2);
  const int kSteps = 130;
  const SyncRun pooled = RunSync(proto, 1, 1, kSteps, DayOrder::kStrided);

  core::ReplayBuffer buffer(BufferFor(proto, 4096));
  Environment env = proto.Clone();
  env.Reset(0);
  core::Rng rng(1000);
  UniformRandomActions policy;
  std::vector<double> obs(env.StateDim()), stored(4), applied(4), eval(4);
  for (int k = 0; k < kSteps; ++k) {
    obs = env.state();
    ActInput in{0, env.step(), obs.data(), nullptr, &env.action_map()};
    ActOutput out{stored.data(), applied.data(), eval.data(), false};
    policy.Act(in, out, rng);
    const StepInfo info = env.StepMvar(applied.data());
    EXPECT_EQ(info.reward, pooled.records[k].info.reward);
    buffer.Insert(core::TransitionIn{obs.data(), stored.data(), info.reward, env.state().data(), info.done});
  }
  SyncRun hand;
  hand.snapshot = buffer.Export();
  hand.records = pooled.records;
  ExpectSameRuns(pooled, hand);
  // Continuity: each transition's next state is the next transition's state,
  // also from step 95 to step 96 (the day boundary).
  const int d = proto.StateDim();
  for (int k = 0; k + 1 < kSteps; ++k) {
    for (int j = 0; j < d; ++j) {
      ASSERT_EQ(pooled.snapshot.next_obs[k * d + j], pooled.snapshot.obs[(k + 1) * d + j]) << k;
    }
  }
  EXPECT_TRUE(pooled.records[95].info.done);
  EXPECT_EQ(pooled.records[96].info.step, 96);
}

TEST(RolloutSync, RandomDayOrderTrajectoryDoesNotDependOnTheNumberOfEnvironments) {
  const Environment proto = MakeEnv(/*days=*/5, /*episode_steps=*/10);
  const int kRounds = 45;
  const SyncRun two = RunSync(proto, 2, 2, kRounds, DayOrder::kRandom);
  const SyncRun three = RunSync(proto, 3, 2, kRounds, DayOrder::kRandom);
  const int d = proto.StateDim(), m = proto.ActionDim();
  for (int e = 0; e < 2; ++e) {
    for (int r = 0; r < kRounds; ++r) {
      const size_t a = static_cast<size_t>(r) * 2 + e, b = static_cast<size_t>(r) * 3 + e;
      ASSERT_EQ(two.records[a].info.step, three.records[b].info.step) << "env " << e << " round " << r;
      ASSERT_EQ(two.records[a].info.reward, three.records[b].info.reward);
      for (int j = 0; j < d; ++j) ASSERT_EQ(two.snapshot.obs[a * d + j], three.snapshot.obs[b * d + j]);
      for (int j = 0; j < m; ++j) ASSERT_EQ(two.snapshot.action[a * m + j], three.snapshot.action[b * m + j]);
    }
  }
  // Random order did visit more than one start day.
  std::set<int> starts;
  for (int r = 0; r < kRounds; r += 10) starts.insert(two.records[r * 2].info.step / 96);
  EXPECT_GT(starts.size(), 1u);
}

// Applies the reference action and asks for an evaluation of half of it.
class ReferencePolicy : public ActionSource {
 public:
  void Act(const ActInput& in, ActOutput& out, core::Rng&) override {
    if (in.reference_mvar == nullptr) throw std::runtime_error("no reference action");
    const int m = in.action_map->size();
    for (int j = 0; j < m; ++j) {
      out.applied_mvar[j] = in.reference_mvar[j];
      out.eval_mvar[j] = 0.5 * in.reference_mvar[j];
    }
    in.action_map->MvarToPre(out.applied_mvar, out.stored_action);
    out.evaluate = true;
  }
};

TEST(RolloutSync, ReferenceActionsAndEvaluationReachThePolicyAndRecords) {
  Environment proto = MakeEnv(/*days=*/1);
  auto table = std::make_shared<ReferenceActions>();
  table->num_steps = 96;
  table->num_devices = 4;
  for (int t = 0; t < 96; ++t) {
    for (int d = 0; d < 4; ++d) table->q_mvar.push_back(std::sin(0.1 * t + d));
  }
  proto.SetReferenceActions(table);
  core::ReplayBuffer buffer(BufferFor(proto, 256));
  ReferencePolicy policy;
  RolloutOptions o;
  o.num_envs = 2;
  o.num_threads = 2;
  RolloutPool pool(proto, policy, buffer, o);
  std::vector<StepRecord> records;
  for (int r = 0; r < 5; ++r) {
    Environment probe = pool.env(1).Clone();
    ASSERT_TRUE(pool.RunRound(seconds(60), &records).ok());
    const StepRecord& rec = records[1];
    const int t = rec.info.step;
    EXPECT_EQ(t, r);
    ASSERT_TRUE(rec.evaluated);
    EXPECT_EQ(rec.eval.step, t);
    std::vector<double> half(4);
    for (int d = 0; d < 4; ++d) half[d] = 0.5 * proto.ReferenceAction(t)[d];
    EXPECT_NEAR(rec.eval.reward, probe.Evaluate(half.data()).reward, 1e-7);
    // The buffer holds the pre-action of the reference action.
    std::vector<float> o1(proto.StateDim()), a1(4), r1(1), n1(proto.StateDim()), d1(1);
    core::BatchOut one{o1.data(), a1.data(), r1.data(), n1.data(), d1.data(), nullptr};
    ASSERT_TRUE(buffer.Read(rec.ticket, one));
    double pre[4];
    proto.action_map().MvarToPre(proto.ReferenceAction(t), pre);
    for (int d = 0; d < 4; ++d) EXPECT_EQ(a1[d], static_cast<float>(pre[d]));
  }
}

// Throws from one environment on its n-th call.
class FailingPolicy : public ActionSource {
 public:
  FailingPolicy(int env, int call) : env_(env), call_(call), calls_(8, 0) {}
  void Act(const ActInput& in, ActOutput& out, core::Rng& rng) override {
    if (in.env_id == env_ && ++calls_[in.env_id] == call_) throw std::runtime_error("policy exploded");
    UniformRandomActions().Act(in, out, rng);
  }

 private:
  int env_, call_;
  std::vector<int> calls_;  // one counter per environment: no two threads share one
};

TEST(RolloutErrors, AnExceptionInAWorkerIsReportedAndStopsThePool) {
  const Environment proto = MakeEnv(/*days=*/1);
  core::ReplayBuffer buffer(BufferFor(proto, 256));
  FailingPolicy policy(/*env=*/1, /*call=*/3);
  RolloutOptions o;
  o.num_envs = 3;
  o.num_threads = 2;
  RolloutPool pool(proto, policy, buffer, o);
  EXPECT_TRUE(pool.RunRound(seconds(60)).ok());
  EXPECT_TRUE(pool.RunRound(seconds(60)).ok());
  EXPECT_EQ(buffer.inserted(), 6u);
  const RolloutResult bad = pool.RunRound(seconds(60));
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.error.find("environment 1: policy exploded"), std::string::npos) << bad.error;
  EXPECT_EQ(buffer.inserted(), 6u);  // nothing of the failed round
  EXPECT_EQ(pool.RunRound(seconds(60)).error, bad.error);
  EXPECT_FALSE(pool.StartAsync(nullptr).ok());

  // Asynchronous mode: the error ends the run and is reported.
  core::ReplayBuffer buffer2(BufferFor(proto, 256));
  FailingPolicy policy2(/*env=*/0, /*call=*/40);
  RolloutPool pool2(proto, policy2, buffer2, o);
  ASSERT_TRUE(pool2.StartAsync(nullptr).ok());
  const RolloutResult done = pool2.WaitAsync(seconds(120));
  EXPECT_NE(done.error.find("environment 0: policy exploded"), std::string::npos) << done.error;
  EXPECT_FALSE(pool2.async_running());
}

// Blocks every call until released.
class StuckPolicy : public ActionSource {
 public:
  std::atomic<bool> release{false};
  void Act(const ActInput& in, ActOutput& out, core::Rng& rng) override {
    while (!release.load()) std::this_thread::yield();
    UniformRandomActions().Act(in, out, rng);
  }
};

TEST(RolloutErrors, ARoundPastItsTimeoutFailsThePool) {
  const Environment proto = MakeEnv(/*days=*/1);
  core::ReplayBuffer buffer(BufferFor(proto, 64));
  StuckPolicy policy;
  RolloutOptions o;
  o.num_envs = 2;
  o.num_threads = 2;
  RolloutPool pool(proto, policy, buffer, o);
  const RolloutResult r = pool.RunRound(milliseconds(10));
  EXPECT_EQ(r.wait, core::WaitStatus::kTimeout);
  EXPECT_NE(r.error.find("timeout"), std::string::npos) << r.error;
  policy.release.store(true);
  EXPECT_FALSE(pool.RunRound(seconds(60)).ok());
  EXPECT_EQ(buffer.inserted(), 0u);
  pool.Close();  // joins once the stuck round has returned
}

TEST(RolloutAsync, MaxStepsIsExact) {
  const Environment proto = MakeEnv(/*days=*/2);
  core::ReplayBuffer buffer(BufferFor(proto, 1000));
  UniformRandomActions policy;
  RolloutOptions o;
  o.num_envs = 3;
  o.num_threads = 2;
  RolloutPool pool(proto, policy, buffer, o);
  ASSERT_TRUE(pool.StartAsync(nullptr, 333).ok());
  const RolloutResult r = pool.WaitAsync(seconds(120));
  EXPECT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(pool.counters().steps, 333);
  EXPECT_EQ(buffer.inserted(), 333u);
  EXPECT_EQ(pool.counters().pf_failures, 0);
  // Synchronous rounds work again afterwards.
  EXPECT_TRUE(pool.RunRound(seconds(60)).ok());
  EXPECT_EQ(buffer.inserted(), 336u);
}

TEST(RolloutAsync, RateLimiterFixesSamplesPerInsert) {
  const Environment proto = MakeEnv(/*days=*/2);
  core::ReplayBuffer buffer(BufferFor(proto, 2000));
  UniformRandomActions policy;
  RolloutOptions o;
  o.num_envs = 3;
  o.num_threads = 2;
  o.poll_interval = milliseconds(5);
  RolloutPool pool(proto, policy, buffer, o);
  const double spi = 2.0;
  core::RateLimiter limiter(core::RateLimiterOptions::FromRatio(spi, /*min_size=*/20, /*error_buffer=*/4.0));
  ASSERT_TRUE(pool.StartAsync(&limiter).ok());
  // The learner: 400 admitted samples (each a batch of 8 transitions).
  const int d = proto.StateDim();
  std::vector<float> obs(8 * d), act(8 * 4), rew(8), next(8 * d), done(8);
  core::BatchOut out{obs.data(), act.data(), rew.data(), next.data(), done.data(), nullptr};
  core::Rng rng(5);
  int samples = 0;
  bool finite = true;
  while (samples < 400) {
    if (limiter.AwaitSample(1, milliseconds(100)) != core::WaitStatus::kOk) continue;
    ASSERT_TRUE(buffer.Sample(8, rng, out));
    for (float v : obs) finite = finite && std::isfinite(v);
    ++samples;
  }
  // With nobody sampling the workers block in AwaitInsert; stopping wakes them.
  const RolloutResult stopped = pool.StopAsync(seconds(120));
  EXPECT_TRUE(stopped.ok()) << stopped.error;
  EXPECT_TRUE(finite);
  const double inserts = static_cast<double>(limiter.inserts());
  EXPECT_EQ(buffer.inserted(), static_cast<std::uint64_t>(limiter.inserts()));
  // I * spi - S stays in [min_diff, max_diff] = [36, 44]: I in [218, 222].
  EXPECT_GE(inserts * spi - samples, 36.0 - 1e-9);
  EXPECT_LE(inserts * spi - samples, 44.0 + 1e-9);
  EXPECT_GE(pool.counters().steps, limiter.inserts());
  EXPECT_LE(pool.counters().steps, limiter.inserts() + pool.num_envs());
}

TEST(RolloutAsync, CloseStopsBlockedWorkers) {
  const Environment proto = MakeEnv(/*days=*/1);
  core::ReplayBuffer buffer(BufferFor(proto, 100));
  UniformRandomActions policy;
  RolloutOptions o;
  o.num_envs = 2;
  o.num_threads = 2;
  RolloutPool pool(proto, policy, buffer, o);
  core::RateLimiter limiter(core::RateLimiterOptions::FromRatio(1.0, 10, 2.0));
  ASSERT_TRUE(pool.StartAsync(&limiter).ok());
  while (limiter.inserts() < 12) std::this_thread::yield();  // the window is full: workers block
  limiter.Close();  // wakes them with kClosed: they stop by themselves
  const RolloutResult r = pool.WaitAsync(seconds(120));
  EXPECT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(buffer.inserted(), 12u);
  pool.Close();
  EXPECT_FALSE(pool.RunRound(seconds(1)).ok());
}

TEST(RolloutOptions, RejectsBadConfiguration) {
  const Environment proto = MakeEnv(/*days=*/2);
  core::ReplayBuffer buffer(BufferFor(proto, 100));
  UniformRandomActions policy;
  RolloutOptions o;
  o.num_envs = 2;
  o.num_threads = 3;
  EXPECT_THROW(RolloutPool(proto, policy, buffer, o), core::InputError);
  o.num_threads = 1;
  o.days = DayRange{1, 2};  // days 1..2 of a 2-day scenario
  EXPECT_THROW(RolloutPool(proto, policy, buffer, o), core::InputError);
  o.days = DayRange{};
  core::ReplayBufferOptions wrong = BufferFor(proto, 100);
  wrong.obs_dim += 1;
  core::ReplayBuffer other(wrong);
  EXPECT_THROW(RolloutPool(proto, policy, other, o), core::InputError);
}

}  // namespace
}  // namespace vvc::grid
