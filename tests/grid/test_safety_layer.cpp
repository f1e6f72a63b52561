// The safety layer against its oracles: an independent power flow for every
// answer it calls safe, a brute-force search over a fine grid of actions for
// the nearest safe (and the least violating) action with two devices, and
// operating points where nothing or no power flow works.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <vector>

#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/safety_layer.h"

namespace vvc::grid {
namespace {

// The 33-bus feeder with its loads times `load`, IB-ERs producing `p_mw`.
Network Loaded(double load, double p_mw, const std::vector<int>& keep_devices = {}) {
  Network net = BuiltinFeeder("ieee33");
  for (Bus& b : net.buses) {
    b.pd_mw *= load;
    b.qd_mvar *= load;
  }
  for (Device& d : net.devices) {
    if (d.kind == DeviceKind::kIber) d.p_mw = p_mw;
    d.q_mvar = 0.0;
  }
  if (!keep_devices.empty()) {
    std::vector<Device> kept;
    for (int d : keep_devices) kept.push_back(net.devices[d]);
    net.devices = kept;
  }
  return net;
}

// The layer at the network's own loads and generation.
SafetyLayer LayerAt(const Network& net, SafetyLayerOptions o = {}) {
  SafetyLayer layer(net, o);
  const BusInjections inj = SpecifiedInjections(net);  // devices' Q are 0 in Loaded
  layer.SetOperatingPoint(inj.p_pu, inj.q_pu);
  return layer;
}

// The true power flow of the network with the devices at `a`.
struct Truth {
  bool converged = false;
  double excursion = 0.0;  // largest out-of-band voltage, pu
};
Truth TruePowerFlow(Network net, const Eigen::VectorXd& a, double v_min = 0.95, double v_max = 1.05) {
  for (int d = 0; d < net.DeviceCount(); ++d) net.devices[d].q_mvar = a[d];
  PowerFlowOptions o;
  o.compute_branch_flows = false;
  PowerFlow pf(net, o);
  const PowerFlowResult& r = pf.Solve();
  Truth t;
  t.converged = r.converged();
  if (t.converged) t.excursion = std::max({r.vmax_pu - v_max, v_min - r.vmin_pu, 0.0});
  return t;
}

// The device-range-weighted distance the layer minimises.
double Distance(const Network& net, const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  double s = 0.0;
  for (int d = 0; d < net.DeviceCount(); ++d) {
    const double h = 0.5 * (net.devices[d].q_max_mvar - net.devices[d].q_min_mvar);
    s += std::pow((a[d] - b[d]) / h, 2);
  }
  return std::sqrt(s);
}

Eigen::VectorXd Project(SafetyLayer& layer, const Eigen::VectorXd& proposal, SafetyReport* report) {
  Eigen::VectorXd safe(proposal.size());
  *report = layer.Project(proposal.data(), safe.data());
  return safe;
}

TEST(SafetyLayer, ASafeProposalIsReturnedAsItIsAfterOnePowerFlow) {
  const Network net = Loaded(/*load=*/0.6, /*p_mw=*/0.5);
  SafetyLayer layer = LayerAt(net);
  const Eigen::VectorXd proposal = Eigen::VectorXd::Constant(net.DeviceCount(), 0.3);
  ASSERT_LE(TruePowerFlow(net, proposal).excursion, 0.0);
  SafetyReport report;
  const Eigen::VectorXd safe = Project(layer, proposal, &report);
  EXPECT_EQ(report.status, SafetyStatus::kSafe);
  EXPECT_EQ(report.power_flows, 1);
  EXPECT_EQ(report.linearisations, 0);
  EXPECT_EQ(report.correction_mvar, 0.0);
  EXPECT_EQ(safe, proposal);
  // Out of bounds: clipped first, as the environment would (at q_max the
  // first IB-ER raises its bus over 1.05 at these light loads, so the layer
  // then corrects the clipped proposal, and measures from it).
  Eigen::VectorXd wild = proposal;
  wild[0] = 50.0;
  const Eigen::VectorXd clipped = Project(layer, wild, &report);
  EXPECT_EQ(report.status, SafetyStatus::kCorrected);
  EXPECT_LT(clipped[0], net.devices[0].q_max_mvar);
  wild[0] = net.devices[0].q_max_mvar;
  EXPECT_NEAR(report.correction_mvar, (clipped - wild).norm(), 1e-12);
}

// Two devices (an IB-ER at bus 18, the SVC at bus 33), loads that pull the
// voltage under 0.95: the layer's answer is in band by an independent power
// flow and no farther than the nearest in-band point of a 161 x 161 grid
// (plus the grid's resolution), and not nearer than any in-band grid point
// can be by more than that either.
TEST(SafetyLayer, TheCorrectionIsTheNearestSafeActionOfABruteForceSearch) {
  for (double load : {1.0, 1.15}) {
    const Network net = Loaded(load, /*p_mw=*/0.3, /*keep_devices=*/{0, 3});
    SafetyLayerOptions o;
    o.margin_pu = 1e-4;
    SafetyLayer layer = LayerAt(net, o);
    const Eigen::VectorXd proposal = Eigen::Vector2d(-1.5, 0.0);
    ASSERT_GT(TruePowerFlow(net, proposal).excursion, 0.01) << load;
    SafetyReport report;
    const Eigen::VectorXd safe = Project(layer, proposal, &report);
    ASSERT_EQ(report.status, SafetyStatus::kCorrected) << load;
    EXPECT_LE(TruePowerFlow(net, safe).excursion, o.tolerance_pu) << load;
    EXPECT_NEAR(report.correction_mvar, (safe - proposal).norm(), 1e-12);

    const int steps = 160;
    double nearest = 1e9;
    Eigen::VectorXd a(2);
    for (int i = 0; i <= steps; ++i) {
      for (int j = 0; j <= steps; ++j) {
        a[0] =
            net.devices[0].q_min_mvar + (net.devices[0].q_max_mvar - net.devices[0].q_min_mvar) * i / steps;
        a[1] =
            net.devices[1].q_min_mvar + (net.devices[1].q_max_mvar - net.devices[1].q_min_mvar) * j / steps;
        if (TruePowerFlow(net, a).excursion <= 0.0) nearest = std::min(nearest, Distance(net, a, proposal));
      }
    }
    ASSERT_LT(nearest, 1e9) << load;
    const double cell = 2.0 / steps;  // one grid step in the normalised space
    const double d = Distance(net, safe, proposal);
    EXPECT_LE(d, nearest + 0.01) << load;  // the margin costs a little
    EXPECT_GE(d, nearest - std::sqrt(2.0) * cell) << load;
  }
}

// Random operating points and proposals on the full feeder: every answer the
// layer calls in band is, by a power flow of its own, and a safe proposal is
// never moved. With a small margin, points on the way from the proposal to a
// correction (up to 90 % of the way) are out of band: the correction is not
// needlessly far.
TEST(SafetyLayer, RandomOperatingPointsGiveInBandAnswersByTheTruePowerFlow) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> load(0.4, 1.3), p(0.0, 1.5), coin(0.0, 1.0);
  int corrected = 0, safe_count = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Network net = Loaded(load(rng), p(rng));
    SafetyLayerOptions o;
    o.margin_pu = 1e-5;
    SafetyLayer layer = LayerAt(net, o);
    Eigen::VectorXd proposal(net.DeviceCount());
    for (int d = 0; d < net.DeviceCount(); ++d) {
      const Device& dev = net.devices[d];
      proposal[d] = dev.q_min_mvar + (dev.q_max_mvar - dev.q_min_mvar) * coin(rng);
    }
    SafetyReport report;
    const Eigen::VectorXd safe = Project(layer, proposal, &report);
    ASSERT_TRUE(report.in_band()) << trial << " " << ToString(report.status);
    EXPECT_LE(TruePowerFlow(net, safe).excursion, 1e-6) << trial;
    EXPECT_LE(report.power_flows, 1 + layer.options().max_linearisations);
    if (report.status == SafetyStatus::kSafe) {
      ++safe_count;
      EXPECT_EQ(safe, proposal);
      continue;
    }
    ++corrected;
    for (double s : {0.5, 0.9}) {
      const Eigen::VectorXd between = proposal + s * (safe - proposal);
      EXPECT_GT(TruePowerFlow(net, between).excursion, 0.0) << trial << " at " << s;
    }
  }
  EXPECT_GT(corrected, 5);  // the draws exercise both branches
  EXPECT_GT(safe_count, 5);
}

// Loads no set-points can hold in band: the layer says so and returns the
// action whose largest excursion is (within a grid step) the smallest of a
// brute-force search; it never throws.
TEST(SafetyLayer, WhenNothingHoldsTheBandTheLeastViolatingActionIsFlagged) {
  const Network net = Loaded(/*load=*/2.2, /*p_mw=*/0.0, /*keep_devices=*/{0, 3});
  SafetyLayer layer = LayerAt(net);
  const Eigen::VectorXd proposal = Eigen::Vector2d(0.0, 0.0);
  SafetyReport report;
  const Eigen::VectorXd safe = Project(layer, proposal, &report);
  ASSERT_EQ(report.status, SafetyStatus::kInfeasible) << ToString(report.status);
  EXPECT_FALSE(report.in_band());
  const Truth got = TruePowerFlow(net, safe);
  ASSERT_TRUE(got.converged);
  EXPECT_NEAR(report.excursion_pu, got.excursion, 1e-7);
  double least = 1e9;
  const int steps = 80;
  Eigen::VectorXd a(2);
  for (int i = 0; i <= steps; ++i) {
    for (int j = 0; j <= steps; ++j) {
      a[0] = net.devices[0].q_min_mvar + (net.devices[0].q_max_mvar - net.devices[0].q_min_mvar) * i / steps;
      a[1] = net.devices[1].q_min_mvar + (net.devices[1].q_max_mvar - net.devices[1].q_min_mvar) * j / steps;
      const Truth t = TruePowerFlow(net, a);
      if (t.converged) least = std::min(least, t.excursion);
    }
  }
  ASSERT_GT(least, 0.0);                   // nothing on the grid holds the band either
  EXPECT_LE(got.excursion, least + 1e-4);  // no worse than the grid's best
  EXPECT_GE(got.excursion, least - 2e-3);  // a grid step's worth of voltage
}

TEST(SafetyLayer, AnOperatingPointWithoutAPowerFlowIsAStatusNotAnError) {
  const Network net = Loaded(/*load=*/40.0, /*p_mw=*/0.0);
  SafetyLayer layer = LayerAt(net);
  const Eigen::VectorXd proposal = Eigen::VectorXd::Constant(net.DeviceCount(), 0.5);
  SafetyReport report;
  const Eigen::VectorXd safe = Project(layer, proposal, &report);
  EXPECT_EQ(report.status, SafetyStatus::kPowerFlowFailed);
  EXPECT_EQ(safe, proposal);
  EXPECT_EQ(report.power_flows, 2);  // the proposal, then idle devices
}

// A measured operating point (net injections with the devices at their
// applied set-points) is the same point as the specified injections.
TEST(SafetyLayer, AMeasuredOperatingPointIsTheSpecifiedOne) {
  Network net = Loaded(/*load=*/1.1, /*p_mw=*/0.4);
  const Eigen::VectorXd applied = Eigen::VectorXd::LinSpaced(net.DeviceCount(), -0.5, 0.7);
  Network with_applied = net;
  for (int d = 0; d < net.DeviceCount(); ++d) with_applied.devices[d].q_mvar = applied[d];
  PowerFlow pf(with_applied);
  const PowerFlowResult& r = pf.Solve();
  ASSERT_TRUE(r.converged());
  SafetyLayer measured(net);
  measured.SetMeasuredOperatingPoint(std::vector<double>(r.p_mw.data(), r.p_mw.data() + r.p_mw.size()),
                                     std::vector<double>(r.q_mvar.data(), r.q_mvar.data() + r.q_mvar.size()),
                                     std::vector<double>(applied.data(), applied.data() + applied.size()));
  SafetyLayer specified = LayerAt(net);
  const Eigen::VectorXd proposal = Eigen::VectorXd::Constant(net.DeviceCount(), -1.0);
  SafetyReport a, b;
  const Eigen::VectorXd x = Project(measured, proposal, &a), y = Project(specified, proposal, &b);
  EXPECT_EQ(a.status, b.status);
  EXPECT_LE((x - y).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_NEAR(a.vmin_pu, b.vmin_pu, 1e-7);
}

TEST(SafetyLayer, BadInputIsAnErrorNamingIt) {
  const Network net = Loaded(1.0, 0.0);
  SafetyLayer layer(net);
  const std::vector<double> q(net.DeviceCount(), 0.0);
  std::vector<double> out(net.DeviceCount());
  EXPECT_THROW(layer.Project(q.data(), out.data()), core::InputError);  // no operating point yet
  EXPECT_THROW(layer.SetMeasuredOperatingPoint({1.0}, {1.0}, q), core::InputError);
  SafetyLayer ready = LayerAt(net);
  std::vector<double> nan = q;
  nan[1] = NAN;
  EXPECT_THROW(ready.Project(nan.data(), out.data()), core::InputError);
  SafetyLayerOptions o;
  o.margin_pu = 0.06;  // no band left
  EXPECT_THROW(SafetyLayer(net, o), core::InputError);
  o = {};
  o.max_linearisations = 0;
  EXPECT_THROW(SafetyLayer(net, o), core::InputError);
  Network none = net;
  none.devices.clear();
  EXPECT_THROW(SafetyLayer(none, {}), core::InputError);
}

}  // namespace
}  // namespace vvc::grid
