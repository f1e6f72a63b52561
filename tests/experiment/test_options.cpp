// ExperimentOptions::Validate: every rule across the options, named by the
// option's YAML key (each door reports the same).
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "vvc/core/error.h"
#include "vvc/experiment/options.h"
#include "vvc/grid/builtin.h"

namespace vvc::experiment {
namespace {

std::string ErrorOf(const ExperimentOptions& o) {
  try {
    o.Validate();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ExperimentOptions, DefaultsAreThePapersAndValid) {
  const ExperimentOptions o;
  EXPECT_EQ(ErrorOf(o), "");
  EXPECT_EQ(o.network.feeder, "ieee33");
  EXPECT_EQ(o.TotalSteps(), 300 * 96);
  EXPECT_DOUBLE_EQ(o.ReferenceModelError().rx_scale, 1.5);
  // The OPF follows the environment.
  EXPECT_DOUBLE_EQ(o.CacheOptions(grid::ModelError::Exact()).opf.vmax_pu, o.env.v_max_pu);
}

TEST(ExperimentOptions, RulesNameTheirKeys) {
  auto error = [](auto&& change) {
    ExperimentOptions o;
    change(o);
    return ErrorOf(o);
  };
  EXPECT_EQ(error([](ExperimentOptions& o) { o.scenario.noise = 1.5; }).rfind("scenario.noise: ", 0), 0u);
  EXPECT_EQ(error([](ExperimentOptions& o) { o.scenario.noise = 0.99; }), "");
  EXPECT_EQ(error([](ExperimentOptions& o) { o.scenario.train_days = 0; }).rfind("scenario.train_days", 0),
            0u);
  EXPECT_NE(error([](ExperimentOptions& o) { o.network.case_file = "x.m"; }).find("exactly one"),
            std::string::npos);
  EXPECT_EQ(error([](ExperimentOptions& o) {
              o.network.feeder = "";
              o.network.case_file = "x.m";
            }).rfind("network.iber_buses", 0),
            0u);
  EXPECT_EQ(error([](ExperimentOptions& o) { o.scenario.source = "npy"; }).rfind("scenario.load_file", 0),
            0u);
  EXPECT_EQ(error([](ExperimentOptions& o) { o.training.buffer_size = 10; }).rfind("agent.buffer_size", 0),
            0u);
  EXPECT_EQ(error([](ExperimentOptions& o) {
              o.training.num_envs = 1;
              o.training.num_threads = 2;
            }).rfind("workers.threads", 0),
            0u);
  EXPECT_NE(error([](ExperimentOptions& o) { o.env.cv = -1; }).find("cv"),
            std::string::npos);  // the library's words
}

// The reference model's error: the feeder's factor filled in, the rest kept;
// MBO's own model is exact; each bad value named by its key.
TEST(ExperimentOptions, TheReferenceErrorKeepsItsKindAndTakesTheFeedersFactor) {
  ExperimentOptions o;
  o.network.feeder = "ieee118";
  o.reference.error.kind = grid::ModelErrorKind::kPerLine;
  o.reference.error.per_line_seed = 4;
  o.reference.error.switched_lines = {120};
  EXPECT_EQ(ErrorOf(o), "");
  const grid::ModelError e = o.ReferenceModelError();
  EXPECT_EQ(e.kind, grid::ModelErrorKind::kPerLine);
  EXPECT_DOUBLE_EQ(e.rx_scale, 1.3);
  EXPECT_EQ(e.per_line_seed, 4u);
  EXPECT_EQ(e.switched_lines, std::vector<int>{120});
  EXPECT_EQ(
      CacheLabel(e),
      "OPF, reference model (per-line R, X (lognormal, sigma 0.2, seed 4) x 1.3; line(s) 120 switched)");
  EXPECT_EQ(CacheLabel(grid::ModelError::Uniform(1.5)), "OPF, reference model (R, X x 1.5)");
  EXPECT_EQ(CacheLabel(grid::ModelError::Exact()), "OPF, accurate model");
  o.training.method = agents::Method::kMbo;
  EXPECT_TRUE(o.OwnReferenceModel().IsExact());

  auto error = [](auto&& change) {
    ExperimentOptions x;
    change(x.reference.error);
    return ErrorOf(x);
  };
  EXPECT_EQ(error([](grid::ModelError& m) { m.rx_scale = -1; }).rfind("algorithm.rx_scale: ", 0), 0u);
  EXPECT_EQ(error([](grid::ModelError& m) { m.load_scale = 0; }).rfind("algorithm.model_load_scale: ", 0),
            0u);
  EXPECT_EQ(error([](grid::ModelError& m) { m.per_line_spread = 5; }).rfind("algorithm.per_line_spread: ", 0),
            0u);
  EXPECT_EQ(error([](grid::ModelError& m) {
              m.kind = grid::ModelErrorKind::kLines;
            }).rfind("algorithm.error_lines: ", 0),
            0u);
  EXPECT_EQ(error([](grid::ModelError& m) { m.lines = {3}; }).rfind("algorithm.error_lines: ", 0), 0u);
  EXPECT_EQ(
      error([](grid::ModelError& m) { m.switched_lines = {-2}; }).rfind("algorithm.switched_lines: ", 0), 0u);
  EXPECT_EQ(error([](grid::ModelError& m) {
              m.switched_lines = {3, 3};
            }).rfind("algorithm.reference_error: ", 0),
            0u);
}

// A case file or a caller's network has no default reference model: the
// residual methods and WMBO need algorithm.rx_scale there, whatever the
// file's name (a copy of case33bw.m is not the built-in feeder).
TEST(ExperimentOptions, ANetworkThatIsNotBuiltInHasNoDefaultReferenceModel) {
  ExperimentOptions o;
  o.network.feeder = "";
  o.network.network = std::make_shared<const grid::Network>(grid::BuiltinFeeder("ieee33"));
  EXPECT_FALSE(o.HasReferenceModel());
  EXPECT_NE(ErrorOf(o).find("algorithm.rx_scale"), std::string::npos);  // wm_sac, the default
  o.training.method = agents::Method::kSac;
  EXPECT_EQ(ErrorOf(o), "");
  o.training.method = agents::Method::kMbo;  // the accurate model: no reference model needed
  EXPECT_EQ(ErrorOf(o), "");
  o.training.method = agents::Method::kWmSac;
  o.reference.error.rx_scale = 1.5;
  EXPECT_EQ(ErrorOf(o), "");
  EXPECT_DOUBLE_EQ(o.ReferenceModelError().rx_scale, 1.5);
  EXPECT_EQ(o.FeederLabel(), o.network.network->name);
}

}  // namespace
}  // namespace vvc::experiment
