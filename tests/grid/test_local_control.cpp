// Local controllers (grid/local_control.h): the laws against IEEE
// 1547-2018's Category B curve and finite differences, and each equilibrium
// against an independent power flow of the network with the devices set to
// it (the fixed point q = f(v(q)) checked from outside the solver).
#include <gtest/gtest.h>

#include <cmath>

#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/local_control.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/profiles.h"

namespace vvc::grid {
namespace {

Device Iber() {
  Device d;
  d.kind = DeviceKind::kIber;
  d.q_min_mvar = -2.0;
  d.q_max_mvar = 2.0;
  return d;
}

TEST(LocalControlLaw, TheVoltVarCurveIsCategoryBsDefaults) {
  const LocalControlOptions o;  // volt-var
  const Device d = Iber();
  EXPECT_DOUBLE_EQ(LocalControlTarget(o, d, 0.90), 0.44 * 2);  // below V1: Q1
  EXPECT_DOUBLE_EQ(LocalControlTarget(o, d, 0.92), 0.44 * 2);
  EXPECT_NEAR(LocalControlTarget(o, d, 0.95), 0.22 * 2, 1e-12);  // half-way V1..V2
  EXPECT_DOUBLE_EQ(LocalControlTarget(o, d, 1.00), 0.0);         // the dead band
  EXPECT_NEAR(LocalControlTarget(o, d, 1.05), -0.22 * 2, 1e-12);
  EXPECT_DOUBLE_EQ(LocalControlTarget(o, d, 1.10), -0.44 * 2);
  Device svc = d;
  svc.kind = DeviceKind::kSvc;
  svc.q_min_mvar = 0.0;
  EXPECT_DOUBLE_EQ(LocalControlTarget(o, svc, 1.05), 0.0);  // an SVC of [0, 2] never absorbs
  EXPECT_NEAR(LocalControlTarget(o, svc, 0.95), 0.44, 1e-12);
}

TEST(LocalControlLaw, SlopesAreTheFiniteDifferencesOfTheLaw) {
  LocalControlOptions droop;
  droop.kind = LocalControlKind::kDroop;
  droop.droop_gain = 30.0;
  for (const LocalControlOptions& o : {LocalControlOptions{}, droop}) {
    const Device d = Iber();
    for (double v = 0.85; v < 1.15; v += 0.0037) {
      double slope = 0;
      LocalControlTarget(o, d, v, &slope);
      const double h = 1e-7;
      const double fd = (LocalControlTarget(o, d, v + h) - LocalControlTarget(o, d, v - h)) / (2 * h);
      EXPECT_NEAR(slope, fd, 1e-5 * (1 + std::fabs(fd))) << ToString(o.kind) << " at v = " << v;
    }
  }
  EXPECT_DOUBLE_EQ(LocalControlTarget(droop, Iber(), 1.0), 0.0);
  EXPECT_NEAR(LocalControlTarget(droop, Iber(), 0.99), 0.3 * 2, 1e-12);
  EXPECT_DOUBLE_EQ(LocalControlTarget(droop, Iber(), 0.9), 2.0);  // clipped at the rating
}

// Heavy and light operating points of the three feeders, both laws and a
// stiff droop: the equilibrium holds in an independent power flow.
class Equilibrium : public ::testing::TestWithParam<const char*> {};

TEST_P(Equilibrium, HoldsInAnIndependentPowerFlow) {
  const Network base = BuiltinFeeder(GetParam());
  LocalControlOptions volt_var, droop, stiff;
  droop.kind = stiff.kind = LocalControlKind::kDroop;
  stiff.droop_gain = 200.0;
  for (const LocalControlOptions& o : {volt_var, droop, stiff}) {
    LocalController controller(base, o);
    for (const double load : {1.6, 0.4}) {
      Network step = base;
      ScaleLoads(step, load);
      for (Device& d : step.devices) d.p_mw = d.kind == DeviceKind::kIber ? 0.5 * d.p_max_mw : 0.0;
      const LocalControlResult& r = controller.Solve(step);
      ASSERT_TRUE(r.converged()) << ToString(o.kind) << " gain " << o.droop_gain << " load " << load << ": "
                                 << ToString(r.status) << ", residual " << r.residual_mvar;
      EXPECT_LE(r.iterations, 12);
      Network check = step;
      for (int d = 0; d < check.DeviceCount(); ++d) check.devices[d].q_mvar = r.q_mvar[d];
      PowerFlow pf(check);
      const PowerFlowResult& truth = pf.Solve();
      ASSERT_TRUE(truth.converged());
      for (int d = 0; d < check.DeviceCount(); ++d) {
        const double v = truth.vm_pu[check.devices[d].bus];
        EXPECT_NEAR(r.q_mvar[d], LocalControlTarget(o, check.devices[d], v), 1e-5)
            << ToString(o.kind) << " device " << d << " load " << load;
        EXPECT_NEAR(r.v_pu[d], v, 1e-8);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Feeders, Equilibrium, ::testing::Values("ieee33", "ieee69", "ieee118"));

// At a heavy load the curve injects and lifts the lowest voltage; the same
// equilibrium from a cold controller (another start) to the tolerance.
TEST(LocalControl, VoltVarLiftsALowFeederAndTheEquilibriumDoesNotDependOnTheStart) {
  const Network base = BuiltinFeeder("ieee33");
  Network heavy = base;
  ScaleLoads(heavy, 1.6);
  PowerFlow plain(heavy);
  const double vmin_plain = plain.Solve().vmin_pu;
  LocalController warm(base, LocalControlOptions{});
  Network light = base;
  ScaleLoads(light, 0.3);
  ASSERT_TRUE(warm.Solve(light).converged());
  const LocalControlResult a = warm.Solve(heavy);
  LocalController cold(base, LocalControlOptions{});
  const LocalControlResult b = cold.Solve(heavy);
  ASSERT_TRUE(a.converged() && b.converged());
  int injecting = 0;
  for (size_t d = 0; d < a.q_mvar.size(); ++d) {
    if (a.v_pu[d] < 0.98) {  // below V2: the curve injects
      EXPECT_GT(a.q_mvar[d], 0.0) << d;
      ++injecting;
    } else {
      EXPECT_EQ(a.q_mvar[d], 0.0) << d;  // in the dead band (the light load's start left nothing)
    }
    EXPECT_NEAR(a.q_mvar[d], b.q_mvar[d], 1e-5) << d;
  }
  EXPECT_GE(injecting, 2);
  Network controlled = heavy;
  for (int d = 0; d < controlled.DeviceCount(); ++d) controlled.devices[d].q_mvar = a.q_mvar[d];
  PowerFlow pf(controlled);
  EXPECT_GT(pf.Solve().vmin_pu, vmin_plain + 1e-3);
}

TEST(LocalControl, AScenarioIsSolvedStepByStepTheSameEveryTime) {
  const Network net = BuiltinFeeder("ieee69");
  ScenarioOptions so;
  so.num_days = 2;
  const Scenario scenario = BuiltinScenario(net, so);
  const LocalControlActions a = SolveLocalControl(net, scenario, LocalControlOptions{});
  const LocalControlActions b = SolveLocalControl(net, scenario, LocalControlOptions{});
  ASSERT_EQ(a.num_steps, 192);
  EXPECT_EQ(a.failed_steps, 0);
  EXPECT_EQ(a.q_mvar, b.q_mvar);
  // Step 40's action is that step's equilibrium (a controller of its own).
  Network step = net;
  ApplyScenarioStep(net, scenario, 40, step);
  LocalController alone(net, LocalControlOptions{});
  const LocalControlResult& r = alone.Solve(step);
  for (int d = 0; d < a.num_devices; ++d) EXPECT_NEAR(a.q_mvar[40 * a.num_devices + d], r.q_mvar[d], 1e-5);
}

TEST(LocalControl, BadOptionsAreInputErrors) {
  auto bad = [](auto edit) {
    LocalControlOptions o;
    edit(o);
    try {
      o.Validate();
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(bad([](LocalControlOptions& o) {
              o.volt_var_v_pu = {0.98, 0.92, 1.02, 1.08};
            }).find("V1 < V2"),
            std::string::npos);
  EXPECT_NE(bad([](LocalControlOptions& o) {
              o.volt_var_q_pu = {0, 0.44, 0, -0.44};
            }).find("not increase"),
            std::string::npos);
  EXPECT_NE(bad([](LocalControlOptions& o) { o.volt_var_q_pu[0] = 1.5; }).find("[-1, 1]"), std::string::npos);
  EXPECT_NE(bad([](LocalControlOptions& o) { o.droop_gain = 0; }).find("droop_gain"), std::string::npos);
  EXPECT_NE(bad([](LocalControlOptions& o) { o.max_iterations = 0; }).find("max_iterations"),
            std::string::npos);
  EXPECT_EQ(bad([](LocalControlOptions& o) { o.volt_var_v_pu = {0.9, 1.0, 1.0, 1.1}; }), "");  // V2 = V3
}

}  // namespace
}  // namespace vvc::grid
