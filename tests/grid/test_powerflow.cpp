#include <gtest/gtest.h>

#include <cmath>

#include "test_util.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/matpower.h"
#include "vvc/grid/powerflow.h"

namespace vvc::grid {
namespace {

struct CaseSpec {
  const char* builtin;
  const char* file;
  double loss_kw;  // MATPOWER base-case loss (shared/data/README.md)
};

class BaseCase : public ::testing::TestWithParam<CaseSpec> {};

void ExpectMatchesMatpower(const Network& net, const CaseSpec& spec) {
  PowerFlowOptions options;
  options.tolerance_pu = 1e-11;
  PowerFlow pf(net, options);
  const PowerFlowResult& r = pf.Solve();
  ASSERT_TRUE(r.converged()) << ToString(r.status) << " mismatch " << r.max_mismatch_pu;
  const auto reference = test::ReadReferenceVoltages(spec.file);
  ASSERT_EQ(static_cast<int>(reference.size()), net.BusCount());
  for (const auto& ref : reference) {
    const int i = net.BusIndex(ref.bus);
    EXPECT_NEAR(r.vm_pu[i], ref.vm_pu, 1e-8) << "bus " << ref.bus;
    EXPECT_NEAR(r.va_rad[i] * 180.0 / M_PI, ref.va_deg, 1e-6) << "bus " << ref.bus;
  }
  EXPECT_NEAR(r.loss_mw * 1000.0, spec.loss_kw, 1e-3);
  // Loss from the branch flows agrees with the injection balance.
  double branch_loss = 0.0;
  for (const BranchFlow& bf : r.branch_flows) branch_loss += bf.loss_mw;
  EXPECT_NEAR(branch_loss, r.loss_mw, 1e-9);
}

TEST_P(BaseCase, MatpowerFileMatchesReference) {
  ExpectMatchesMatpower(ReadMatpowerCase(test::SharedData(std::string("cases/") + GetParam().file + ".m")),
                        GetParam());
}

TEST_P(BaseCase, BuiltinFeederMatchesReference) {
  ExpectMatchesMatpower(BuiltinNetwork(GetParam().builtin), GetParam());
}

TEST_P(BaseCase, JacobianMatchesFiniteDifferences) {
  Network net = BuiltinFeeder(GetParam().builtin);
  PowerFlow pf(net);
  const BusInjections inj = SpecifiedInjections(net);
  const int n = net.BusCount();
  // A random, non-flat operating point.
  std::srand(42);
  Eigen::VectorXd vm = Eigen::VectorXd::Ones(n) + 0.05 * Eigen::VectorXd::Random(n);
  Eigen::VectorXd va = 0.05 * Eigen::VectorXd::Random(n);
  const int slack = net.SlackBus();
  vm[slack] = 1.0;
  va[slack] = 0.0;
  const Eigen::MatrixXd jac = pf.DenseJacobian(vm, va);
  const int m = pf.UnknownCount();
  ASSERT_EQ(jac.rows(), m);
  // Newton unknowns: angles of non-slack buses, then magnitudes of PQ buses
  // (all non-slack buses here), in bus order.
  std::vector<int> buses;
  for (int i = 0; i < n; ++i)
    if (i != slack) buses.push_back(i);
  const double h = 1e-6;
  double worst = 0.0;
  for (int c = 0; c < m; ++c) {
    const int bus = buses[c % buses.size()];
    Eigen::VectorXd vm_p = vm, vm_m = vm, va_p = va, va_m = va;
    if (c < static_cast<int>(buses.size())) {
      va_p[bus] += h;
      va_m[bus] -= h;
    } else {
      vm_p[bus] += h;
      vm_m[bus] -= h;
    }
    const Eigen::VectorXd fd =
        (pf.Mismatch(vm_p, va_p, inj.p_pu, inj.q_pu) - pf.Mismatch(vm_m, va_m, inj.p_pu, inj.q_pu)) / (2 * h);
    worst =
        std::max(worst, (fd - jac.col(c)).cwiseAbs().maxCoeff() / (1.0 + jac.col(c).cwiseAbs().maxCoeff()));
  }
  EXPECT_LT(worst, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Feeders, BaseCase,
                         ::testing::Values(CaseSpec{"ieee33", "case33bw", 202.677},
                                           CaseSpec{"ieee69", "case69", 224.992},
                                           CaseSpec{"ieee118", "case118zh", 1298.092}),
                         [](const auto& param_info) { return std::string(param_info.param.builtin); });

TEST(PowerFlow, StressedCaseReportsNonConvergence) {
  Network net = BuiltinNetwork("ieee33");
  ScaleLoads(net, 6.0);
  PowerFlow pf(net);
  const PowerFlowResult& r = pf.Solve();
  EXPECT_FALSE(r.converged());
  EXPECT_NE(r.status, PowerFlowStatus::kConverged);
  // After a failure the solver recovers on a solvable case (flat restart).
  Network ok = BuiltinNetwork("ieee33");
  const BusInjections inj = SpecifiedInjections(ok);
  const PowerFlowResult& r2 = pf.Solve(inj.p_pu, inj.q_pu);
  EXPECT_TRUE(r2.converged());
  EXPECT_NEAR(r2.loss_mw * 1000.0, 202.677, 1e-3);
}

TEST(PowerFlow, NonFiniteInjectionIsAStatus) {
  Network net = BuiltinNetwork("ieee33");
  PowerFlow pf(net);
  BusInjections inj = SpecifiedInjections(net);
  inj.p_pu[5] = std::nan("");
  EXPECT_EQ(pf.Solve(inj.p_pu, inj.q_pu).status, PowerFlowStatus::kNonFinite);
}

TEST(PowerFlow, WarmStartNeedsFewerIterationsAndGivesSameAnswer) {
  Network net = BuiltinFeeder("ieee69");
  PowerFlowOptions options;
  options.tolerance_pu = 1e-10;
  PowerFlow warm(net, options);
  options.warm_start = false;
  PowerFlow cold(net, options);
  BusInjections inj = SpecifiedInjections(net);
  warm.Solve(inj.p_pu, inj.q_pu);
  inj.p_pu *= 1.02;  // a small change, as between two time steps
  const PowerFlowResult rw = warm.Solve(inj.p_pu, inj.q_pu);
  const PowerFlowResult rc = cold.Solve(inj.p_pu, inj.q_pu);
  ASSERT_TRUE(rw.converged());
  ASSERT_TRUE(rc.converged());
  EXPECT_LT(rw.iterations, rc.iterations);
  EXPECT_LT((rw.vm_pu - rc.vm_pu).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(PowerFlow, DeviceInjectionsChangeTheSolutionAsExpected) {
  // Reactive support at the feeder end raises its voltage and, at moderate
  // levels, reduces the loss (the premise of Volt-Var control).
  Network net = BuiltinFeeder("ieee33");
  PowerFlow pf(net);
  const PowerFlowResult base = pf.Solve();
  for (Device& d : net.devices) d.q_mvar = 0.3;
  PowerFlow pf2(net);
  const PowerFlowResult with_q = pf2.Solve();
  ASSERT_TRUE(with_q.converged());
  EXPECT_GT(with_q.vmin_pu, base.vmin_pu);
  EXPECT_LT(with_q.loss_mw, base.loss_mw);
  // Power balance: slack injection = load - devices + loss.
  const int slack = net.SlackBus();
  EXPECT_NEAR(with_q.p_mw[slack], net.TotalLoadMw() + with_q.loss_mw, 1e-9);
}

}  // namespace
}  // namespace vvc::grid
