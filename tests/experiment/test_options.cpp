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
  EXPECT_DOUBLE_EQ(o.ReferenceModelRxScale(), 1.5);
  EXPECT_DOUBLE_EQ(o.CacheOptions(1.0).opf.vmax_pu, o.env.v_max_pu);  // the OPF follows the environment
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
  o.reference.rx_scale = 1.5;
  EXPECT_EQ(ErrorOf(o), "");
  EXPECT_DOUBLE_EQ(o.ReferenceModelRxScale(), 1.5);
  EXPECT_EQ(o.FeederLabel(), o.network.network->name);
}

}  // namespace
}  // namespace vvc::experiment
