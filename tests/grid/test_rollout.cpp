// The rollout pool (EnvPool style: the caller acts on the batch of states):
// rounds bit-identical across runs and thread counts, the paper's sequential
// algorithm with one environment, per-env trajectories under random day
// order, evaluation records, and errors reported instead of escaping worker
// threads.
//
// "Across worker counts" means: for a fixed number of environments (each with
// its seed base_seed + id) and a fixed number of rounds, the replay buffer
// (every slot, every ticket) and the step records are bit-identical whatever
// the number of threads; and under DayOrder::kRandom environment e's own
// sequence of transitions is identical whatever the number of environments.
// The actions here come from a caller-side policy of the states (random
// streams per environment plus a state-dependent term), so a pool that mixed
// up states or rows would show.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "env_test_util.h"
#include "vvc/core/error.h"
#include "vvc/core/replay_buffer.h"
#include "vvc/core/rng.h"
#include "vvc/grid/rollout.h"

namespace vvc::grid {
namespace {

using std::chrono::nanoseconds;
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
  o.normalize_state = false;  // the hand-written policy below reads raw voltages
  o.episode_steps = episode_steps;
  return Environment(net, test::NoisyScenario(net, days, 21), o);
}

// The paper's linear map of a pre-action onto the device bounds (the test's
// own copy: the oracle).
void Linear(const Environment& env, const double* pre, double* mvar) {
  for (int d = 0; d < env.ActionDim(); ++d) {
    const double lo = env.action_low_mvar()[d], hi = env.action_high_mvar()[d];
    mvar[d] = std::clamp(0.5 * (hi - lo) * pre[d] + 0.5 * (hi + lo), lo, hi);
  }
}

// A caller-side policy: environment e's pre-action is a draw from its own
// stream Rng(1000 + e), nudged by its state's first voltage.
class CallerPolicy {
 public:
  CallerPolicy(const Environment& proto, int envs) : m_(proto.ActionDim()), n_(proto.BusCount()) {
    for (int e = 0; e < envs; ++e) rngs_.emplace_back(1000 + e);
    pre_.resize(static_cast<size_t>(envs) * m_);
    mvar_.resize(pre_.size());
  }
  ActionBatch Act(const RolloutPool& pool, const Environment& proto) {
    const std::vector<double>& states = pool.states();
    const int dim = pool.state_dim();
    for (int e = 0; e < pool.num_envs(); ++e) {
      const double v = states[static_cast<size_t>(e) * dim + 2 * n_ + 5];
      for (int d = 0; d < m_; ++d) {
        double& p = pre_[static_cast<size_t>(e) * m_ + d];
        p = std::clamp(0.8 * rngs_[e].Uniform(-1.0, 1.0) + 2.0 * (v - 1.0), -1.0, 1.0);
      }
      Linear(proto, &pre_[static_cast<size_t>(e) * m_], &mvar_[static_cast<size_t>(e) * m_]);
    }
    return ActionBatch{pre_.data(), mvar_.data(), nullptr};
  }

 private:
  int m_, n_;
  std::vector<core::Rng> rngs_;
  std::vector<double> pre_, mvar_;
};

struct SyncRun {
  core::ReplayBuffer::Snapshot snapshot;
  std::vector<StepRecord> records;
};

SyncRun RunSync(const Environment& proto, int envs, int threads, int rounds, DayOrder order) {
  core::ReplayBuffer buffer(BufferFor(proto, 4096));
  CallerPolicy policy(proto, envs);
  RolloutOptions o;
  o.num_envs = envs;
  o.num_threads = threads;
  o.base_seed = 1000;
  o.day_order = order;
  RolloutPool pool(proto, &buffer, o);
  SyncRun run;
  std::vector<StepRecord> round;
  for (int r = 0; r < rounds; ++r) {
    const RolloutResult res = pool.RunRound(policy.Act(pool, proto), seconds(120), &round);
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
  const int n = env.BusCount();
  std::vector<double> obs(env.StateDim()), stored(4), applied(4);
  for (int k = 0; k < kSteps; ++k) {
    obs = env.state();
    for (int d = 0; d < 4; ++d) {
      stored[d] = std::clamp(0.8 * rng.Uniform(-1.0, 1.0) + 2.0 * (obs[2 * n + 5] - 1.0), -1.0, 1.0);
    }
    Linear(env, stored.data(), applied.data());
    const StepInfo info = env.Step(applied.data());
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

// The evaluation action reaches Environment::Evaluate on the state acted on,
// before the step, and the stored row is the caller's.
TEST(RolloutSync, EvaluationAndStoredActionsReachTheRecordsAndTheBuffer) {
  const Environment proto = MakeEnv(/*days=*/1);
  core::ReplayBuffer buffer(BufferFor(proto, 256));
  RolloutOptions o;
  o.num_envs = 2;
  o.num_threads = 2;
  RolloutPool pool(proto, &buffer, o);
  std::vector<StepRecord> records;
  for (int r = 0; r < 5; ++r) {
    Environment probe = pool.env(1).Clone();
    std::vector<double> stored(8), applied(8), eval(8);
    for (int i = 0; i < 8; ++i) {
      applied[i] = std::sin(0.1 * r + i);
      eval[i] = 0.5 * applied[i];
      stored[i] = 0.25 * i - 0.9;
    }
    ASSERT_EQ(pool.state_steps()[1], r);
    ASSERT_TRUE(
        pool.RunRound(ActionBatch{stored.data(), applied.data(), eval.data()}, seconds(60), &records).ok());
    const StepRecord& rec = records[1];
    EXPECT_EQ(rec.info.step, r);
    ASSERT_TRUE(rec.evaluated);
    EXPECT_EQ(rec.eval.step, r);
    EXPECT_NEAR(rec.eval.reward, probe.Evaluate(eval.data() + 4).reward, 1e-7);
    EXPECT_NEAR(rec.info.reward, probe.Step(applied.data() + 4).reward, 1e-7);
    std::vector<float> o1(proto.StateDim()), a1(4), r1(1), n1(proto.StateDim()), d1(1);
    core::BatchOut one{o1.data(), a1.data(), r1.data(), n1.data(), d1.data(), nullptr};
    ASSERT_TRUE(buffer.Read(rec.ticket, one));
    for (int d = 0; d < 4; ++d) EXPECT_EQ(a1[d], static_cast<float>(stored[4 + d]));
    // The next round's states are the environments' states after the step.
    for (int j = 0; j < proto.StateDim(); ++j) {
      ASSERT_EQ(pool.states()[proto.StateDim() + j], pool.env(1).state()[j]);
    }
  }
  // Without a buffer nothing is stored, and rounds still run.
  RolloutPool bufferless(proto, nullptr, o);
  std::vector<double> zeros(8, 0.0);
  EXPECT_TRUE(
      bufferless.RunRound(ActionBatch{zeros.data(), zeros.data(), nullptr}, seconds(60), &records).ok());
  EXPECT_FALSE(records[0].evaluated);
  EXPECT_EQ(bufferless.counters().steps, 2);
}

TEST(RolloutErrors, AnExceptionInAWorkerIsReportedAndStopsThePool) {
  const Environment proto = MakeEnv(/*days=*/1);
  core::ReplayBuffer buffer(BufferFor(proto, 256));
  RolloutOptions o;
  o.num_envs = 3;
  o.num_threads = 2;
  RolloutPool pool(proto, &buffer, o);
  std::vector<double> good(12, 0.1);
  EXPECT_TRUE(pool.RunRound(ActionBatch{good.data(), good.data(), nullptr}, seconds(60)).ok());
  EXPECT_TRUE(pool.RunRound(ActionBatch{good.data(), good.data(), nullptr}, seconds(60)).ok());
  EXPECT_EQ(buffer.inserted(), 6u);
  std::vector<double> bad_row = good;
  bad_row[4 + 2] = NAN;  // environment 1, device 2
  const RolloutResult bad = pool.RunRound(ActionBatch{good.data(), bad_row.data(), nullptr}, seconds(60));
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.error.find("environment 1: environment: non-finite action for device 2"), std::string::npos)
      << bad.error;
  EXPECT_EQ(buffer.inserted(), 6u);  // nothing of the failed round
  EXPECT_EQ(pool.RunRound(ActionBatch{good.data(), good.data(), nullptr}, seconds(60)).error, bad.error);

  // A non-finite action to store is refused before the environment steps.
  RolloutPool pool2(proto, &buffer, o);
  std::vector<double> bad_stored = good;
  bad_stored[0] = INFINITY;
  const RolloutResult bad2 =
      pool2.RunRound(ActionBatch{bad_stored.data(), good.data(), nullptr}, seconds(60));
  EXPECT_NE(bad2.error.find("environment 0: the policy returned a non-finite action"), std::string::npos)
      << bad2.error;
  EXPECT_EQ(pool2.env(0).step(), 0);
}

TEST(RolloutErrors, ARoundPastItsTimeoutFailsThePool) {
  // 32 118-bus environments take about a millisecond a round: far past 1 ns.
  // (A descheduled caller may still find a round finished: up to 5 tries.)
  const Environment proto = MakeEnv(/*days=*/1, /*episode_steps=*/96, "ieee118");
  core::ReplayBuffer buffer(BufferFor(proto, 1024));
  RolloutOptions o;
  o.num_envs = 32;
  o.num_threads = 2;
  RolloutPool pool(proto, &buffer, o);
  std::vector<double> zeros(static_cast<size_t>(32) * proto.ActionDim(), 0.0);
  const ActionBatch actions{zeros.data(), zeros.data(), nullptr};
  RolloutResult r;
  std::uint64_t stored_before = 0;
  for (int attempt = 0; attempt < 5 && r.wait != core::WaitStatus::kTimeout; ++attempt) {
    stored_before = buffer.inserted();
    r = pool.RunRound(actions, nanoseconds(1));
  }
  ASSERT_EQ(r.wait, core::WaitStatus::kTimeout);
  EXPECT_NE(r.error.find("timeout"), std::string::npos) << r.error;
  pool.Close();  // joins once the late round has returned
  EXPECT_FALSE(pool.RunRound(actions, seconds(60)).ok());
  EXPECT_EQ(buffer.inserted(), stored_before);  // nothing of the round that timed out
}

TEST(RolloutPool, SaveAndLoadContinueBitForBit) {
  const Environment proto = MakeEnv(/*days=*/3, /*episode_steps=*/24);
  RolloutOptions o;
  o.num_envs = 3;
  o.num_threads = 2;
  o.day_order = DayOrder::kRandom;
  CallerPolicy policy_a(proto, 3);
  RolloutPool a(proto, nullptr, o);
  std::vector<StepRecord> ra, rb;
  for (int r = 0; r < 30; ++r) ASSERT_TRUE(a.RunRound(policy_a.Act(a, proto), seconds(60)).ok());
  RolloutPool c(proto, nullptr, o);
  c.LoadState(a.SaveState());
  EXPECT_EQ(c.states(), a.states());
  EXPECT_EQ(c.state_steps(), a.state_steps());
  for (int r = 0; r < 40; ++r) {  // episodes end and restart on random days meanwhile
    const ActionBatch actions = policy_a.Act(a, proto);
    ASSERT_TRUE(a.RunRound(actions, seconds(60), &ra).ok());
    ASSERT_TRUE(c.RunRound(actions, seconds(60), &rb).ok());
    for (int e = 0; e < 3; ++e) {
      ASSERT_EQ(ra[e].info.step, rb[e].info.step);
      ASSERT_EQ(ra[e].info.reward, rb[e].info.reward);
    }
  }
  EXPECT_EQ(c.counters().steps, a.counters().steps);
  EXPECT_THROW(c.LoadState(a.SaveState().substr(10)), core::InputError);
  RolloutOptions two = o;
  two.num_envs = 2;
  RolloutPool d(proto, nullptr, two);
  EXPECT_THROW(d.LoadState(a.SaveState()), core::InputError);
}

// next_state(e) is the transition's s_{t+1} (the buffer's next_obs), also
// when the step ended an episode and the environment was Reset for its next
// one; StartNextEpisodes Resets every environment at its schedule's next day.
TEST(RolloutPool, NextStatesAndStartNextEpisodes) {
  const Environment proto = MakeEnv(/*days=*/3, /*episode_steps=*/4);
  core::ReplayBuffer buffer(BufferFor(proto, 256));
  RolloutOptions o;
  o.num_envs = 2;
  o.num_threads = 2;
  CallerPolicy policy(proto, 2);
  RolloutPool pool(proto, &buffer, o);
  const int d = proto.StateDim();
  for (int e = 0; e < 2; ++e) {
    for (int j = 0; j < d; ++j) ASSERT_EQ(pool.next_state(e)[j], pool.states()[e * d + j]);
  }
  std::vector<StepRecord> records;
  bool reset_seen = false;
  for (int r = 0; r < 8; ++r) {
    ASSERT_TRUE(pool.RunRound(policy.Act(pool, proto), seconds(60), &records).ok());
    for (int e = 0; e < 2; ++e) {
      std::vector<float> o1(d), a1(4), r1(1), n1(d), d1(1);
      core::BatchOut one{o1.data(), a1.data(), r1.data(), n1.data(), d1.data(), nullptr};
      ASSERT_TRUE(buffer.Read(records[e].ticket, one));
      for (int j = 0; j < d; ++j) ASSERT_EQ(n1[j], static_cast<float>(pool.next_state(e)[j]));
      // Environment 0 runs days 0, 2, 1: its episodes never continue.
      if (records[e].info.done && e == 0) {
        reset_seen = true;
        EXPECT_NE(pool.state_steps()[0], records[0].info.step + 1);
      }
    }
  }
  EXPECT_TRUE(reset_seen);
  // Episodes so far: environment 0 started days 0, 2, 1 (strided by 2 over 3
  // days); its fourth starts on day 0, environment 1's (1 + 3 * 2) mod 3 = 1.
  pool.StartNextEpisodes();
  EXPECT_EQ(pool.state_steps()[0], 0);
  EXPECT_EQ(pool.state_steps()[1], 96);
  for (int j = 0; j < d; ++j) ASSERT_EQ(pool.next_state(1)[j], pool.states()[d + j]);

  core::Rng rng(5, /*stream=*/1);
  EXPECT_EQ(EpisodeStartStep(DayRange{2, 3}, DayOrder::kStrided, /*env_id=*/1, /*num_envs=*/2,
                             /*episode=*/1, rng),
            (2 + (1 + 2) % 3) * 96);
  for (int k = 0; k < 50; ++k) {
    const int start = EpisodeStartStep(DayRange{2, 3}, DayOrder::kRandom, 0, 1, k, rng);
    EXPECT_TRUE(start == 192 || start == 288 || start == 384) << start;
  }
}

TEST(RolloutOptions, RejectsBadConfiguration) {
  const Environment proto = MakeEnv(/*days=*/2);
  core::ReplayBuffer buffer(BufferFor(proto, 100));
  RolloutOptions o;
  o.num_envs = 2;
  o.num_threads = 3;
  EXPECT_THROW(RolloutPool(proto, &buffer, o), core::InputError);
  o.num_threads = 1;
  o.days = DayRange{1, 2};  // days 1..2 of a 2-day scenario
  EXPECT_THROW(RolloutPool(proto, &buffer, o), core::InputError);
  o.days = DayRange{};
  core::ReplayBufferOptions wrong = BufferFor(proto, 100);
  wrong.obs_dim += 1;
  core::ReplayBuffer other(wrong);
  EXPECT_THROW(RolloutPool(proto, &other, o), core::InputError);
}

}  // namespace
}  // namespace vvc::grid
