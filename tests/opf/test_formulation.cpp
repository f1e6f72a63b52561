// LossMinOpf without Ipopt: every analytic derivative against central finite
// differences at random points, sparsity patterns, and the constraints
// against the grid library's power flow.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>

#include "test_util.h"
#include "vvc/core/error.h"
#include "vvc/grid/powerflow.h"
#include "vvc/opf/loss_min_opf.h"

namespace {

using vvc::opf::LossMinOpf;
using vvc::opf::OpfOptions;
using vvc::opf::VoltageMode;

struct Case {
  std::string feeder;
  VoltageMode mode;
  bool exotic;  // add taps, phase shift, shunts and line charging
};

void PrintTo(const Case& c, std::ostream* os) {
  *os << c.feeder << (c.mode == VoltageMode::kHard ? " hard" : " soft") << (c.exotic ? " exotic" : "");
}

std::string Name(const testing::TestParamInfo<Case>& info) {
  return info.param.feeder + (info.param.mode == VoltageMode::kHard ? "_hard" : "_soft") +
         (info.param.exotic ? "_exotic" : "");
}

vvc::grid::Network MakeNetwork(const Case& c) {
  vvc::grid::Network net = vvc::test::OperatingPoint(c.feeder, /*load_scale=*/1.1, /*pv_mw=*/0.7);
  if (c.exotic) {
    // Elements the feeders lack, so that asymmetric Ybus entries and shunts are covered.
    net.branches[2].tap = 1.03;
    net.branches[2].shift_deg = 2.0;
    net.branches[5].b_pu = 0.002;
    net.buses[7].gs_mw = 0.05;
    net.buses[7].bs_mvar = 0.3;
  }
  return net;
}

// A random point inside the box bounds (slacks positive), voltages near 1.
std::vector<double> RandomPoint(const LossMinOpf& opf, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> x(opf.NumVariables());
  const auto& lo = opf.VariableLower();
  const auto& hi = opf.VariableUpper();
  for (int j = 0; j < opf.NumVariables(); ++j) {
    const double a = std::max(lo[j], -1.0), b = std::min(hi[j], 1.0);
    x[j] = a + (b - a) * u(rng);
  }
  for (int i = 0; i < opf.network().BusCount(); ++i) {
    if (opf.VaIndex(i) >= 0) x[opf.VaIndex(i)] = 0.2 * (u(rng) - 0.5);
    if (opf.VmIndex(i) >= 0) x[opf.VmIndex(i)] = 0.9 + 0.2 * u(rng);
    if (opf.OverIndex(i) >= 0) x[opf.OverIndex(i)] = 0.05 * u(rng);
    if (opf.UnderIndex(i) >= 0) x[opf.UnderIndex(i)] = 0.05 * u(rng);
  }
  return x;
}

class Formulation : public testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    OpfOptions options;
    options.mode = GetParam().mode;
    opf_ = std::make_unique<LossMinOpf>(MakeNetwork(GetParam()), options);
  }
  std::unique_ptr<LossMinOpf> opf_;
};

constexpr double kStep = 1e-6;

TEST_P(Formulation, GradientMatchesFiniteDifferences) {
  const LossMinOpf& opf = *opf_;
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 3; ++trial) {
    std::vector<double> x = RandomPoint(opf, rng);
    std::vector<double> grad(opf.NumVariables());
    opf.Gradient(x.data(), grad.data());
    for (int j = 0; j < opf.NumVariables(); ++j) {
      const double x0 = x[j];
      x[j] = x0 + kStep;
      const double fp = opf.Objective(x.data());
      x[j] = x0 - kStep;
      const double fm = opf.Objective(x.data());
      x[j] = x0;
      EXPECT_NEAR(grad[j], (fp - fm) / (2 * kStep), 1e-6 * (1 + std::abs(grad[j]))) << "variable " << j;
    }
  }
}

TEST_P(Formulation, JacobianMatchesFiniteDifferencesAndPattern) {
  const LossMinOpf& opf = *opf_;
  const int n = opf.NumVariables(), m = opf.NumConstraints();
  std::set<std::pair<int, int>> pattern;
  for (int e = 0; e < opf.NumJacobianNonzeros(); ++e) {
    const auto entry = std::make_pair(opf.JacobianRows()[e], opf.JacobianCols()[e]);
    EXPECT_TRUE(pattern.insert(entry).second)
        << "duplicate Jacobian entry " << entry.first << "," << entry.second;
    ASSERT_GE(entry.first, 0);
    ASSERT_LT(entry.first, m);
    ASSERT_GE(entry.second, 0);
    ASSERT_LT(entry.second, n);
  }
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 3; ++trial) {
    std::vector<double> x = RandomPoint(opf, rng);
    std::vector<double> values(opf.NumJacobianNonzeros());
    opf.JacobianValues(x.data(), values.data());
    const auto jac = vvc::test::Dense(m, n, opf.JacobianRows(), opf.JacobianCols(), values);
    std::vector<double> gp(m), gm(m);
    for (int j = 0; j < n; ++j) {
      const double x0 = x[j];
      x[j] = x0 + kStep;
      opf.Constraints(x.data(), gp.data());
      x[j] = x0 - kStep;
      opf.Constraints(x.data(), gm.data());
      x[j] = x0;
      for (int r = 0; r < m; ++r) {
        const double fd = (gp[r] - gm[r]) / (2 * kStep);
        EXPECT_NEAR(jac[r][j], fd, 1e-6 * (1 + std::abs(fd))) << "row " << r << " col " << j;
        if (std::abs(fd) > 1e-9) {
          EXPECT_TRUE(pattern.count({r, j})) << "FD nonzero outside pattern " << r << "," << j;
        }
      }
    }
  }
}

TEST_P(Formulation, HessianMatchesFiniteDifferencesOfLagrangianGradient) {
  const LossMinOpf& opf = *opf_;
  const int n = opf.NumVariables(), m = opf.NumConstraints();
  std::set<std::pair<int, int>> pattern;
  for (int e = 0; e < opf.NumHessianNonzeros(); ++e) {
    const int r = opf.HessianRows()[e], c = opf.HessianCols()[e];
    EXPECT_GE(r, c) << "Hessian entry above the diagonal";
    EXPECT_TRUE(pattern.insert({r, c}).second) << "duplicate Hessian entry";
  }
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  // grad_x L = obj_factor * grad f + J^T lambda
  auto lagrangian_gradient = [&](const std::vector<double>& x, double sigma,
                                 const std::vector<double>& lambda) {
    std::vector<double> grad(n), jv(opf.NumJacobianNonzeros());
    opf.Gradient(x.data(), grad.data());
    for (double& g : grad) g *= sigma;
    opf.JacobianValues(x.data(), jv.data());
    for (int e = 0; e < opf.NumJacobianNonzeros(); ++e) {
      grad[opf.JacobianCols()[e]] += jv[e] * lambda[opf.JacobianRows()[e]];
    }
    return grad;
  };
  for (int trial = 0; trial < 3; ++trial) {
    std::vector<double> x = RandomPoint(opf, rng);
    std::vector<double> lambda(m);
    for (double& l : lambda) l = normal(rng);
    const double sigma = 0.7;
    std::vector<double> values(opf.NumHessianNonzeros());
    opf.HessianValues(x.data(), sigma, lambda.data(), values.data());
    auto hess = vvc::test::Dense(n, n, opf.HessianRows(), opf.HessianCols(), values);
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < r; ++c) hess[c][r] = hess[r][c];
    }
    for (int j = 0; j < n; ++j) {
      const double x0 = x[j];
      x[j] = x0 + kStep;
      const auto gp = lagrangian_gradient(x, sigma, lambda);
      x[j] = x0 - kStep;
      const auto gm = lagrangian_gradient(x, sigma, lambda);
      x[j] = x0;
      for (int r = 0; r < n; ++r) {
        const double fd = (gp[r] - gm[r]) / (2 * kStep);
        EXPECT_NEAR(hess[r][j], fd, 1e-5 * (1 + std::abs(fd))) << "entry " << r << "," << j;
        if (std::abs(fd) > 1e-7) {
          EXPECT_TRUE(pattern.count({std::max(r, j), std::min(r, j)}))
              << "FD nonzero outside pattern " << r << "," << j;
        }
      }
    }
  }
}

TEST_P(Formulation, PowerFlowSolutionIsFeasibleAndObjectiveIsItsLoss) {
  // Oracle: grid::PowerFlow with the devices at some set-points; the point it
  // gives (plus the matching slack generation) satisfies every balance row.
  vvc::grid::Network net = MakeNetwork(GetParam());
  for (size_t d = 0; d < net.devices.size(); ++d) net.devices[d].q_mvar = 0.3 + 0.1 * d;
  vvc::grid::PowerFlow pf(net);
  const vvc::grid::PowerFlowResult& r = pf.Solve();
  ASSERT_TRUE(r.converged());
  const LossMinOpf& opf = *opf_;
  std::vector<double> x(opf.NumVariables(), 0.0);
  for (int i = 0; i < net.BusCount(); ++i) {
    if (opf.VaIndex(i) >= 0) x[opf.VaIndex(i)] = r.va_rad[i];
    if (opf.VmIndex(i) >= 0) x[opf.VmIndex(i)] = r.vm_pu[i];
    if (opf.OverIndex(i) >= 0) x[opf.OverIndex(i)] = std::max(r.vm_pu[i] - 1.05, 0.0);
    if (opf.UnderIndex(i) >= 0) x[opf.UnderIndex(i)] = std::max(0.95 - r.vm_pu[i], 0.0);
  }
  for (int d = 0; d < net.DeviceCount(); ++d) x[opf.DeviceQIndex(d)] = net.devices[d].q_mvar / net.base_mva;
  const int slack = net.SlackBus();
  x[opf.SlackPIndex()] = (r.p_mw[slack] + net.buses[slack].pd_mw) / net.base_mva;
  x[opf.SlackQIndex()] = (r.q_mvar[slack] + net.buses[slack].qd_mvar) / net.base_mva;
  std::vector<double> g(opf.NumConstraints());
  opf.Constraints(x.data(), g.data());
  for (int i = 0; i < net.BusCount(); ++i) {
    EXPECT_NEAR(g[opf.PRow(i)], 0.0, 1e-9) << "P row of bus " << i;
    EXPECT_NEAR(g[opf.QRow(i)], 0.0, 1e-9) << "Q row of bus " << i;
  }
  for (int j = 2 * net.BusCount(); j < opf.NumConstraints(); ++j) {
    EXPECT_GE(g[j], opf.ConstraintLower()[j] - 1e-12);
    EXPECT_LE(g[j], opf.ConstraintUpper()[j] + 1e-12);
  }
  double shunt_mw = 0.0;
  for (int i = 0; i < net.BusCount(); ++i) shunt_mw += net.buses[i].gs_mw * r.vm_pu[i] * r.vm_pu[i];
  EXPECT_NEAR(opf.LossMw(x.data()), r.loss_mw, 1e-9);
  const double violation = opf.ViolationPu(x.data());
  const double cv = GetParam().mode == VoltageMode::kSoft ? opf.options().cv : 0.0;
  EXPECT_NEAR(opf.Objective(x.data()), r.loss_mw + shunt_mw + cv * violation, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Feeders, Formulation,
                         testing::Values(Case{"ieee33", VoltageMode::kHard, false},
                                         Case{"ieee33", VoltageMode::kSoft, false},
                                         Case{"ieee33", VoltageMode::kSoft, true},
                                         Case{"ieee69", VoltageMode::kHard, true},
                                         Case{"ieee69", VoltageMode::kSoft, false}),
                         Name);

TEST(FormulationLayout, SoftModeAddsTwoSlacksPerNonSlackBus) {
  const vvc::grid::Network net = vvc::grid::BuiltinFeeder("ieee33");
  OpfOptions hard, soft;
  hard.mode = VoltageMode::kHard;
  soft.mode = VoltageMode::kSoft;
  const LossMinOpf h(net, hard), s(net, soft);
  const int nf = net.BusCount() - 1, devices = net.DeviceCount();
  EXPECT_EQ(h.NumVariables(), 2 * nf + devices + 2);
  EXPECT_EQ(s.NumVariables(), 4 * nf + devices + 2);
  EXPECT_EQ(h.NumConstraints(), 2 * net.BusCount());
  EXPECT_EQ(s.NumConstraints(), 2 * net.BusCount() + 2 * nf);
  const int slack = net.SlackBus();
  EXPECT_EQ(h.VmIndex(slack), -1);
  EXPECT_EQ(h.VaIndex(slack), -1);
  // Hard: voltage bounds on vm; soft: loose bounds, limits in rows.
  EXPECT_DOUBLE_EQ(h.VariableLower()[h.VmIndex(5)], 0.95);
  EXPECT_DOUBLE_EQ(h.VariableUpper()[h.VmIndex(5)], 1.05);
  EXPECT_DOUBLE_EQ(s.VariableLower()[s.VmIndex(5)], vvc::opf::kSoftVmMinPu);
  EXPECT_DOUBLE_EQ(s.VariableLower()[s.OverIndex(5)], 0.0);
  // Device bounds in pu of base_mva.
  EXPECT_DOUBLE_EQ(h.VariableLower()[h.DeviceQIndex(0)], -2.0 / net.base_mva);
  EXPECT_DOUBLE_EQ(h.VariableUpper()[h.DeviceQIndex(devices - 1)], 2.0 / net.base_mva);
  EXPECT_DOUBLE_EQ(h.VariableLower()[h.DeviceQIndex(devices - 1)], 0.0);
}

TEST(FormulationLayout, UpdateInjectionsRequiresSameStructure) {
  vvc::grid::Network net = vvc::grid::BuiltinFeeder("ieee33");
  LossMinOpf opf(net, OpfOptions{});
  vvc::grid::Network loads = net;
  vvc::grid::ScaleLoads(loads, 1.3);
  EXPECT_TRUE(opf.SameStructure(loads));
  opf.UpdateInjections(loads);
  const std::vector<double> x = opf.StartingPoint();
  EXPECT_NEAR(x[opf.SlackPIndex()] * net.base_mva, 1.3 * net.TotalLoadMw(), 1e-9);
  vvc::grid::Network other = vvc::grid::WithScaledImpedance(net, 1.5);
  EXPECT_FALSE(opf.SameStructure(other));
  EXPECT_THROW(opf.UpdateInjections(other), vvc::core::InputError);
}

TEST(FormulationLayout, OptionsAreValidated) {
  const vvc::grid::Network net = vvc::grid::BuiltinFeeder("ieee33");
  OpfOptions bad;
  bad.vmin_pu = 1.1;
  EXPECT_THROW(LossMinOpf(net, bad), vvc::core::InputError);
  bad = OpfOptions{};
  bad.cv = -1.0;
  EXPECT_THROW(LossMinOpf(net, bad), vvc::core::InputError);
  bad = OpfOptions{};
  bad.tolerance = 0.0;
  EXPECT_THROW(bad.Validate(), vvc::core::InputError);
  bad = OpfOptions{};
  bad.max_iterations = 0;
  EXPECT_THROW(bad.Validate(), vvc::core::InputError);
  EXPECT_EQ(vvc::opf::ParseVoltageMode("hard", "--mode"), VoltageMode::kHard);
  EXPECT_THROW(vvc::opf::ParseVoltageMode("medium", "--mode"), vvc::core::InputError);
}

}  // namespace
