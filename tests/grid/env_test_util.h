// Helpers of the environment tests.
#pragma once

#include <unistd.h>

#include <memory>
#include <string>

#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"

namespace vvc::test {

inline std::string SharedData(const std::string& rel) { return std::string(VVC_SHARED_DATA) + "/" + rel; }

// A scratch path under /tmp unique to this process.
inline std::string TempPath(const std::string& name) {
  return "/tmp/vvc_env_test_" + std::to_string(::getpid()) + "_" + name;
}

inline std::shared_ptr<const grid::Scenario> NoisyScenario(const grid::Network& net, int days,
                                                           std::uint64_t seed) {
  grid::ScenarioOptions o;
  o.num_days = days;
  o.seed = seed;
  return std::make_shared<const grid::Scenario>(grid::BuiltinScenario(net, o));
}

}  // namespace vvc::test
