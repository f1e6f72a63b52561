// The three-phase OPF (opf/multiphase_opf.h): its derivatives against
// central finite differences, its constraints and loss at a point the
// multiphase power flow gives, and its optimum on the IEEE 13- and 123-node
// feeders against the true power flow (same voltages and loss), the KKT
// conditions, and random feasible actions (none better); a balanced feeder
// written in three phases has the balanced OPF's optimum. (Ipopt's own
// derivative checker, a fixed step of 1e-7, is not used: on IEEE 13 a
// regulator's 3e4 per unit of admittance rounds its differences to 1e-4.)
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "test_util.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/multiphase.h"
#include "vvc/grid/opendss.h"
#include "vvc/grid/three_phase.h"
#include "vvc/opf/ipopt_solver.h"
#include "vvc/opf/multiphase_opf.h"

namespace vvc::opf {
namespace {

using grid::Complex;

struct Case {
  std::string feeder;
  VoltageMode mode;
  bool per_phase;
  bool cvr;  // the loads' models replaced by CVR exponents (0.8, 3.0): every law's derivatives
};

void PrintTo(const Case& c, std::ostream* os) {
  *os << c.feeder << (c.mode == VoltageMode::kHard ? " hard" : " soft") << (c.per_phase ? " per-phase" : "")
      << (c.cvr ? " cvr" : "");
}

std::string Name(const testing::TestParamInfo<Case>& info) {
  return info.param.feeder + (info.param.mode == VoltageMode::kHard ? "_hard" : "_soft") +
         (info.param.per_phase ? "_per_phase" : "") + (info.param.cvr ? "_cvr" : "");
}

// The feeder's view with vvc's default devices; every load keeps its law
// over [0.5, 1.5] pu (the OPF's law; grid/multiphase.h switches to an
// impedance outside a load's band), IB-ERs at 30 % of their capacity.
grid::Network View(const Case& c) {
  grid::OpenDssCircuit circuit = grid::BuiltinOpenDss(c.feeder);
  for (grid::MpLoad& l : circuit.network.loads) {
    l.vmin_pu = 0.5;
    l.vmax_pu = 1.5;
    if (c.cvr) {
      l.model = grid::MpLoadModel::kCvr;
      l.cvr_watts = 0.8;
      l.cvr_vars = 3.0;
    }
  }
  grid::ThreePhaseOptions options;
  options.per_phase = c.per_phase;
  const grid::ThreePhasePlacement placement = grid::DefaultThreePhasePlacement(circuit);
  options.ratings = grid::DefaultThreePhaseRatings(circuit, static_cast<int>(placement.iber_buses.size()));
  grid::Network view = grid::ThreePhaseNetwork(circuit, options, c.feeder);
  for (grid::Device& d : view.devices) {
    if (d.kind == grid::DeviceKind::kIber) d.p_mw = 0.3 * d.p_max_mw;
  }
  return view;
}

class MultiphaseFormulation : public testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    OpfOptions options;
    options.mode = GetParam().mode;
    opf_ = std::make_unique<MultiphaseOpf>(View(GetParam()), options);
  }
  std::unique_ptr<MultiphaseOpf> opf_;
};

constexpr double kStep = 1e-6;

TEST_P(MultiphaseFormulation, GradientMatchesFiniteDifferences) {
  // The objective is a quadratic: central differences are exact but for
  // rounding (a regulator's admittance, 1e5 per unit on IEEE 123, makes its
  // terms large), which a larger step divides.
  constexpr double kQuadraticStep = 1e-3;
  const MultiphaseOpf& opf = *opf_;
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    std::vector<double> x = opf.PerturbedPoint(seed);
    std::vector<double> grad(opf.NumVariables());
    opf.Gradient(x.data(), grad.data());
    for (int j = 0; j < opf.NumVariables(); ++j) {
      const double x0 = x[j];
      x[j] = x0 + kQuadraticStep;
      const double fp = opf.Objective(x.data());
      x[j] = x0 - kQuadraticStep;
      const double fm = opf.Objective(x.data());
      x[j] = x0;
      EXPECT_NEAR(grad[j], (fp - fm) / (2 * kQuadraticStep), 1e-7 * (1 + std::abs(grad[j])))
          << "variable " << j;
    }
  }
}

TEST_P(MultiphaseFormulation, JacobianMatchesFiniteDifferencesAndPattern) {
  const MultiphaseOpf& opf = *opf_;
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
  std::vector<double> x = opf.PerturbedPoint(3);
  std::vector<double> values(opf.NumJacobianNonzeros());
  opf.JacobianValues(x.data(), values.data());
  const auto jac = test::Dense(m, n, opf.JacobianRows(), opf.JacobianCols(), values);
  std::vector<double> gp(m), gm(m);
  std::vector<double> row_scale(m, 1.0);
  for (int e = 0; e < opf.NumJacobianNonzeros(); ++e)
    row_scale[opf.JacobianRows()[e]] += std::abs(values[e] * x[opf.JacobianCols()[e]]);
  int linear_errors = 0;
  std::vector<double> jv2(values.size());
  for (int j = 0; j < n; ++j) {
    const double x0 = x[j];
    x[j] = x0 + kStep;
    opf.Constraints(x.data(), gp.data());
    x[j] = x0 - kStep;
    opf.Constraints(x.data(), gm.data());
    x[j] = x0;
    for (int r = 0; r < m; ++r) {
      const double fd = (gp[r] - gm[r]) / (2 * kStep);
      // The rounding of g_r itself, over the step: a balance row's terms are
      // up to 1e8 (a switch's admittance), its value O(1).
      const double rounding = 1e-15 * row_scale[r] / kStep;
      EXPECT_NEAR(jac[r][j], fd, 1e-6 * (1 + std::abs(fd)) + rounding) << "row " << r << " col " << j;
      if (std::abs(fd) > 1e-9 + rounding) {
        EXPECT_TRUE(pattern.count({r, j})) << "FD nonzero outside pattern " << r << "," << j;
      }
    }
  }
  // The rows said to be linear have the same Jacobian at another point.
  const std::vector<double> y = opf.PerturbedPoint(4);
  opf.JacobianValues(y.data(), jv2.data());
  for (int e = 0; e < opf.NumJacobianNonzeros(); ++e) {
    if (opf.IsLinearConstraint(opf.JacobianRows()[e]) && jv2[e] != values[e]) ++linear_errors;
  }
  EXPECT_EQ(linear_errors, 0);
}

TEST_P(MultiphaseFormulation, HessianMatchesFiniteDifferencesOfLagrangianGradient) {
  const MultiphaseOpf& opf = *opf_;
  const int n = opf.NumVariables(), m = opf.NumConstraints();
  std::set<std::pair<int, int>> pattern;
  for (int e = 0; e < opf.NumHessianNonzeros(); ++e) {
    const int r = opf.HessianRows()[e], c = opf.HessianCols()[e];
    EXPECT_GE(r, c) << "Hessian entry above the diagonal";
    EXPECT_TRUE(pattern.insert({r, c}).second) << "duplicate Hessian entry";
  }
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto lagrangian_gradient = [&](const std::vector<double>& x, double sigma,
                                       const std::vector<double>& lambda) {
    std::vector<double> grad(n), jv(opf.NumJacobianNonzeros());
    opf.Gradient(x.data(), grad.data());
    for (double& g : grad) g *= sigma;
    opf.JacobianValues(x.data(), jv.data());
    for (int e = 0; e < opf.NumJacobianNonzeros(); ++e)
      grad[opf.JacobianCols()[e]] += jv[e] * lambda[opf.JacobianRows()[e]];
    return grad;
  };
  std::vector<double> x = opf.PerturbedPoint(6);
  std::vector<double> lambda(m);
  // Linear rows have no second derivatives; their multipliers are left at 0,
  // so that their large constant terms (a switch's 1e8) do not round away
  // the differences of the rest.
  for (int r = 0; r < m; ++r) lambda[r] = opf.IsLinearConstraint(r) ? 0.0 : normal(rng);
  const double sigma = 0.7;
  std::vector<double> values(opf.NumHessianNonzeros());
  opf.HessianValues(x.data(), sigma, lambda.data(), values.data());
  auto hess = test::Dense(n, n, opf.HessianRows(), opf.HessianCols(), values);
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

// The true power flow of the view at device set-points `q` (the environment's
// rule: loads at their nominal shares times their node's multiplier `mult`,
// devices sharing P and Q over their connections).
struct TrueFlow {
  grid::MultiphaseResult result;
  std::vector<double> drawn_kw, drawn_kvar;
  std::vector<double> vm;  // per position
};

TrueFlow SolveTrue(const grid::Network& view, const std::vector<double>& q, const std::vector<double>& mult) {
  const grid::ThreePhaseFeeder& feeder = *view.three_phase;
  // Solved to rounding (the environment's 1e-8 leaves the loss 1e-7 MW off
  // on IEEE 13, where a regulator's 3e4 per unit of admittance meets a node).
  grid::MultiphasePowerFlowOptions tight = feeder.power_flow;
  tight.tolerance_amps = 1e-13;
  grid::MultiphasePowerFlow pf(feeder.network, tight);
  std::vector<int> position_of(pf.NodeCount(), -1);
  for (int i = 0; i < view.BusCount(); ++i) position_of[feeder.position_node[i]] = i;
  const auto& conns = pf.Connections();
  std::vector<int> count(view.DeviceCount(), 0);
  for (const auto& c : conns) {
    if (c.load >= feeder.first_device_load) ++count[c.load - feeder.first_device_load];
  }
  std::vector<double> kw(conns.size()), kvar(conns.size());
  for (size_t c = 0; c < conns.size(); ++c) {
    const int d = conns[c].load - feeder.first_device_load;
    if (d >= 0) {
      kw[c] = -view.devices[d].p_mw * 1e3 / count[d];
      kvar[c] = -q[d] * 1e3 / count[d];
    } else {
      const int pos = position_of[conns[c].node];
      const double m = pos >= 0 ? mult[pos] : 1.0;
      kw[c] = conns[c].kw * m;
      kvar[c] = conns[c].kvar * m;
    }
  }
  pf.SetConnectionPowers(kw.data(), kvar.data());
  TrueFlow out;
  out.result = pf.Solve();
  out.drawn_kw.resize(conns.size());
  out.drawn_kvar.resize(conns.size());
  if (out.result.converged()) {
    pf.DrawnPowers(out.drawn_kw.data(), out.drawn_kvar.data());
    for (int i = 0; i < view.BusCount(); ++i)
      out.vm.push_back(out.result.node_vm_pu[feeder.position_node[i]]);
  }
  return out;
}

TEST_P(MultiphaseFormulation, ThePowerFlowsSolutionIsFeasibleAndTheObjectiveIsItsLoss) {
  grid::Network view = View(GetParam());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> mult(view.BusCount()), q(view.DeviceCount());
  for (int i = 0; i < view.BusCount(); ++i) {
    mult[i] = 0.6 + 0.5 * u(rng);
    view.buses[i].pd_mw *= mult[i];
    view.buses[i].qd_mvar *= mult[i];
  }
  for (int d = 0; d < view.DeviceCount(); ++d) {
    const grid::Device& dev = view.devices[d];
    q[d] = dev.q_min_mvar + (dev.q_max_mvar - dev.q_min_mvar) * u(rng);
  }
  OpfOptions options;
  options.mode = GetParam().mode;
  MultiphaseOpf opf(view, options);
  const TrueFlow flow = SolveTrue(view, q, mult);
  ASSERT_TRUE(flow.result.converged());
  const grid::MultiphaseEquations& eq = opf.equations();
  std::vector<double> x(opf.NumVariables(), 0.0);
  std::vector<Complex> v(opf.NumNodes());
  for (int k = 0; k < opf.NumNodes(); ++k) {
    v[k] = std::polar(flow.result.node_vm_pu[k], flow.result.node_va_deg[k] * M_PI / 180.0);
    x[opf.VoltageIndex(k)] = v[k].real();
    x[opf.VoltageIndex(k) + 1] = v[k].imag();
  }
  for (int c = 0; c < opf.NumConnections(); ++c) {
    const auto& e = eq.connections[c];
    const Complex un = v[e.a] - (e.b >= 0 ? v[e.b] : Complex(0.0));
    const Complex s(flow.drawn_kw[c] * 1e3 / eq.base_va, flow.drawn_kvar[c] * 1e3 / eq.base_va);
    const Complex i = std::conj(s / un);
    x[opf.CurrentIndex(c)] = i.real();
    x[opf.CurrentIndex(c) + 1] = i.imag();
  }
  // A tie's current: what balances its end that no other tie meets (the
  // power flow solved it as a line of 1e-7 ohm).
  if (opf.NumTies() > 0) {
    std::vector<double> g0(opf.NumConstraints());
    opf.Constraints(x.data(), g0.data());
    std::map<int, int> ties_at;
    for (const auto& t : eq.ties) ++ties_at[t.a], ++ties_at[t.b];
    for (int t = 0; t < opf.NumTies(); ++t) {
      const auto& tie = eq.ties[t];
      const int end = ties_at[tie.a] == 1 ? tie.a : tie.b;
      ASSERT_EQ(ties_at[end], 1) << "tie " << tie.line << " meets another at both ends";
      const double sign = end == tie.a ? -1.0 : 1.0;
      for (int part = 0; part < 2; ++part)
        x[opf.TieIndex(t) + part] =
            sign * (g0[opf.BalanceRow(end) + part] - opf.ConstraintLower()[opf.BalanceRow(end) + part]);
    }
  }
  for (int d = 0; d < view.DeviceCount(); ++d) x[opf.DeviceQIndex(d)] = q[d];
  for (int i = 0; i < view.BusCount(); ++i) {
    x[opf.MagnitudeIndex(i)] = flow.vm[i];
    if (opf.OverIndex(i) >= 0) x[opf.OverIndex(i)] = std::max(flow.vm[i] - options.vmax_pu, 0.0);
    if (opf.UnderIndex(i) >= 0) x[opf.UnderIndex(i)] = std::max(options.vmin_pu - flow.vm[i], 0.0);
  }
  std::vector<double> g(opf.NumConstraints());
  opf.Constraints(x.data(), g.data());
  double worst = 0.0;
  for (int r = 0; r < opf.NumConstraints(); ++r) {
    const double below = opf.ConstraintLower()[r] - g[r], above = g[r] - opf.ConstraintUpper()[r];
    // Balance rows: relative to the currents meeting at the node (the power flow's own test).
    const double scale = r < 2 * opf.NumNodes() ? 1.0 + std::abs(opf.ConstraintLower()[r]) + 10.0 : 1.0;
    worst = std::max(worst, std::max(below, above) / scale);
  }
  EXPECT_LT(worst, 1e-7);
  // To rounding: the power flow's own solution carries its switch's 6e7 per
  // unit of admittance (on IEEE 13 its elements' loss, switch included, is
  // 1.1e-8 MW off its source-minus-drawn loss).
  EXPECT_NEAR(opf.LossMw(x.data()), flow.result.loss_kw / 1e3, 5e-8);
  // ... which, with the power flow's switches (1e-7 ohm) as the OPF's ties,
  // is the source's power at its terminal minus what the connections draw.
  double drawn_mw = 0.0;
  for (int c = 0; c < opf.NumConnections(); ++c) drawn_mw += flow.drawn_kw[c] / 1e3;
  EXPECT_NEAR(opf.LossMw(x.data()), flow.result.source_kw / 1e3 - drawn_mw, 5e-8);
  double p_mw, q_mvar;
  opf.SourcePower(x.data(), &p_mw, &q_mvar);
  EXPECT_NEAR(p_mw, flow.result.source_kw / 1e3, 1e-9);
  EXPECT_NEAR(q_mvar, flow.result.source_kvar / 1e3, 1e-9);
  double violation = 0.0;
  for (const double vm : flow.vm) violation += std::max(vm - 1.05, 0.0) + std::max(0.95 - vm, 0.0);
  EXPECT_NEAR(opf.ViolationPu(x.data()), violation, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Feeders, MultiphaseFormulation,
                         testing::Values(Case{"ieee13", VoltageMode::kSoft, false, false},
                                         Case{"ieee13", VoltageMode::kHard, true, false},
                                         Case{"ieee13", VoltageMode::kSoft, true, true},
                                         Case{"ieee37", VoltageMode::kSoft, false, false}),
                         Name);

// ---- optima ----

// ||grad f + J^T lambda - z_L + z_U||_inf relative to 1 + ||grad f||_inf, and
// the largest complementarity product, at a solve's primal-dual point.
void Kkt(const OpfProblem& opf, const OpfWarmStart& p, double* stationarity, double* complementarity) {
  const int n = opf.NumVariables();
  std::vector<double> grad(n), jv(opf.NumJacobianNonzeros());
  opf.Gradient(p.x.data(), grad.data());
  double scale = 1.0;
  for (const double g : grad) scale = std::max(scale, std::abs(g));
  opf.JacobianValues(p.x.data(), jv.data());
  for (int e = 0; e < opf.NumJacobianNonzeros(); ++e)
    grad[opf.JacobianCols()[e]] += jv[e] * p.lambda[opf.JacobianRows()[e]];
  *stationarity = 0.0;
  *complementarity = 0.0;
  for (int j = 0; j < n; ++j) {
    *stationarity = std::max(*stationarity, std::abs(grad[j] - p.z_lower[j] + p.z_upper[j]) / scale);
    const double lo = opf.VariableLower()[j], hi = opf.VariableUpper()[j];
    if (lo > -OpfProblem::kInfinity / 2)
      *complementarity = std::max(*complementarity, p.z_lower[j] * (p.x[j] - lo));
    if (hi < OpfProblem::kInfinity / 2)
      *complementarity = std::max(*complementarity, p.z_upper[j] * (hi - p.x[j]));
  }
}

struct OptimumCase {
  std::string feeder;
  VoltageMode mode;
  int samples;
};

std::string OptimumName(const testing::TestParamInfo<OptimumCase>& info) {
  return info.param.feeder + (info.param.mode == VoltageMode::kHard ? "_hard" : "_soft");
}

class MultiphaseOptimum : public testing::TestWithParam<OptimumCase> {};

TEST_P(MultiphaseOptimum, MatchesThePowerFlowSatisfiesKktAndNoRandomActionBeatsIt) {
  const OptimumCase& c = GetParam();
  const grid::Network view = View(Case{c.feeder, c.mode, false, false});
  OpfOptions options;
  options.mode = c.mode;
  const OpfSummary s = SolveOpf(view, options);
  ASSERT_TRUE(s.optimal()) << s.message;
  ASSERT_EQ(static_cast<int>(s.q_mvar.size()), view.DeviceCount());
  const std::vector<double> ones(view.BusCount(), 1.0);
  const TrueFlow at = SolveTrue(view, s.q_mvar, ones);
  ASSERT_TRUE(at.result.converged());
  const MultiphaseOpf opf(view, options);
  double dv = 0.0;
  int floating = 0;
  for (int i = 0; i < view.BusCount(); ++i) {
    if (opf.IsFloating(i)) {
      ++floating;
      continue;
    }
    dv = std::max(dv, std::abs(at.vm[i] - s.vm_pu[i]));
  }
  EXPECT_LT(dv, 1e-6) << "the OPF's voltages against the power flow's at its set-points";
  EXPECT_EQ(floating, c.feeder == "ieee123" ? 3 : 0)
      << "IEEE 123's 610.1-3, behind a delta-delta transformer";
  EXPECT_NEAR(s.loss_mw, at.result.loss_kw / 1e3, 1e-7);
  // (the ties leave out the switches' voltage drop: IEEE 123's sw1 carries
  // the whole feeder, 3 MW, and the source's power is 1e-7 relative off)
  EXPECT_NEAR(s.slack_p_mw, at.result.source_kw / 1e3, 1e-6);

  double stationarity, complementarity;
  Kkt(opf, s.point, &stationarity, &complementarity);
  EXPECT_LT(stationarity, 1e-6);
  EXPECT_LT(complementarity, 1e-6);

  // The reward the environment gives (soft: the objective; hard: the loss
  // of an action within the limits).
  const auto reward = [&](const TrueFlow& f) {
    double violation = 0.0;
    for (const double vm : f.vm) violation += std::max(vm - 1.05, 0.0) + std::max(0.95 - vm, 0.0);
    // (a hard optimum sits on its limits: within Ipopt's tolerance of them)
    return c.mode == VoltageMode::kSoft ? -f.result.loss_kw / 1e3 - options.cv * violation
                                        : (violation > 1e-7 ? -HUGE_VAL : -f.result.loss_kw / 1e3);
  };
  const double best = reward(at);
  ASSERT_TRUE(std::isfinite(best));
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int feasible = 0, better = 0;
  for (int k = 0; k < c.samples; ++k) {
    std::vector<double> q(view.DeviceCount());
    for (int d = 0; d < view.DeviceCount(); ++d) {
      const grid::Device& dev = view.devices[d];
      // Half of the samples near the optimum (where a better point would be).
      const double wide = dev.q_min_mvar + (dev.q_max_mvar - dev.q_min_mvar) * u(rng);
      const double near = std::clamp(s.q_mvar[d] + 0.02 * (dev.q_max_mvar - dev.q_min_mvar) * (u(rng) - 0.5),
                                     dev.q_min_mvar, dev.q_max_mvar);
      q[d] = k % 2 == 0 ? wide : near;
    }
    const TrueFlow f = SolveTrue(view, q, ones);
    if (!f.result.converged()) continue;
    const double r = reward(f);
    if (!std::isfinite(r)) continue;
    ++feasible;
    if (r > best + 1e-7) ++better;
  }
  EXPECT_GT(feasible, c.samples / 4);
  EXPECT_EQ(better, 0) << "random actions better than the OPF's optimum " << best;
}

INSTANTIATE_TEST_SUITE_P(Feeders, MultiphaseOptimum,
                         testing::Values(OptimumCase{"ieee13", VoltageMode::kSoft, 400},
                                         OptimumCase{"ieee13", VoltageMode::kHard, 400},
                                         OptimumCase{"ieee123", VoltageMode::kSoft, 100}),
                         OptimumName);

// case33bw as three identical decoupled phases (each branch's R and X on
// every phase, each load split over three wye phases, the devices balanced)
// behind a small source impedance, which the balanced network gets as a
// branch from a new slack bus: the same optimum. The balanced loss counts the
// source branch (the three-phase loss does not): its loss at the optimum,
// ~1e-6 MW, bounds the difference.
TEST(MultiphaseOpfBalanced, ABalancedFeederInThreePhasesHasTheBalancedOptimum) {
  grid::Network balanced = grid::BuiltinFeeder("ieee33");
  const double kv = balanced.buses[0].base_kv > 0 ? balanced.buses[0].base_kv : 12.66;
  const double z_base = kv * kv / balanced.base_mva;
  const Complex z_source(1e-3, 2e-3);  // ohm
  for (grid::Device& d : balanced.devices) {
    if (d.kind == grid::DeviceKind::kIber) d.p_mw = 0.5;
  }
  std::ostringstream dss;
  dss.precision(17);
  const int slack = balanced.SlackBus();
  dss << "Clear\nNew Circuit.c33 basekv=" << kv << " pu=" << balanced.buses[slack].vm_pu << " angle=0 bus1=b"
      << slack << " R1=" << z_source.real() << " X1=" << z_source.imag() << " R0=" << z_source.real()
      << " X0=" << z_source.imag() << "\n";
  for (size_t l = 0; l < balanced.branches.size(); ++l) {
    const grid::Branch& br = balanced.branches[l];
    if (!br.in_service) continue;
    const double r = br.r_pu * z_base, x = br.x_pu * z_base;
    dss << "New Line.l" << l << " bus1=b" << br.from << ".1.2.3 bus2=b" << br.to << ".1.2.3 phases=3 R1=" << r
        << " X1=" << x << " R0=" << r << " X0=" << x << " C1=0 C0=0 length=1\n";
  }
  for (int i = 0; i < balanced.BusCount(); ++i) {
    const grid::Bus& b = balanced.buses[i];
    if (b.pd_mw == 0.0 && b.qd_mvar == 0.0) continue;
    dss << "New Load.l" << i << " bus1=b" << i << ".1.2.3 phases=3 conn=wye model=1 kV=" << kv
        << " kW=" << b.pd_mw * 1e3 << " kvar=" << b.qd_mvar * 1e3 << " vminpu=0.5 vmaxpu=1.5\n";
  }
  dss << "Set VoltageBases=[" << kv << "]\nCalcVoltageBases\n";
  const grid::OpenDssCircuit circuit = grid::ReadOpenDssText(dss.str(), "case33bw.dss", ".");
  grid::ThreePhaseOptions options;
  for (const grid::Device& d : balanced.devices)
    (d.kind == grid::DeviceKind::kIber ? options.iber_buses : options.svc_buses)
        .push_back("b" + std::to_string(d.bus));
  options.ratings = grid::DeviceOptions{};
  options.tap_load_level = 1.0;
  grid::Network view = grid::ThreePhaseNetwork(circuit, options, "case33bw, three phases");
  ASSERT_EQ(view.DeviceCount(), balanced.DeviceCount());
  for (int d = 0; d < view.DeviceCount(); ++d) {
    view.devices[d].p_mw = balanced.devices[d].p_mw;
    ASSERT_EQ(view.devices[d].q_max_mvar, balanced.devices[d].q_max_mvar);
    ASSERT_EQ(view.devices[d].q_min_mvar, balanced.devices[d].q_min_mvar);
  }

  // The balanced network behind the same source impedance.
  grid::Network behind = balanced;
  grid::Bus source = behind.buses[slack];
  source.number = 1000;
  source.pd_mw = source.qd_mvar = 0.0;
  behind.buses[slack].type = grid::BusType::kPQ;
  behind.buses.push_back(source);
  const int new_slack = behind.BusCount() - 1;
  for (grid::Generator& g : behind.generators) {
    if (g.bus == slack) g.bus = new_slack;
  }
  grid::Branch br;
  br.from = new_slack;
  br.to = slack;
  br.r_pu = z_source.real() / z_base;
  br.x_pu = z_source.imag() / z_base;
  behind.branches.push_back(br);

  for (const VoltageMode mode : {VoltageMode::kSoft, VoltageMode::kHard}) {
    OpfOptions o;
    o.mode = mode;
    const OpfSummary three = SolveOpf(view, o);
    const OpfSummary one = SolveOpf(behind, o);
    ASSERT_TRUE(three.optimal()) << three.message;
    ASSERT_TRUE(one.optimal()) << one.message;
    // The source branch's loss in the balanced optimum.
    const double p_pu = one.slack_p_mw / behind.base_mva, q_pu = one.slack_q_mvar / behind.base_mva;
    const double i2 = (p_pu * p_pu + q_pu * q_pu) / (one.vm_pu[new_slack] * one.vm_pu[new_slack]);
    const double source_loss_mw = i2 * br.r_pu * behind.base_mva;
    EXPECT_LT(source_loss_mw, 1e-3);
    EXPECT_NEAR(three.loss_mw, one.loss_mw - source_loss_mw, 1e-6) << ToString(mode);
    for (int d = 0; d < view.DeviceCount(); ++d)
      EXPECT_NEAR(three.q_mvar[d], one.q_mvar[d], 1e-3) << ToString(mode) << " device " << d;
    // Each phase of each bus at the balanced bus's voltage.
    const grid::ThreePhaseFeeder& f = *view.three_phase;
    double dv = 0.0;
    for (int i = 0; i < view.BusCount(); ++i) {
      const std::string& name = f.position_names[i];  // "b12.2"
      const int bus = std::stoi(name.substr(1, name.find('.') - 1));
      dv = std::max(dv, std::abs(three.vm_pu[i] - one.vm_pu[bus]));
    }
    EXPECT_LT(dv, 1e-5) << ToString(mode);
  }
}

// The cold start is computed when first asked for after a step's values
// change (UpdateInjections): it is the start a formulation built at that
// step has, not the previous step's.
TEST(MultiphaseOpfStart, TheColdStartFollowsTheStepValues) {
  const Case c{"ieee13", VoltageMode::kSoft, false, false};
  grid::Network view = View(c);
  MultiphaseOpf opf(view, OpfOptions{});
  const std::vector<double> before = opf.StartingPoint();
  for (grid::Bus& b : view.buses) {
    b.pd_mw *= 1.2;
    b.qd_mvar *= 1.2;
  }
  for (grid::Device& d : view.devices) d.q_mvar = 0.5 * d.q_max_mvar;
  opf.UpdateInjections(view);
  const std::vector<double> after = opf.StartingPoint();
  const std::vector<double> fresh = MultiphaseOpf(view, OpfOptions{}).StartingPoint();
  ASSERT_EQ(after.size(), fresh.size());
  double moved = 0.0;
  for (size_t k = 0; k < after.size(); ++k) {
    EXPECT_EQ(after[k], fresh[k]) << "variable " << k;
    moved = std::max(moved, std::abs(after[k] - before[k]));
  }
  EXPECT_GT(moved, 1e-3);  // the step changed the start
  EXPECT_EQ(opf.PerturbedPoint(7), MultiphaseOpf(view, OpfOptions{}).PerturbedPoint(7));
}

TEST(MultiphaseOpfSolver, WarmStartsAcrossStepsOfOneFeeder) {
  grid::Network view = View(Case{"ieee13", VoltageMode::kSoft, false, false});
  OpfSolver solver;
  const OpfSummary first = solver.Solve(view);
  ASSERT_TRUE(first.optimal());
  EXPECT_FALSE(first.warm_started);
  for (grid::Bus& b : view.buses) {
    b.pd_mw *= 1.05;
    b.qd_mvar *= 1.05;
  }
  const OpfSummary second = solver.Solve(view);
  ASSERT_TRUE(second.optimal());
  EXPECT_TRUE(second.warm_started);
  const OpfSummary cold = SolveOpf(view, OpfOptions{});
  ASSERT_TRUE(cold.optimal());
  EXPECT_NEAR(second.objective, cold.objective, 1e-7)
      << second.message << " " << second.iterations << " / " << cold.message << " " << cold.iterations;
  EXPECT_LT(second.iterations, cold.iterations);
}

}  // namespace
}  // namespace vvc::opf
