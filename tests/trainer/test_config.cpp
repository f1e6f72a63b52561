#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "config.h"
#include "vvc/core/error.h"
#include "yaml_reader.h"

namespace vvc::apps {
namespace {

// The InputError message of loading `yaml`, or "" if it loaded.
std::string ErrorOf(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  try {
    YamlReader r = YamlReader::FromString(yaml, "test.yaml");
    for (const auto& o : overrides) r.Override(o);
    LoadTrainerConfig(r);
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TrainerConfig, DefaultsAreThePapers) {
  YamlReader r = YamlReader::FromString("network:\n  feeder: ieee33\n", "t.yaml");
  const TrainerConfig c = LoadTrainerConfig(r);
  EXPECT_EQ(c.agent.hidden, (std::vector<int>{512, 512}));
  EXPECT_EQ(c.agent.batch_size, 128);
  EXPECT_EQ(c.agent.buffer_size, 30000);
  EXPECT_DOUBLE_EQ(c.agent.actor_lr, 1e-4);
  EXPECT_DOUBLE_EQ(c.agent.critic_lr, 3e-4);
  EXPECT_DOUBLE_EQ(c.agent.alpha_lr, 3e-4);
  EXPECT_EQ(c.agent.initial_random_steps, 960);
  EXPECT_EQ(c.agent.updates_per_step, 4);
  EXPECT_DOUBLE_EQ(c.env.cv, 50.0);
  EXPECT_EQ(c.scenario.train_days, 300);
  EXPECT_DOUBLE_EQ(c.agent.gamma, 0.0);
  EXPECT_EQ(c.TotalSteps(), 300 * 96);
}

TEST(TrainerConfig, ResolvedYamlRoundTrips) {
  YamlReader r = YamlReader::FromString(
      "network: {feeder: ieee69}\nalgorithm: {name: wm_sac_w, lambda: 0.7}\nagent: {hidden: [32, 16]}\n",
      "t.yaml");
  const TrainerConfig a = LoadTrainerConfig(r);
  YamlReader again = YamlReader::FromString(ToYaml(a), "resolved.yaml");
  const TrainerConfig b = LoadTrainerConfig(again);
  auto body = [](const std::string& yaml) { return yaml.substr(yaml.find('\n')); };  // minus the source line
  EXPECT_EQ(body(ToYaml(b)), body(ToYaml(a)));
  EXPECT_EQ(b.network.feeder, "ieee69");
  EXPECT_EQ(b.algorithm.name, Algorithm::kWmSacW);
  EXPECT_DOUBLE_EQ(b.algorithm.lambda, 0.7);
  EXPECT_EQ(b.agent.hidden, (std::vector<int>{32, 16}));
}

TEST(TrainerConfig, UnknownKeyIsNamedWithTheKnownOnes) {
  const std::string e = ErrorOf("agent:\n  batchsize: 64\n");
  EXPECT_NE(e.find("test.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("agent.batchsize"), std::string::npos) << e;
  EXPECT_NE(e.find("batch_size"), std::string::npos) << e;  // the suggestion list
  EXPECT_NE(ErrorOf("agnet:\n  batch_size: 64\n").find("unknown key 'agnet'"), std::string::npos);
}

TEST(TrainerConfig, WrongTypeNamesKeyAndExpectation) {
  const std::string e = ErrorOf("agent:\n  batch_size: many\n");
  EXPECT_NE(e.find("agent.batch_size"), std::string::npos) << e;
  EXPECT_NE(e.find("integer"), std::string::npos) << e;
  EXPECT_NE(ErrorOf("env:\n  normalize_state: maybe\n").find("true or false"), std::string::npos);
  EXPECT_NE(ErrorOf("agent:\n  hidden: {a: 1}\n").find("list"), std::string::npos);
}

TEST(TrainerConfig, OutOfRangeValues) {
  EXPECT_NE(ErrorOf("algorithm:\n  lambda: -0.1\n").find("algorithm.lambda"), std::string::npos);
  EXPECT_NE(ErrorOf("algorithm:\n  lambda: 1.5\n").find("[0, 1]"), std::string::npos);
  EXPECT_NE(ErrorOf("agent:\n  batch_size: 0\n").find("agent.batch_size"), std::string::npos);
  const std::string small_buffer = ErrorOf("agent:\n  batch_size: 256\n  buffer_size: 100\n");
  EXPECT_NE(small_buffer.find("agent.buffer_size"), std::string::npos) << small_buffer;
  EXPECT_NE(ErrorOf("algorithm:\n  name: ppo\n").find("wm_sac"), std::string::npos);  // lists the allowed
  EXPECT_NE(ErrorOf("network:\n  feeder: ieee13\n").find("ieee118"), std::string::npos);
  EXPECT_NE(ErrorOf("scenario:\n  noise: 2\n").find("scenario.noise"), std::string::npos);
  EXPECT_NE(ErrorOf("workers:\n  count: 1\n  threads: 2\n").find("workers.threads"), std::string::npos);
}

TEST(TrainerConfig, MalformedYamlNamesFileAndLine) {
  const std::string e = ErrorOf("agent:\n  batch_size: [1, 2\nenv: {\n");
  EXPECT_NE(e.find("test.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("malformed YAML"), std::string::npos) << e;
  EXPECT_NE(ErrorOf("- just\n- a list\n").find("mapping"), std::string::npos);
}

TEST(TrainerConfig, FuzzerFindingsAreInputErrors) {
  // Found by tests/fuzz/fuzz_config (an anchored mapping used as a key made
  // yaml-cpp throw past the reader); every corpus file must load or be an
  // InputError, never another exception.
  const std::string dir = std::string(VVC_SOURCE_DIR) + "/tests/fuzz/corpus/config/";
  for (const char* name : {"regression-anchor-key.yaml", "quickstart.yaml", "small.yaml"}) {
    std::ifstream in(dir + name);
    std::stringstream text;
    text << in.rdbuf();
    ASSERT_FALSE(text.str().empty()) << name;
    EXPECT_NO_FATAL_FAILURE(ErrorOf(text.str())) << name;
  }
  EXPECT_NE(ErrorOf("? [a, b]\n: 1\n").find("not a plain name"), std::string::npos);
}

TEST(TrainerConfig, MissingFile) {
  try {
    YamlReader::FromFile("/nonexistent/config.yaml");
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/config.yaml"), std::string::npos);
  }
}

TEST(TrainerConfig, OverridesApplyAndAreChecked) {
  YamlReader r = YamlReader::FromString("network: {feeder: ieee33}\n", "t.yaml");
  r.Override("agent.batch_size=64");
  r.Override("agent.hidden=[8, 8]");
  r.Override("algorithm.name=sac");
  const TrainerConfig c = LoadTrainerConfig(r);
  EXPECT_EQ(c.agent.batch_size, 64);
  EXPECT_EQ(c.agent.hidden, (std::vector<int>{8, 8}));
  EXPECT_EQ(c.algorithm.name, Algorithm::kSac);
  EXPECT_NE(ErrorOf("", {"agent.nope=1"}).find("agent.nope"), std::string::npos);
  EXPECT_NE(ErrorOf("", {"no_equals_sign"}).find("key=value"), std::string::npos);
}

TEST(TrainerConfig, CaseFileNeedsDevices) {
  EXPECT_NE(ErrorOf("network:\n  case_file: x.m\n").find("network.iber_buses"), std::string::npos);
  EXPECT_NE(ErrorOf("network:\n  case_file: x.m\n  feeder: ieee33\n").find("exactly one"), std::string::npos);
}

}  // namespace
}  // namespace vvc::apps
