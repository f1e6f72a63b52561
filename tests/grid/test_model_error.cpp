// Reference-model errors (grid/model_error.h): each kind against the network
// edited by hand, the per-line factors against their distributions, and the
// errors a user can make.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <string>

#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/model_error.h"
#include "vvc/grid/opendss.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/three_phase.h"

namespace vvc::grid {
namespace {

std::string ErrorOf(const Network& net, const ModelError& e) {
  try {
    ApplyModelError(net, e);
  } catch (const core::InputError& error) {
    return error.what();
  }
  return "";
}

TEST(ModelError, TheUniformErrorIsThePapersScaledImpedanceBitForBit) {
  const Network net = BuiltinNetwork("ieee33");
  const Network model = ApplyModelError(net, ModelError::Uniform(1.5));
  const Network paper = WithScaledImpedance(net, 1.5);
  ASSERT_EQ(model.branches.size(), paper.branches.size());
  for (size_t l = 0; l < model.branches.size(); ++l) {
    EXPECT_EQ(model.branches[l].r_pu, paper.branches[l].r_pu);
    EXPECT_EQ(model.branches[l].x_pu, paper.branches[l].x_pu);
    EXPECT_EQ(model.branches[l].in_service, paper.branches[l].in_service);
  }
  EXPECT_EQ(model.TotalLoadMw(), net.TotalLoadMw());
  EXPECT_TRUE(ModelError::Uniform(1.5).IsUniformOnly());
  EXPECT_FALSE(ModelError::Uniform(1.5).IsExact());
  EXPECT_TRUE(ModelError::Exact().IsExact());
  EXPECT_EQ(ModelError::Uniform(1.5).Label(), "R, X x 1.5");
  EXPECT_EQ(ModelError::Exact().Label(), "exact");
}

TEST(ModelError, PerLineFactorsScaleEachBranchAndAreFixedByTheirSeed) {
  const Network net = BuiltinNetwork("ieee118");
  ModelError e;
  e.kind = ModelErrorKind::kPerLine;
  e.rx_scale = 1.2;
  e.per_line_spread = 0.3;
  e.per_line_seed = 5;
  const std::vector<double> f = PerLineFactors(e, static_cast<int>(net.branches.size()));
  const Network model = ApplyModelError(net, e);
  for (size_t l = 0; l < net.branches.size(); ++l) {
    EXPECT_DOUBLE_EQ(model.branches[l].r_pu, net.branches[l].r_pu * 1.2 * f[l]) << l;
    EXPECT_DOUBLE_EQ(model.branches[l].x_pu, net.branches[l].x_pu * 1.2 * f[l]) << l;
  }
  EXPECT_EQ(PerLineFactors(e, 50), std::vector<double>(f.begin(), f.begin() + 50));  // a prefix: per branch
  ModelError other = e;
  other.per_line_seed = 6;
  EXPECT_NE(PerLineFactors(other, 50), PerLineFactors(e, 50));
  EXPECT_NE(other, e);
  EXPECT_EQ(e.Label(), "per-line R, X (lognormal, sigma 0.3, seed 5) x 1.2");
}

// ln f ~ N(0, sigma^2) and f ~ U(1 - s, 1 + s): moments of 200,000 draws
// within 5 standard errors.
TEST(ModelError, PerLineFactorsFollowTheirDistributions) {
  constexpr int kDraws = 200000;
  ModelError e;
  e.kind = ModelErrorKind::kPerLine;
  e.per_line_spread = 0.25;
  std::vector<double> f = PerLineFactors(e, kDraws);
  double mean = 0, var = 0;
  for (double v : f) mean += std::log(v);
  mean /= kDraws;
  for (double v : f) var += (std::log(v) - mean) * (std::log(v) - mean);
  var /= kDraws - 1;
  const double s2 = 0.25 * 0.25;
  EXPECT_NEAR(mean, 0.0, 5 * std::sqrt(s2 / kDraws));
  EXPECT_NEAR(var, s2, 5 * s2 * std::sqrt(2.0 / kDraws));

  e.per_line_distribution = PerLineDistribution::kUniform;
  e.per_line_spread = 0.4;
  f = PerLineFactors(e, kDraws);
  mean = std::accumulate(f.begin(), f.end(), 0.0) / kDraws;
  var = 0;
  for (double v : f) {
    ASSERT_GE(v, 0.6);
    ASSERT_LT(v, 1.4);
    var += (v - mean) * (v - mean);
  }
  var /= kDraws - 1;
  const double u2 = 0.8 * 0.8 / 12.0;
  EXPECT_NEAR(mean, 1.0, 5 * std::sqrt(u2 / kDraws));
  EXPECT_NEAR(var, u2, 5 * u2 * std::sqrt(0.8 / kDraws));  // the uniform's variance of s^2: 4/5 u2^2 / n
}

TEST(ModelError, GivenLinesAloneAreScaled) {
  const Network net = BuiltinNetwork("ieee33");
  ModelError e;
  e.kind = ModelErrorKind::kLines;
  e.rx_scale = 2.0;
  e.lines = {3, 7};
  const Network model = ApplyModelError(net, e);
  for (size_t l = 0; l < net.branches.size(); ++l) {
    const double k = (l == 3 || l == 7) ? 2.0 : 1.0;
    EXPECT_EQ(model.branches[l].r_pu, net.branches[l].r_pu * k) << l;
    EXPECT_EQ(model.branches[l].x_pu, net.branches[l].x_pu * k) << l;
  }
  EXPECT_EQ(e.Label(), "R, X of line(s) 3, 7 x 2");
}

// case33bw's branches 32..36 are its five tie lines (open): closing one in
// the model makes a loop whose power flow differs from the radial feeder's;
// opening the line into bus 18 leaves it (and the buses beyond) without the
// slack, which the model refuses, naming it.
TEST(ModelError, SwitchedLinesChangeTheModelsTopologyAndAnIslandIsAnError) {
  const Network net = BuiltinNetwork("ieee33");
  ASSERT_EQ(net.branches.size(), 37u);
  for (int l = 32; l < 37; ++l) ASSERT_FALSE(net.branches[l].in_service) << l;
  ModelError e = ModelError::Exact();
  e.switched_lines = {33};
  const Network model = ApplyModelError(net, e);
  EXPECT_TRUE(model.branches[33].in_service);
  EXPECT_FALSE(e.IsUniformOnly());
  EXPECT_EQ(e.Label(), "line(s) 33 switched");
  PowerFlow truth(net), meshed(model);
  const PowerFlowResult& a = truth.Solve();
  const double loss_radial = a.loss_mw, vmin_radial = a.vm_pu.minCoeff();
  const PowerFlowResult& b = meshed.Solve();
  ASSERT_TRUE(b.converged());
  // A closed tie shares the load between two paths: less loss, higher voltages.
  EXPECT_LT(b.loss_mw, loss_radial - 1e-3);
  EXPECT_GT(b.vm_pu.minCoeff(), vmin_radial);

  e.switched_lines = {16};  // bus 17 -> 18: bus 18 is a leaf
  const std::string island = ErrorOf(net, e);
  EXPECT_NE(island.find("reference model"), std::string::npos) << island;
  EXPECT_NE(island.find("18"), std::string::npos) << island;
  e.switched_lines = {37};
  EXPECT_NE(ErrorOf(net, e).find("switched_lines has branch 37, the network has branches 0..36"),
            std::string::npos)
      << ErrorOf(net, e);
}

TEST(ModelError, TheLoadScaleScalesTheModelsLoadsOnly) {
  const Network net = BuiltinNetwork("ieee69");
  ModelError e = ModelError::Uniform(1.5);
  e.load_scale = 0.8;
  const Network model = ApplyModelError(net, e);
  EXPECT_NEAR(model.TotalLoadMw(), 0.8 * net.TotalLoadMw(), 1e-12);
  EXPECT_NEAR(model.TotalLoadMvar(), 0.8 * net.TotalLoadMvar(), 1e-12);
  EXPECT_EQ(model.branches[5].r_pu, net.branches[5].r_pu * 1.5);
  EXPECT_EQ(e.Label(), "R, X x 1.5; loads x 0.8");
}

TEST(ModelError, BadErrorsAreInputErrorsNamingTheField) {
  const Network net = BuiltinNetwork("ieee33");
  auto error_of = [&](auto edit) {
    ModelError e;
    edit(e);
    return ErrorOf(net, e);
  };
  EXPECT_NE(error_of([](ModelError& e) { e.rx_scale = 0; }).find("rx_scale"), std::string::npos);
  EXPECT_NE(error_of([](ModelError& e) { e.load_scale = -1; }).find("load_scale"), std::string::npos);
  EXPECT_NE(error_of([](ModelError& e) { e.per_line_spread = 4; }).find("sigma"), std::string::npos);
  EXPECT_NE(error_of([](ModelError& e) {
              e.per_line_distribution = PerLineDistribution::kUniform;
              e.per_line_spread = 1.0;
            }).find("half-width"),
            std::string::npos);
  EXPECT_NE(error_of([](ModelError& e) { e.kind = ModelErrorKind::kLines; }).find("needs the lines"),
            std::string::npos);
  EXPECT_NE(error_of([](ModelError& e) { e.lines = {2}; }).find("kind 'lines'"), std::string::npos);
  EXPECT_NE(error_of([](ModelError& e) { e.switched_lines = {33, 33}; }).find("twice"), std::string::npos);
  EXPECT_NE(error_of([](ModelError& e) { e.switched_lines = {-1}; }).find("0-based"), std::string::npos);
  EXPECT_THROW(ParseModelErrorKind("gaussian"), core::InputError);
  EXPECT_EQ(ParseModelErrorKind("per_line"), ModelErrorKind::kPerLine);
  EXPECT_EQ(ParsePerLineDistribution("uniform"), PerLineDistribution::kUniform);
}

TEST(ModelError, EqualityIgnoresTheFieldsItsKindDoesNotUse) {
  ModelError a = ModelError::Uniform(1.3), b = a;
  b.per_line_seed = 9;
  b.per_line_spread = 0.7;
  EXPECT_EQ(a, b);  // uniform: the per-line fields are unused
  b.kind = ModelErrorKind::kPerLine;
  EXPECT_NE(a, b);
  b = a;
  b.load_scale = 1.1;
  EXPECT_NE(a, b);
}

}  // namespace
}  // namespace vvc::grid

namespace vvc::grid {
namespace {

// On a three-phase view the errors act on its feeder's lines: every entry of
// a line's impedance matrix (shunts, transformers and the source kept), the
// per-line factors in the script's line order, switched statuses; the view
// itself (positions, devices) is the network's, its loads scaled; a switch
// that alone reaches some nodes (IEEE 123's sw7 to 300_open) is refused.
TEST(ModelError, OnAThreePhaseViewTheFeedersLinesCarryTheError) {
  const Network view = ThreePhaseNetwork(BuiltinOpenDss("ieee123"), {}, "ieee123");
  const MultiphaseNetwork& lines_of = view.three_phase->network;
  const int count = ModelErrorLineCount(view);
  ASSERT_EQ(count, static_cast<int>(lines_of.lines.size()));
  ASSERT_GT(count, 100);

  const Network uniform = ApplyModelError(view, ModelError::Uniform(1.5));
  ASSERT_TRUE(uniform.IsThreePhase());
  ASSERT_NE(uniform.three_phase, view.three_phase);
  for (int l = 0; l < count; ++l) {
    const MpLine &a = lines_of.lines[l], &b = uniform.three_phase->network.lines[l];
    EXPECT_EQ((b.z_ohm - a.z_ohm * 1.5).cwiseAbs().maxCoeff(), 0.0) << a.name;
    EXPECT_EQ((b.y_shunt - a.y_shunt).cwiseAbs().maxCoeff(), 0.0) << a.name;
  }
  for (size_t t = 0; t < lines_of.transformers.size(); ++t)
    EXPECT_EQ(uniform.three_phase->network.transformers[t].xhl_percent, lines_of.transformers[t].xhl_percent);
  EXPECT_EQ(uniform.BusCount(), view.BusCount());
  EXPECT_EQ(uniform.DeviceCount(), view.DeviceCount());

  ModelError per_line;
  per_line.kind = ModelErrorKind::kPerLine;
  per_line.per_line_spread = 0.3;
  per_line.per_line_seed = 4;
  const std::vector<double> f = PerLineFactors(per_line, count);
  const Network scattered = ApplyModelError(view, per_line);
  for (int l = 0; l < count; ++l) {
    const MpLine &a = lines_of.lines[l], &b = scattered.three_phase->network.lines[l];
    EXPECT_NEAR((b.z_ohm - a.z_ohm * f[l]).cwiseAbs().maxCoeff(), 0.0,
                1e-15 * (1 + a.z_ohm.cwiseAbs().maxCoeff()));
  }

  ModelError loads;
  loads.load_scale = 0.8;
  const Network lighter = ApplyModelError(view, loads);
  for (int i = 0; i < view.BusCount(); ++i)
    EXPECT_DOUBLE_EQ(lighter.buses[i].pd_mw, 0.8 * view.buses[i].pd_mw);

  int sw7 = -1;
  for (int l = 0; l < count; ++l) sw7 = lines_of.lines[l].name == "sw7" ? l : sw7;
  ASSERT_GE(sw7, 0);
  ModelError open;
  open.switched_lines = {sw7};
  EXPECT_THROW(ApplyModelError(view, open), core::InputError);
  open.switched_lines = {count};  // out of range: named by Validate
  EXPECT_THROW(ApplyModelError(view, open), core::InputError);
}

}  // namespace
}  // namespace vvc::grid
