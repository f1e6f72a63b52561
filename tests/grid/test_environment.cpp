// The MDP: state, reward and next state against hand computation with the
// grid library, set-point clipping, failures, episodes, clones and saved
// states. The environment takes set-points in MVAr; tests that drive it with
// pre-actions in [-1, 1] map them with Linear below, the paper's linear map
// written out as the test's oracle (the library's one is agents::ActionMap,
// tested in tests/agents).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "alloc_counter.h"
#include "env_test_util.h"
#include "vvc/core/error.h"
#include "vvc/core/rng.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/powerflow.h"

namespace vvc::grid {
namespace {

using test::NoisyScenario;

// The raw state (MW, MVAr, pu), which the hand computations produce.
EnvironmentOptions RawOptions() {
  EnvironmentOptions o;
  o.normalize_state = false;
  return o;
}

EnvironmentOptions TightOptions() {
  EnvironmentOptions o = RawOptions();
  o.power_flow.tolerance_pu = 1e-12;
  return o;
}

// The hand computation: the network at step t with set-points q, solved
// from a flat start by a fresh PowerFlow.
PowerFlowResult HandSolve(const Network& base, const Scenario& s, int t, const std::vector<double>& q) {
  Network net = base;
  ApplyScenarioStep(base, s, t, net);
  for (int d = 0; d < net.DeviceCount(); ++d) net.devices[d].q_mvar = q[d];
  PowerFlowOptions o;
  o.tolerance_pu = 1e-12;
  o.compute_branch_flows = false;
  PowerFlow pf(net, o);
  const PowerFlowResult r = pf.Solve();
  EXPECT_TRUE(r.converged());
  return r;
}

double HandViolation(const PowerFlowResult& r) {
  double v = 0.0;
  for (int i = 0; i < r.vm_pu.size(); ++i) {
    if (r.vm_pu[i] > 1.05) v += r.vm_pu[i] - 1.05;
    if (r.vm_pu[i] < 0.95) v += 0.95 - r.vm_pu[i];
  }
  return v;
}

void ExpectState(const std::vector<double>& state, const PowerFlowResult& r, const std::vector<double>& q,
                 double tol) {
  const int n = static_cast<int>(r.vm_pu.size());
  ASSERT_EQ(static_cast<int>(state.size()), 3 * n + static_cast<int>(q.size()));
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(state[i], r.p_mw[i], tol) << "P of bus " << i;
    EXPECT_NEAR(state[n + i], r.q_mvar[i], tol) << "Q of bus " << i;
    EXPECT_NEAR(state[2 * n + i], r.vm_pu[i], tol) << "V of bus " << i;
  }
  for (size_t d = 0; d < q.size(); ++d) EXPECT_EQ(state[3 * n + d], q[d]);
}

// The paper's linear map (eq. linear_map) of pre-actions p onto the
// environment's device bounds: a = k p + b, k = (hi - lo) / 2,
// b = (hi + lo) / 2 (MVAr, ActionDim() values).
std::vector<double> Linear(const Environment& env, const double* pre) {
  const std::vector<double>& lo = env.action_low_mvar();
  const std::vector<double>& hi = env.action_high_mvar();
  std::vector<double> a(lo.size());
  for (size_t d = 0; d < a.size(); ++d) a[d] = 0.5 * (hi[d] - lo[d]) * pre[d] + 0.5 * (hi[d] + lo[d]);
  return a;
}

TEST(Environment, DimensionsAndStateNames) {
  const Network net = BuiltinFeeder("ieee33");
  const Environment env(net, NoisyScenario(net, 1, 1));
  EXPECT_EQ(env.StateDim(), 103);  // 3 x 33 + 4
  EXPECT_EQ(env.ActionDim(), 4);
  const auto names = env.StateNames();
  ASSERT_EQ(names.size(), 103u);
  EXPECT_EQ(names[0], "p_mw[0]");
  EXPECT_EQ(names[33], "q_mvar[0]");
  EXPECT_EQ(names[66], "vm_pu[0]");
  EXPECT_EQ(names[99], "qc_mvar[0]");
  // The device bounds: IB-ERs [-2, 2] MVAr, SVC [0, 2].
  EXPECT_EQ(env.action_low_mvar(), (std::vector<double>{-2, -2, -2, 0}));
  EXPECT_EQ(env.action_high_mvar(), (std::vector<double>{2, 2, 2, 2}));
}

TEST(Environment, ResetStepAndNextStateMatchHandComputation) {
  const Network net = BuiltinFeeder("ieee33");
  const auto scenario = NoisyScenario(net, 2, 5);
  Environment env(net, scenario, TightOptions());
  env.Reset(40);
  EXPECT_EQ(env.step(), 40);
  // s_40: step 40's loads with the initial action (zeros).
  const std::vector<double> zeros(4, 0.0);
  ExpectState(env.state(), HandSolve(net, *scenario, 40, zeros), zeros, 1e-9);

  // a = k a_p + b: IB-ERs k = 2, b = 0; SVC k = 1, b = 1 (checks the test's
  // own Linear against hand numbers).
  const double pre[4] = {0.3, -0.7, 1.0, -0.4};
  const std::vector<double> a = {0.6, -1.4, 2.0, 0.6};
  const std::vector<double> mapped = Linear(env, pre);
  for (int d = 0; d < 4; ++d) EXPECT_NEAR(mapped[d], a[d], 1e-15);
  const StepInfo info = env.Step(a.data());
  EXPECT_EQ(env.applied_action(), a);  // within the bounds: applied as given
  const PowerFlowResult at40 = HandSolve(net, *scenario, 40, env.applied_action());
  EXPECT_EQ(info.step, 40);
  EXPECT_TRUE(info.pf_ok());
  EXPECT_NEAR(info.loss_mw, at40.loss_mw, 1e-9);
  EXPECT_NEAR(info.violation_pu, HandViolation(at40), 1e-9);
  EXPECT_NEAR(info.reward, -at40.loss_mw - 50.0 * HandViolation(at40), 1e-8);
  EXPECT_NEAR(info.vmin_pu, at40.vm_pu.minCoeff(), 1e-9);
  EXPECT_NEAR(info.vmax_pu, at40.vm_pu.maxCoeff(), 1e-9);
  EXPECT_EQ(info.violated, at40.vm_pu.minCoeff() < 0.95 || at40.vm_pu.maxCoeff() > 1.05);
  EXPECT_FALSE(info.done);
  // s_41: step 41's loads with the action just applied.
  EXPECT_EQ(env.step(), 41);
  ExpectState(env.state(), HandSolve(net, *scenario, 41, env.applied_action()), env.applied_action(), 1e-9);
}

TEST(Environment, RewardWithViolationsOnAHeavyStep) {
  // Double the loads and absorb reactive power: voltages fall below 0.95,
  // so the violation term is exercised against the hand computation.
  Network net = BuiltinFeeder("ieee33");
  ScaleLoads(net, 1.6);
  const auto scenario = NoisyScenario(net, 1, 2);
  Environment env(net, scenario, TightOptions());
  env.Reset(44);  // about 11:00, near the load peak
  const std::vector<double> a = {-2.0, -2.0, -1.0, 0.0};
  const StepInfo info = env.Step(a.data());
  const PowerFlowResult r = HandSolve(net, *scenario, 44, a);
  ASSERT_GT(HandViolation(r), 0.01);
  EXPECT_TRUE(info.violated);
  EXPECT_NEAR(info.violation_pu, HandViolation(r), 1e-9);
  EXPECT_NEAR(info.reward, -r.loss_mw - 50.0 * HandViolation(r), 1e-8);
  EXPECT_LT(info.vmin_pu, 0.95);
}

TEST(Environment, OutOfRangeSetPointsAreClippedToTheDeviceBounds) {
  const Network net = BuiltinFeeder("ieee33");  // IB-ERs [-2, 2], SVC [0, 2]
  const auto scenario = NoisyScenario(net, 1, 2);
  Environment env(net, scenario, TightOptions());
  env.Reset(30);
  const double beyond[4] = {5.0, -7.0, 0.5, -1e-7};
  const std::vector<double> clipped = {2.0, -2.0, 0.5, 0.0};
  // Evaluate clips the same way: bit-identical to the clipped set-points.
  const StepInfo e_beyond = env.Evaluate(beyond), e_clipped = env.Evaluate(clipped.data());
  EXPECT_EQ(e_beyond.reward, e_clipped.reward);
  EXPECT_EQ(e_beyond.loss_mw, e_clipped.loss_mw);
  Environment twin = env.Clone();
  const StepInfo info = env.Step(beyond);
  EXPECT_EQ(env.applied_action(), clipped);
  const StepInfo twin_info = twin.Step(clipped.data());
  EXPECT_EQ(info.reward, twin_info.reward);
  EXPECT_EQ(env.state(), twin.state());
  // Against the hand computation with the clipped set-points.
  const PowerFlowResult r = HandSolve(net, *scenario, 30, clipped);
  EXPECT_NEAR(info.loss_mw, r.loss_mw, 1e-9);
  ExpectState(env.state(), HandSolve(net, *scenario, 31, clipped), clipped, 1e-9);
}

TEST(Environment, NormalisedStateIsTheDocumentedAffineMap) {
  const Network net = BuiltinFeeder("ieee33");
  const auto scenario = NoisyScenario(net, 1, 3);
  EnvironmentOptions o = TightOptions();
  Environment raw(net, scenario, o);
  o.normalize_state = true;
  o.state_power_scale_mva = 2.5;
  Environment norm(net, scenario, o);
  const double pre[4] = {0.1, 0.2, -0.9, 0.5};
  raw.Step(Linear(raw, pre).data());
  norm.Step(Linear(norm, pre).data());
  const int n = 33;
  const auto& s = raw.state();
  const auto& z = norm.state();
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(z[i], s[i] / 2.5, 1e-12);
    EXPECT_NEAR(z[n + i], s[n + i] / 2.5, 1e-12);
    EXPECT_NEAR(z[2 * n + i], (s[2 * n + i] - 1.0) / 0.05, 1e-9);
  }
  for (int d = 0; d < 4; ++d) EXPECT_NEAR(z[3 * n + d], s[3 * n + d] / 2.0, 1e-15);
}

TEST(Environment, EvaluateDoesNotDisturbTheTrajectory) {
  const Network net = BuiltinFeeder("ieee33");
  const auto scenario = NoisyScenario(net, 1, 4);
  Environment a(net, scenario), b(net, scenario);
  core::Rng rng(1);
  for (int k = 0; k < 30; ++k) {
    double pre[4], eval[4];
    for (int d = 0; d < 4; ++d) pre[d] = rng.Uniform(-1, 1);
    for (int d = 0; d < 4; ++d) eval[d] = rng.Uniform(-2, 2);
    const std::vector<double> before = b.state();
    const StepInfo e = b.Evaluate(eval);
    EXPECT_EQ(b.state(), before);
    EXPECT_EQ(e.step, b.step());
    // The evaluation equals a step with that action from the same state.
    Environment probe = b.Clone();
    const StepInfo stepped = probe.Step(eval);
    EXPECT_NEAR(e.reward, stepped.reward, 1e-6);
    const std::vector<double> mvar = Linear(a, pre);
    const StepInfo sa = a.Step(mvar.data()), sb = b.Step(mvar.data());
    EXPECT_EQ(sa.reward, sb.reward);  // bit-identical: Evaluate used its own power flow
    EXPECT_EQ(a.state(), b.state());
  }
}

TEST(Environment, EpisodesEndAfterEpisodeStepsAndAtTheScenarioEnd) {
  const Network net = BuiltinFeeder("ieee33");
  const auto scenario = NoisyScenario(net, 2, 6);
  Environment env(net, scenario);
  const double zeros[4] = {0, 0, 0, 0};
  const std::vector<double> mid = Linear(env, zeros);  // mid-range: {0, 0, 0, 1}
  const double* pre = mid.data();
  env.Reset(0);
  for (int k = 1; k <= 96; ++k) {
    const StepInfo info = env.Step(pre);
    EXPECT_EQ(info.done, k == 96) << k;
  }
  // Continuing without Reset starts the next episode at step 96.
  EXPECT_EQ(env.step(), 96);
  EXPECT_FALSE(env.Step(pre).done);
  EXPECT_EQ(env.episode_step(), 1);
  // The last step of the scenario: done, the next state is the post-action
  // state of that step, and stepping further needs a Reset.
  env.Reset(2 * 96 - 2);
  EXPECT_FALSE(env.Step(pre).done);
  const StepInfo last = env.Step(pre);
  EXPECT_TRUE(last.done);
  EXPECT_EQ(last.step, 2 * 96 - 1);
  EXPECT_EQ(env.step(), 2 * 96 - 1);
  EXPECT_THROW(env.Step(pre), core::InputError);
  EXPECT_THROW(env.Reset(2 * 96), core::InputError);
  env.Reset(5);
  EXPECT_NO_THROW(env.Step(pre));
}

TEST(Environment, NonConvergingPowerFlowIsFlaggedPenalisedAndFinite) {
  // Loads 40 times the nominal: no power-flow solution exists.
  Network net = BuiltinFeeder("ieee33");
  ScaleLoads(net, 40.0);
  const auto scenario = NoisyScenario(net, 1, 7);
  Environment env(net, scenario, RawOptions());
  EXPECT_NE(env.state_status(), PowerFlowStatus::kConverged);
  for (double v : env.state()) ASSERT_TRUE(std::isfinite(v));
  const double pre[4] = {0.5, 0.5, 0.5, 0.5};
  const StepInfo info = env.Step(Linear(env, pre).data());
  EXPECT_FALSE(info.pf_ok());
  EXPECT_NE(info.next_pf_status, PowerFlowStatus::kConverged);
  EXPECT_TRUE(info.violated);
  EXPECT_DOUBLE_EQ(info.violation_pu, 0.1 * 33);
  EXPECT_DOUBLE_EQ(info.reward, -50.0 * 0.1 * 33);
  EXPECT_EQ(info.loss_mw, 0.0);
  EXPECT_TRUE(std::isfinite(info.vmin_pu) && std::isfinite(info.vmax_pu));
  for (double v : env.state()) ASSERT_TRUE(std::isfinite(v));
  // The state holds the specified injections at non-slack buses.
  const int n = 33;
  Network at = net;
  ApplyScenarioStep(net, *scenario, env.step(), at);
  for (int d = 0; d < 4; ++d) at.devices[d].q_mvar = env.applied_action()[d];
  const BusInjections inj = SpecifiedInjections(at);
  for (int i = 1; i < n; ++i) EXPECT_NEAR(env.state()[i], inj.p_pu[i] * net.base_mva, 1e-12);
  EXPECT_EQ(env.state()[2 * n + 5], 1.0);  // no converged solve yet: flat voltages

  // An iteration limit too small to converge gives kMaxIterations, flagged.
  const Network ok_net = BuiltinFeeder("ieee33");
  EnvironmentOptions o;
  o.power_flow.max_iterations = 1;
  o.power_flow.tolerance_pu = 1e-14;
  Environment limited(ok_net, NoisyScenario(ok_net, 1, 7), o);
  const StepInfo li = limited.Step(Linear(limited, pre).data());
  EXPECT_EQ(li.pf_status, PowerFlowStatus::kMaxIterations);
  EXPECT_TRUE(std::isfinite(li.reward));
}

TEST(Environment, ConvergesAgainAfterAFailure) {
  // One scenario step with impossible loads between normal ones.
  const Network net = BuiltinFeeder("ieee33");
  auto s = std::make_shared<Scenario>(*NoisyScenario(net, 1, 8));
  for (int i = 0; i < 33; ++i) s->load_multiplier[static_cast<size_t>(11) * 33 + i] = 50.0;
  Environment env(net, s);
  env.Reset(10);
  const double zeros[4] = {0, 0, 0, 0};
  const std::vector<double> mid = Linear(env, zeros);
  const double* pre = mid.data();
  const StepInfo a = env.Step(pre);  // step 10 fine, next state (step 11) fails
  EXPECT_TRUE(a.pf_ok());
  EXPECT_NE(a.next_pf_status, PowerFlowStatus::kConverged);
  const StepInfo b = env.Step(pre);  // step 11 fails, step 12 converges
  EXPECT_FALSE(b.pf_ok());
  EXPECT_EQ(b.next_pf_status, PowerFlowStatus::kConverged);
  const StepInfo c = env.Step(pre);
  EXPECT_TRUE(c.pf_ok());
}

TEST(Environment, NonFiniteActionIsAnInputErrorAndChangesNothing) {
  const Network net = BuiltinFeeder("ieee33");
  Environment env(net, NoisyScenario(net, 1, 9));
  const std::vector<double> before = env.state();
  const double bad[4] = {0.0, std::nan(""), 0.0, 0.0};
  const double inf[4] = {0.0, 0.0, 0.0, -HUGE_VAL};  // not clipped to the bound: an error
  EXPECT_THROW(env.Step(bad), core::InputError);
  EXPECT_THROW(env.Evaluate(bad), core::InputError);
  EXPECT_THROW(env.Step(inf), core::InputError);
  EXPECT_THROW(env.Evaluate(inf), core::InputError);
  EXPECT_EQ(env.state(), before);
  EXPECT_EQ(env.step(), 0);
  EXPECT_EQ(env.episode_step(), 0);
}

TEST(Environment, AuthorsProfilesDriveAWholeEpisode) {
  const Network net = BuiltinFeeder("ieee33");
  const Profiles p =
      ReadProfilesNpy(test::SharedData("profiles/load96.npy"), test::SharedData("profiles/gen96.npy"), net);
  ScenarioOptions so;
  so.seed = 12;
  so.noisy_days = 370;  // the authors' setting
  auto scenario = std::make_shared<const Scenario>(BuildScenario(net, p, so));
  ASSERT_EQ(scenario->NumDays(), 401);
  Environment env(net, scenario);
  core::Rng rng(5);
  for (int start_day : {0, 299, 400}) {
    env.Reset(start_day * 96);
    double total = 0.0;
    int steps = 0;
    for (;;) {
      double pre[4];
      for (double& x : pre) x = rng.Uniform(-1, 1);
      const StepInfo info = env.Step(Linear(env, pre).data());
      ASSERT_TRUE(info.pf_ok()) << "day " << start_day << " step " << info.step;
      ASSERT_EQ(info.next_pf_status, PowerFlowStatus::kConverged);
      ASSERT_TRUE(std::isfinite(info.reward));
      ASSERT_GT(info.loss_mw, 0.0);
      total += info.reward;
      ++steps;
      if (info.done) break;
    }
    EXPECT_EQ(steps, 96);
    EXPECT_LT(total, 0.0);
  }
}

TEST(Environment, StepAndEvaluateAllocateNothing) {
  const Network net = BuiltinFeeder("ieee69");
  Environment env(net, NoisyScenario(net, 2, 13));
  core::Rng rng(2);
  double pre[5];
  for (int k = 0; k < 10; ++k) {  // warm up
    for (double& x : pre) x = rng.Uniform(-1, 1);
    env.Step(Linear(env, pre).data());
  }
  // The set-points are mapped before counting: Linear allocates, Step must not.
  const int kSteps = 150;
  std::vector<double> eval(5 * kSteps), mvar(5 * kSteps);
  for (int k = 0; k < kSteps; ++k) {
    for (double& x : pre) x = rng.Uniform(-1, 1);
    const std::vector<double> a = Linear(env, pre);
    for (int d = 0; d < 5; ++d) eval[5 * k + d] = pre[d];  // taken as MVAr (clipped where out of range)
    std::copy(a.begin(), a.end(), mvar.begin() + 5 * k);
  }
  const long before = test::AllocationCount();
  for (int k = 0; k < kSteps; ++k) {
    env.Evaluate(&eval[5 * k]);
    env.Step(&mvar[5 * k]);
  }
  EXPECT_EQ(test::AllocationCount() - before, 0);
}

TEST(Environment, CloneAndSavedStateContinueBitForBit) {
  const Network net = BuiltinFeeder("ieee33");
  Environment a(net, NoisyScenario(net, 2, 14));
  core::Rng rng(4);
  double pre[4];
  for (int k = 0; k < 37; ++k) {
    for (double& x : pre) x = rng.Uniform(-1, 1);
    a.Step(Linear(a, pre).data());
    a.Evaluate(pre);
  }
  Environment b = a.Clone();
  Environment c(net, NoisyScenario(net, 2, 14));
  c.LoadState(a.SaveState());
  for (int k = 0; k < 120; ++k) {  // across the day boundary at step 96
    for (double& x : pre) x = rng.Uniform(-1, 1);
    const double eval[4] = {pre[1], pre[0], -pre[2], 0.5};
    const StepInfo ea = a.Evaluate(eval), eb = b.Evaluate(eval), ec = c.Evaluate(eval);
    EXPECT_EQ(ea.reward, eb.reward);
    EXPECT_EQ(ea.reward, ec.reward);
    const std::vector<double> mvar = Linear(a, pre);
    const StepInfo sa = a.Step(mvar.data()), sb = b.Step(mvar.data()), sc = c.Step(mvar.data());
    ASSERT_EQ(sa.reward, sb.reward) << k;
    ASSERT_EQ(sa.reward, sc.reward) << k;
    ASSERT_EQ(sa.pf_iterations, sb.pf_iterations);
    ASSERT_EQ(a.state(), b.state());
    ASSERT_EQ(a.state(), c.state());
  }
}

TEST(Environment, WarmStartPredictorSavesNewtonIterations) {
  // Random set-points change every device by up to its whole range: from the
  // previous solution the reward solve needs about 3.6 Newton iterations on
  // average (1e-8 pu); the first-order predicted start saves about one.
  for (const char* feeder : {"ieee33", "ieee118"}) {
    const Network net = BuiltinFeeder(feeder);
    Environment env(net, NoisyScenario(net, 5, 15));
    core::Rng rng(6);
    std::vector<double> pre(env.ActionDim());
    long iterations = 0, eval_iterations = 0;
    const int kSteps = 400;
    for (int k = 0; k < kSteps; ++k) {
      for (double& x : pre) x = rng.Uniform(-1, 1);
      const std::vector<double> mvar = Linear(env, pre.data());
      eval_iterations += env.Evaluate(mvar.data()).pf_iterations;
      const StepInfo info = env.Step(mvar.data());
      ASSERT_TRUE(info.pf_ok());
      iterations += info.pf_iterations;
    }
    EXPECT_LT(static_cast<double>(iterations) / kSteps, 3.1) << feeder;
    EXPECT_LT(static_cast<double>(eval_iterations) / kSteps, 3.1) << feeder;
  }
}

TEST(Environment, RejectsBadConfiguration) {
  const Network net = BuiltinFeeder("ieee33");
  const auto scenario = NoisyScenario(net, 1, 1);
  EnvironmentOptions o;
  o.cv = -1.0;
  EXPECT_THROW(Environment(net, scenario, o), core::InputError);
  o = EnvironmentOptions{};
  o.initial_action_mvar = {1.0, 2.0};
  EXPECT_THROW(Environment(net, scenario, o), core::InputError);
  EXPECT_THROW(Environment(net, nullptr), core::InputError);
  const Network other = BuiltinFeeder("ieee69");
  EXPECT_THROW(Environment(other, scenario), core::InputError);
  Network bare = BuiltinNetwork("ieee33");
  ScenarioOptions so;
  so.num_days = 1;
  EXPECT_THROW(Environment(bare, std::make_shared<const Scenario>(BuiltinScenario(bare, so))),
               core::InputError);
}

}  // namespace
}  // namespace vvc::grid
