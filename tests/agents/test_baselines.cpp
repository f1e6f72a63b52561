// The baselines beside a run (baselines.h), the fixed-policy evaluation
// (evaluation.h) and an exported policy loaded back (scripted_policy.h).
// Oracles: an MBO run's own steps (Step on the trajectory) against the
// baseline's Reset + Evaluate of the same step; a run with and without
// baselines, bit for bit; the learner's own action against its TorchScript
// file.
#include <gtest/gtest.h>
#include <torch/csrc/jit/api/module.h>
#include <torch/csrc/jit/serialization/import.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <unordered_map>
#include <vector>

#include "training_util.h"
#include "vvc/agents/baselines.h"
#include "vvc/agents/evaluation.h"
#include "vvc/agents/scripted_policy.h"
#include "vvc/agents/training.h"
#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"

namespace vvc::agents {
namespace {

using test::MakeEnv;
using test::Recorder;
using test::SmallOptions;

// Synthetic OPF tables (no Ipopt): smooth set-points per step, inside and
// (for `amplitude` > 2) partly outside the device bounds.
opf::ReferenceActions Table(const grid::Environment& env, double amplitude, double phase) {
  opf::ReferenceActions r;
  r.num_steps = env.scenario().num_steps;
  r.num_devices = env.ActionDim();
  for (int t = 0; t < r.num_steps; ++t) {
    for (int d = 0; d < r.num_devices; ++d) r.q_mvar.push_back(amplitude * std::sin(0.05 * t + d + phase));
    r.status.push_back(opf::OpfStatus::kOptimal);
  }
  return r;
}

// An MBO run steps its table along the trajectory; the baseline evaluates
// each step on its own. The two agree to the power flow's tolerance, and a
// day's baseline columns are the day's sums.
TEST(Baselines, AnMboRunsOwnStepsAreItsBaseline) {
  const grid::Environment env = MakeEnv(1);
  const opf::ReferenceActions accurate = Table(env, 2.5, 0.0), reference = Table(env, 1.0, 1.0);
  Recorder rec;
  Training(env, &accurate, SmallOptions(Method::kMbo, 96), BaselineActions{&accurate, &reference}).Run(&rec);
  ASSERT_EQ(rec.steps.size(), 96u);
  double wmbo_sum = 0;
  int wmbo_violated = 0;
  for (const TrainingStep& s : rec.steps) {
    // The power flow's 1e-8 pu tolerance, times c_v = 50 on the violation.
    EXPECT_NEAR(s.mbo.reward, s.train.reward, 1e-6 * std::fabs(s.train.reward)) << s.step;
    EXPECT_NEAR(s.mbo.loss_mw, s.train.loss_mw, 1e-7) << s.step;
    EXPECT_EQ(s.mbo.violated, s.train.violated) << s.step;
    EXPECT_EQ(s.mbo.step, s.step);
    wmbo_sum += s.wmbo.reward;
    wmbo_violated += s.wmbo.violated ? 1 : 0;
  }
  ASSERT_EQ(rec.days.size(), 1u);
  const TrainingDay& d = rec.days[0];
  EXPECT_NEAR(d.mbo_reward, d.test_reward, 1e-5);
  EXPECT_NEAR(d.mbo_loss_mw, d.test_loss_mw, 1e-5);
  EXPECT_EQ(d.mbo_violation_rate, d.test_violation_rate);
  EXPECT_DOUBLE_EQ(d.wmbo_reward, wmbo_sum);
  EXPECT_DOUBLE_EQ(d.wmbo_violation_rate, wmbo_violated / 96.0);
  EXPECT_GT(std::fabs(d.wmbo_reward - d.mbo_reward), 1e-3) << "two different tables";

  Recorder none;
  Training(env, &accurate, SmallOptions(Method::kMbo, 96)).Run(&none);
  EXPECT_TRUE(std::isnan(none.days[0].mbo_reward));
  EXPECT_TRUE(std::isnan(none.days[0].wmbo_violation_rate));
}

// Baselines only watch: the learner's run is the same bit for bit, and a
// run saved and loaded mid-day with them continues bit for bit.
TEST(Baselines, NeverChangeWhatARunLearnsAndSurviveSaveAndLoad) {
  const grid::Environment env = MakeEnv(2);
  const opf::ReferenceActions accurate = Table(env, 1.5, 0.0), reference = Table(env, 1.0, 1.0);
  const BaselineActions both{&accurate, &reference};
  Recorder plain, watched;
  Training(env, &reference, SmallOptions(Method::kWmSac, 240)).Run(&plain);
  Training(env, &reference, SmallOptions(Method::kWmSac, 240), both).Run(&watched);
  ASSERT_EQ(plain.steps.size(), watched.steps.size());
  for (size_t i = 0; i < plain.steps.size(); ++i) {
    ASSERT_EQ(plain.steps[i].train.reward, watched.steps[i].train.reward) << i;
    ASSERT_EQ(plain.steps[i].test.reward, watched.steps[i].test.reward) << i;
  }
  ASSERT_FALSE(plain.losses.empty());
  EXPECT_EQ(plain.losses, watched.losses);

  Recorder first, second;
  Training a(env, &reference, SmallOptions(Method::kWmSac, 240), both);
  int rounds = 0;
  a.Run(&first, [&rounds] { return rounds++ == 130; });  // mid-day 1
  Training b(env, &reference, SmallOptions(Method::kWmSac, 240), both);
  b.LoadState(a.SaveState());
  b.Run(&second);
  first.days.insert(first.days.end(), second.days.begin(), second.days.end());
  ASSERT_EQ(first.days.size(), watched.days.size());
  for (size_t i = 0; i < first.days.size(); ++i) {
    EXPECT_EQ(first.days[i].mbo_reward, watched.days[i].mbo_reward) << i;
    EXPECT_EQ(first.days[i].wmbo_loss_mw, watched.days[i].wmbo_loss_mw) << i;
    EXPECT_EQ(first.days[i].test_reward, watched.days[i].test_reward) << i;
  }
}

TEST(Baselines, ActionsThatDoNotFitAreInputErrors) {
  const grid::Environment env = MakeEnv(1);
  opf::ReferenceActions short_table = Table(env, 1.0, 0.0);
  short_table.num_steps -= 1;
  short_table.q_mvar.resize(short_table.q_mvar.size() - env.ActionDim());
  short_table.status.pop_back();
  EXPECT_THROW(BaselineEvaluator(env, short_table), core::InputError);
  BaselineEvaluator ok(env, Table(env, 1.0, 0.0));
  EXPECT_THROW(ok.At(96), core::InputError);
  EXPECT_THROW(ok.At(-1), core::InputError);
  EXPECT_NO_THROW(ok.At(95));
}

// The reference table as a fixed policy, stepped day by day, is its own
// baseline; rows carry the policy in both train and test columns.
TEST(Evaluation, TheReferencePolicyEvaluatesToItsBaseline) {
  const grid::Environment env = MakeEnv(3);
  const opf::ReferenceActions accurate = Table(env, 2.5, 0.0);
  const ReferenceTable table =
      ReferenceTable::FromOpf(accurate, env.action_low_mvar(), env.action_high_mvar());
  EvaluationOptions o;
  o.days = grid::DayRange{1, 2};
  o.baselines.mbo = &accurate;
  int calls = 0;
  const std::vector<TrainingDay> days = EvaluateDays(
      env,
      [&](const grid::Environment& e, double* q) {
        ++calls;
        const double* row = table.Row(e.step());
        std::copy(row, row + e.ActionDim(), q);
      },
      o);
  EXPECT_EQ(calls, 2 * 96);
  ASSERT_EQ(days.size(), 2u);
  for (const TrainingDay& d : days) {
    EXPECT_EQ(d.steps, 96);
    EXPECT_NEAR(d.test_reward, d.mbo_reward, 1e-5);
    EXPECT_EQ(d.train_reward, d.test_reward);
    EXPECT_TRUE(std::isnan(d.critic_loss));
    EXPECT_TRUE(std::isnan(d.wmbo_reward));
  }
  // Another policy is worse than the OPF's optimum of its own model.
  const std::vector<TrainingDay> idle = EvaluateDays(
      env, [](const grid::Environment& e, double* q) { std::fill(q, q + e.ActionDim(), 0.0); }, o);
  EXPECT_NE(idle[0].test_reward, days[0].test_reward);

  o.days = grid::DayRange{2, 2};
  EXPECT_THROW(EvaluateDays(
                   env, [](const grid::Environment&, double*) {}, o),
               core::InputError);
  o.days = grid::DayRange{0, 1};
  EXPECT_THROW(EvaluateDays(
                   env, [](const grid::Environment& e, double* q) { q[0] = NAN; }, o),
               core::InputError);
}

// policy.pt, loaded back, acts as the learner and its map do on the same
// state: the file takes the physical state and normalises it itself.
TEST(ScriptedPolicy, ActsAsTheLearnerThatExportedIt) {
  const grid::Environment env = MakeEnv(2);
  const grid::Environment raw_env = MakeEnv(2, /*normalize=*/false);
  const opf::ReferenceActions reference = Table(env, 1.0, 1.0);
  Training training(env, &reference, SmallOptions(Method::kWmSac, 150));
  training.Run();
  const std::string path = (std::filesystem::temp_directory_path() / "vvc_scripted_policy_test.pt").string();
  training.ExportPolicy(path);
  const ScriptedPolicy policy = ScriptedPolicy::Load(path);
  std::filesystem::remove(path);
  EXPECT_EQ(policy.state_dim(), env.StateDim());
  EXPECT_EQ(policy.action_dim(), env.ActionDim());
  EXPECT_TRUE(policy.residual());
  EXPECT_EQ(policy.learner(), "sac");

  // Act is not const (it uses the learner's scratch buffers); the training is done.
  Learner& learner = const_cast<Learner&>(*training.learner());
  grid::Environment normalised = env.Clone(), physical = raw_env.Clone();
  const int m = env.ActionDim();
  std::vector<double> pre(m), expected(m), got(m);
  for (int t : {0, 17, 95, 130}) {
    normalised.Reset(t);
    physical.Reset(t);
    learner.Act(1, normalised.state().data(), /*deterministic=*/true, pre.data());
    training.policy().Compose(1, &t, pre.data(), expected.data());
    policy.Act(physical.state().data(), training.policy().reference()->Row(t), got.data());
    for (int d = 0; d < m; ++d) EXPECT_NEAR(got[d], expected[d], 1e-5) << t << " " << d;
  }

  EXPECT_THROW(ScriptedPolicy::Load(path), core::IoError);  // gone
  const std::string junk = path + ".junk";
  std::ofstream(junk) << "not a policy";
  EXPECT_THROW(ScriptedPolicy::Load(junk), core::InputError);
  std::filesystem::remove(junk);
}

// A TorchScript module with the attributes of a vvc policy and the given
// body of forward(self, state), saved as <dir>/<name>.pt.
std::string WriteModule(const std::string& dir, const std::string& name, const std::string& forward) {
  torch::jit::Module m("BadPolicy");
  m.register_attribute("learner", c10::StringType::get(), c10::IValue(std::string("sac")));
  m.register_attribute("action_map", c10::StringType::get(), c10::IValue(std::string("linear")));
  m.register_attribute("state_dim", c10::IntType::get(), c10::IValue(static_cast<int64_t>(6)));
  m.register_attribute("action_dim", c10::IntType::get(), c10::IValue(static_cast<int64_t>(4)));
  m.define("def forward(self, state):\n" + forward);
  const std::string path = dir + "/" + name + ".pt";
  m.save(path);
  return path;
}

// What Load says of a policy: its InputError, or "loaded".
std::string LoadError(const std::string& path, int limit_ms = 0) {
  try {
    ScriptedPolicy::Load(path, std::chrono::milliseconds(limit_ms));
  } catch (const core::InputError& e) {
    return std::string(e.what());
  }
  return std::string("loaded");
}

const char kLoopingForward[] =
    "    x = state\n"
    "    while bool(x.sum() > -1.0e30):\n"
    "        x = x + 1.0\n"
    "    return x[0:4]\n";

// A policy.pt whose output did not fit was undefined behaviour (an empty
// output segfaulted, a 1-value one gave three results in three runs), a
// looping one hung the evaluation, a flipped byte loaded without complaint.
// Each is an error now, on load (which runs one call) or on the call.
TEST(ScriptedPolicy, ABrokenOrTamperedPolicyIsAnErrorNeverAReadPastItsOutput) {
  const std::string dir = (std::filesystem::temp_directory_path() / "vvc_bad_policies").string();
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& forward) {
    return WriteModule(dir, name, forward);
  };
  auto error = [](const std::string& path, int limit_ms = 0) { return LoadError(path, limit_ms); };
  EXPECT_EQ(error(write("good", "    return state[0:4].double()\n")), "loaded");
  EXPECT_NE(error(write("short", "    return state[0:1]\n")).find("returned 1 values for 4 devices"),
            std::string::npos);
  EXPECT_NE(error(write("empty", "    return state[0:0]\n")).find("returned 0 values"), std::string::npos);
  EXPECT_NE(error(write("nan", "    return (state[0:4] * float('nan')).double()\n")).find("non-finite"),
            std::string::npos);
  EXPECT_NE(error(write("ints", "    return state[0:4].long()\n")).find("floating-point"), std::string::npos);
  EXPECT_NE(error(write("loops", kLoopingForward), 200).find("took more than 200 ms"), std::string::npos);

  // A real policy with one parameter changed after export: its checksum no
  // longer matches.
  const grid::Environment env = MakeEnv(1);
  Training training(env, nullptr, SmallOptions(Method::kSac, 96));
  training.Run();
  const std::string exported = dir + "/exported.pt";
  training.ExportPolicy(exported, "method=sac seed=0 config=0123");
  EXPECT_EQ(ScriptedPolicy::Load(exported).identity(), "method=sac seed=0 config=0123");
  std::unordered_map<std::string, std::string> extra = {{"vvc_checksum", ""}, {"vvc_identity", ""}};
  torch::jit::Module m = torch::jit::load(exported, c10::nullopt, extra);
  {
    at::NoGradGuard no_grad;
    m.attr("w0").toTensor().view({-1})[3] += 1e-3;
  }
  const std::string tampered = dir + "/tampered.pt";
  m.save(tampered, extra);  // the checksum of the parameters before the change
  EXPECT_NE(error(tampered).find("checksum"), std::string::npos) << error(tampered);
  std::filesystem::remove_all(dir);
}

// After a call overran, its thread still runs inside libtorch: exit() used to
// destroy libtorch's static objects under it (a segfault, 2 exits in 30, after
// every test had passed). The process now ends at exit() with the status it
// was given and before any static destructor: one constructed before the
// overrun would change the status to 99 if it ran.
TEST(ScriptedPolicyDeathTest, AProcessWhoseCallOverranExitsWithItsStatus) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");  // a fresh process, not a fork of this threaded one
  const std::string dir = (std::filesystem::temp_directory_path() / "vvc_overrun_policy").string();
  std::filesystem::create_directories(dir);
  const std::string loops = WriteModule(dir, "loops", kLoopingForward);
  EXPECT_EXIT(
      {
        struct DestructorsRan {
          ~DestructorsRan() { std::_Exit(99); }
        };
        static DestructorsRan marker;
        const bool overran = LoadError(loops, 100).find("took more than 100 ms") != std::string::npos;
        std::exit(overran ? 3 : 4);
      },
      ::testing::ExitedWithCode(3), "");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace vvc::agents
