// Every configuration shipped in configs/ loads: run configs through the
// trainer's checks, sweep specs through the sweep's and then every trial they
// expand to (so a renamed key cannot break a documented command unnoticed).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "config.h"
#include "sweep_spec.h"
#include "yaml_reader.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;

TEST(ShippedConfigs, AllLoad) {
  int runs = 0, sweeps = 0, trials = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(VVC_SOURCE_DIR) / "configs")) {
    const std::string path = entry.path().string();
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(path);
    if (entry.path().filename().string().rfind("sweep_", 0) == 0) {
      const SweepSpec spec = LoadSweepSpec(path);
      for (const Trial& t : ExpandTrials(spec)) {
        SCOPED_TRACE(t.name);
        YamlReader reader = YamlReader::FromFile(spec.base_config);
        for (const auto& [key, value] : t.overrides) reader.Override(key + "=" + value);
        EXPECT_NO_THROW(LoadTrainerConfig(reader));
        ++trials;
      }
      ++sweeps;
    } else {
      YamlReader reader = YamlReader::FromFile(path);
      EXPECT_NO_THROW(LoadTrainerConfig(reader));
      ++runs;
    }
  }
  // quickstart plus five methods on three feeders; CI, quick, lambda and comparison sweeps.
  EXPECT_GE(runs, 16);
  EXPECT_GE(sweeps, 8);
  EXPECT_GT(trials, sweeps);
}

}  // namespace
}  // namespace vvc::apps
