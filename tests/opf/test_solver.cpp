// The Ipopt solver: derivative checker, soft mode, agreement with the power
// flow, the reference model's extra loss, warm starts and serialised threads.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "test_util.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/replicate.h"
#include "vvc/opf/ipopt_solver.h"

namespace {

using vvc::opf::OpfOptions;
using vvc::opf::OpfStatus;
using vvc::opf::OpfSummary;
using vvc::opf::VoltageMode;

OpfOptions WithMode(VoltageMode mode) {
  OpfOptions o;
  o.mode = mode;
  return o;
}

// The action's devices' Q written into a copy of `net`, solved by the power flow.
vvc::grid::PowerFlowResult ApplyAction(vvc::grid::Network net, const std::vector<double>& q_mvar) {
  for (int d = 0; d < net.DeviceCount(); ++d) net.devices[d].q_mvar = q_mvar[d];
  vvc::grid::PowerFlow pf(net);
  return pf.Solve();
}

double Violation(const Eigen::VectorXd& vm, double vmin, double vmax) {
  double v = 0.0;
  for (int i = 0; i < vm.size(); ++i) v += std::max(vm[i] - vmax, 0.0) + std::max(vmin - vm[i], 0.0);
  return v;
}

TEST(OpfSolver, IpoptDerivativeCheckerFindsNoErrors) {
  const auto net = vvc::test::OperatingPoint("ieee33", /*load_scale=*/1.0, /*pv_mw=*/0.75);
  for (VoltageMode mode : {VoltageMode::kHard, VoltageMode::kSoft}) {
    std::string log;
    const int errors = vvc::opf::RunDerivativeCheck(net, WithMode(mode), &log);
    EXPECT_EQ(errors, 0) << log;
    EXPECT_NE(log.find("Starting derivative checker for second derivatives"), std::string::npos) << log;
  }
}

TEST(OpfSolver, SoftModeSolvesTheInfeasibleRowWithFiniteViolation) {
  for (const auto& row : vvc::test::ReadOpfPoints()) {
    if (row.success) continue;
    const auto net =
        vvc::test::OperatingPoint(vvc::test::BuiltinName(row.case_name), row.load_scale, row.pv_mw);
    const OpfSummary s = vvc::opf::SolveOpf(net, WithMode(VoltageMode::kSoft));
    ASSERT_EQ(s.status, OpfStatus::kOptimal) << s.message;
    EXPECT_TRUE(std::isfinite(s.violation_pu));
    EXPECT_GT(s.violation_pu, 1e-4);
    EXPECT_LT(s.violation_pu, 1.0);
    // Interior point: the slacks sit a hair above the violations they measure.
    EXPECT_NEAR(s.objective, s.loss_mw + 50.0 * s.violation_pu, 1e-5);
    // The soft optimum is the reward-maximising action: devices pushed to their limits here.
    EXPECT_LT(s.vmin_pu, 0.95);
  }
}

TEST(OpfSolver, SoftModeNeverCostsMoreThanHardAndItsObjectiveIsMinusTheReward) {
  for (const auto& row : vvc::test::ReadOpfPoints()) {
    if (!row.success) continue;
    SCOPED_TRACE(row.case_name + " load_scale=" + std::to_string(row.load_scale) +
                 " pv=" + std::to_string(row.pv_mw));
    const auto net =
        vvc::test::OperatingPoint(vvc::test::BuiltinName(row.case_name), row.load_scale, row.pv_mw);
    const OpfSummary soft = vvc::opf::SolveOpf(net, WithMode(VoltageMode::kSoft));
    ASSERT_TRUE(soft.optimal()) << soft.message;
    EXPECT_LE(soft.objective, row.loss_mw + 1e-6);
    EXPECT_NEAR(soft.objective, -soft.Reward(50.0), 1e-6);
  }
}

TEST(OpfSolver, OptimumAppliedByThePowerFlowGivesTheSameVoltagesAndLoss) {
  for (const std::string feeder : {"ieee33", "ieee69", "ieee118"}) {
    for (VoltageMode mode : {VoltageMode::kHard, VoltageMode::kSoft}) {
      SCOPED_TRACE(feeder + (mode == VoltageMode::kHard ? " hard" : " soft"));
      const auto net = vvc::test::OperatingPoint(feeder, /*load_scale=*/1.0, /*pv_mw=*/0.75);
      const OpfSummary s = vvc::opf::SolveOpf(net, WithMode(mode));
      ASSERT_TRUE(s.optimal()) << s.message;
      const vvc::grid::PowerFlowResult pf = ApplyAction(net, s.q_mvar);
      ASSERT_TRUE(pf.converged());
      EXPECT_NEAR(pf.loss_mw, s.loss_mw, 1e-6);
      EXPECT_NEAR(pf.vmin_pu, s.vmin_pu, 1e-6);
      EXPECT_NEAR(pf.vmax_pu, s.vmax_pu, 1e-6);
      for (int i = 0; i < net.BusCount(); ++i) {
        EXPECT_NEAR(pf.vm_pu[i], s.vm_pu[i], 1e-6) << "bus " << i;
        EXPECT_NEAR(pf.va_rad[i], s.va_rad[i], 1e-6) << "bus " << i;
      }
      EXPECT_NEAR(pf.p_mw[net.SlackBus()] + net.buses[net.SlackBus()].pd_mw, s.slack_p_mw, 1e-6);
    }
  }
}

TEST(OpfSolver, ReferenceModelActionCostsMoreOnTheAccurateNetwork) {
  // The paper's premise: the OPF on the inaccurate model (R, X x 1.5) is
  // worse on the real feeder than the OPF on the real feeder.
  int compared = 0;
  for (const std::string feeder : {"ieee33", "ieee69"}) {
    for (double load : {0.6, 1.0, 1.2}) {
      for (double pv : {0.0, 0.75, 1.5}) {
        SCOPED_TRACE(feeder + " load=" + std::to_string(load) + " pv=" + std::to_string(pv));
        const auto net = vvc::test::OperatingPoint(feeder, load, pv);
        const OpfSummary accurate = vvc::opf::SolveOpf(net, WithMode(VoltageMode::kSoft));
        const OpfSummary reference =
            vvc::opf::SolveOpf(vvc::grid::WithScaledImpedance(net, 1.5), WithMode(VoltageMode::kSoft));
        ASSERT_TRUE(accurate.optimal() && reference.optimal());
        const vvc::grid::PowerFlowResult pf = ApplyAction(net, reference.q_mvar);
        ASSERT_TRUE(pf.converged());
        const double reward_ref = -pf.loss_mw - 50.0 * Violation(pf.vm_pu, 0.95, 1.05);
        EXPECT_LE(reward_ref, accurate.Reward(50.0) + 1e-7);
        if (accurate.violation_pu < 1e-6 && Violation(pf.vm_pu, 0.95, 1.05) < 1e-6) {
          // Losses are accurate to ~1e-8 MW; the smallest gap seen is ~6e-7 MW.
          EXPECT_GT(pf.loss_mw, accurate.loss_mw + 1e-7);
          ++compared;
        }
      }
    }
  }
  EXPECT_GE(compared, 12);
}

// A day-like sequence of operating points (loads and PV varying smoothly).
std::vector<vvc::grid::Network> Sequence(const std::string& feeder, int steps) {
  std::vector<vvc::grid::Network> out;
  for (int t = 0; t < steps; ++t) {
    const double load = 0.7 + 0.4 * std::sin(M_PI * t / steps);
    const double pv = 1.4 * std::max(0.0, std::sin(M_PI * (t - steps / 4.0) / (steps / 2.0)));
    out.push_back(vvc::test::OperatingPoint(feeder, load, pv));
  }
  return out;
}

TEST(OpfSolver, WarmStartedSequenceEqualsColdSolvesWithFewerIterations) {
  for (VoltageMode mode : {VoltageMode::kHard, VoltageMode::kSoft}) {
    const auto nets = Sequence("ieee33", 24);
    vvc::opf::OpfSolver warm(WithMode(mode));
    int warm_iterations = 0, cold_iterations = 0;
    for (size_t t = 0; t < nets.size(); ++t) {
      const OpfSummary& w = warm.Solve(nets[t]);
      const OpfSummary c = vvc::opf::SolveOpf(nets[t], WithMode(mode));
      ASSERT_TRUE(w.optimal()) << w.message << " step " << t;
      ASSERT_TRUE(c.optimal()) << c.message << " step " << t;
      EXPECT_EQ(w.warm_started, t > 0);
      EXPECT_NEAR(w.objective, c.objective, 1e-7);
      for (size_t d = 0; d < c.q_mvar.size(); ++d) EXPECT_NEAR(w.q_mvar[d], c.q_mvar[d], 1e-4);
      if (t > 0) {
        warm_iterations += w.iterations;
        cold_iterations += c.iterations;
      }
    }
    EXPECT_LT(warm_iterations, cold_iterations);
  }
}

TEST(OpfSolver, SolveOpfWarmStartsFromAPreviousSummary) {
  const auto a = vvc::test::OperatingPoint("ieee33", 1.0, 0.75);
  const auto b = vvc::test::OperatingPoint("ieee33", 1.05, 0.7);
  const OpfSummary first = vvc::opf::SolveOpf(a, OpfOptions{});
  const OpfSummary cold = vvc::opf::SolveOpf(b, OpfOptions{});
  const OpfSummary warm = vvc::opf::SolveOpf(b, OpfOptions{}, &first.point);
  ASSERT_TRUE(first.optimal() && cold.optimal() && warm.optimal());
  EXPECT_FALSE(cold.warm_started);
  EXPECT_TRUE(warm.warm_started);
  EXPECT_LT(warm.iterations, cold.iterations);
  EXPECT_NEAR(warm.objective, cold.objective, 1e-7);
  // A point of another structure is ignored (cold start).
  const OpfSummary other =
      vvc::opf::SolveOpf(vvc::test::OperatingPoint("ieee69", 1.0, 0.75), OpfOptions{}, &first.point);
  EXPECT_TRUE(other.optimal());
  EXPECT_FALSE(other.warm_started);
}

TEST(OpfSolver, ChangingNetworkStructureRebuildsTheProblem) {
  vvc::opf::OpfSolver solver(WithMode(VoltageMode::kHard));
  for (const auto& [feeder, loss] : std::vector<std::pair<std::string, double>>{
           {"ieee33", 0.068691206}, {"ieee69", 0.049839161}, {"ieee33", 0.068691206}}) {
    const OpfSummary& s = solver.Solve(vvc::test::OperatingPoint(feeder, 1.0, 0.75));
    ASSERT_TRUE(s.optimal()) << feeder << " " << s.message;
    EXPECT_FALSE(s.warm_started);
    EXPECT_NEAR(s.loss_mw, loss, 1e-6) << feeder;
  }
}

TEST(OpfSolver, HardInfeasibleStepIsAStatusAndTheNextStepRecovers) {
  vvc::opf::OpfSolver solver(WithMode(VoltageMode::kHard));
  EXPECT_TRUE(solver.Solve(vvc::test::OperatingPoint("ieee69", 1.0, 0.75)).optimal());
  const OpfSummary& bad = solver.Solve(vvc::test::OperatingPoint("ieee69", 1.2, 0.0));
  EXPECT_EQ(bad.status, OpfStatus::kInfeasible) << bad.message;
  EXPECT_EQ(bad.message, "Infeasible_Problem_Detected");
  const OpfSummary& next = solver.Solve(vvc::test::OperatingPoint("ieee69", 1.0, 0.75));
  EXPECT_TRUE(next.optimal()) << next.message;
  EXPECT_FALSE(next.warm_started);
  EXPECT_NEAR(next.loss_mw, 0.049839161, 1e-6);
}

TEST(OpfSolver, IterationLimitIsAFailedStatus) {
  OpfOptions options = WithMode(VoltageMode::kHard);
  options.max_iterations = 2;
  const OpfSummary s = vvc::opf::SolveOpf(vvc::test::OperatingPoint("ieee33", 1.0, 0.0), options);
  EXPECT_EQ(s.status, OpfStatus::kFailed);
  EXPECT_EQ(s.message, "Maximum_Iterations_Exceeded");
}

TEST(OpfSolver, ConcurrentSolvesFromThreadsAreSerialisedAndCorrect) {
  const auto nets = Sequence("ieee33", 8);
  std::vector<double> expected;
  for (const auto& net : nets) expected.push_back(vvc::opf::SolveOpf(net, OpfOptions{}).objective);
  std::vector<std::vector<double>> got(3);
  std::vector<std::thread> threads;
  for (int k = 0; k < 3; ++k) {
    threads.emplace_back([&, k] {
      vvc::opf::OpfSolver solver;
      for (const auto& net : nets) got[k].push_back(solver.Solve(net).objective);
    });
  }
  for (auto& t : threads) t.join();
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(got[k].size(), expected.size());
    for (size_t t = 0; t < expected.size(); ++t) EXPECT_NEAR(got[k][t], expected[t], 1e-7);
  }
}

}  // namespace

// On a feeder of about 1,000 buses MUMPS's automatic ordering would be Scotch,
// whose threads and process-wide random state made a solve depend on what the
// process had solved before (issue 17): the same problem, solved cold before
// and after other solves, must give the same bits.
TEST(OpfSolver, ALargeFeedersSolveDoesNotDependOnWhatTheProcessSolvedBefore) {
  vvc::grid::ReplicateOptions copies;
  copies.copies = 30;
  const auto net = vvc::grid::ReplicateFeeder(vvc::test::OperatingPoint("ieee33", 1.0, 0.75), copies);
  const auto other = vvc::grid::ReplicateFeeder(vvc::test::OperatingPoint("ieee33", 1.1, 0.5), copies);
  const OpfSummary first = vvc::opf::SolveOpf(net, OpfOptions{});
  ASSERT_TRUE(first.optimal()) << first.message;
  ASSERT_TRUE(vvc::opf::SolveOpf(other, OpfOptions{}).optimal());
  const OpfSummary again = vvc::opf::SolveOpf(net, OpfOptions{});
  ASSERT_TRUE(again.optimal()) << again.message;
  EXPECT_EQ(again.iterations, first.iterations);
  EXPECT_EQ(again.objective, first.objective);
  ASSERT_EQ(again.q_mvar.size(), first.q_mvar.size());
  for (size_t d = 0; d < first.q_mvar.size(); ++d)
    EXPECT_EQ(again.q_mvar[d], first.q_mvar[d]) << "device " << d;
}
