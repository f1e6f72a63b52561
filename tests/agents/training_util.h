// Helpers of the training-library tests (test_training.cpp, test_baselines.cpp):
// a small 33-bus environment, tiny learner options and an observer that keeps
// everything a run reports, for bit-for-bit comparisons.
#pragma once

#include <memory>
#include <vector>

#include "vvc/agents/training.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"

namespace vvc::agents::test {

// The built-in 33-bus feeder over `days` days of its built-in profiles (seed 3).
inline grid::Environment MakeEnv(int days, bool normalize = true) {
  const grid::Network net = grid::BuiltinFeeder("ieee33");
  grid::ScenarioOptions so;
  so.num_days = days;
  so.seed = 3;
  grid::EnvironmentOptions eo;
  eo.normalize_state = normalize;
  return grid::Environment(net, std::make_shared<const grid::Scenario>(grid::BuiltinScenario(net, so)), eo);
}

// A run of `total_steps` steps with 2 x 32 networks, batch 16 and 48 random
// steps first: the learning phase in a few hundred steps.
inline TrainingOptions SmallOptions(Method method, int total_steps) {
  TrainingOptions o;
  o.method = method;
  o.lambda = 0.3;
  o.total_steps = total_steps;
  o.initial_random_steps = 48;
  o.buffer_size = 1000;
  o.seed = 5;
  for (auto* hidden : {&o.sac.actor_hidden, &o.sac.critic_hidden, &o.td3.actor_hidden, &o.td3.critic_hidden})
    *hidden = {32, 32};
  o.sac.batch_size = o.td3.batch_size = 16;
  return o;
}

// Everything a run reports, kept for bit-for-bit comparison.
struct Recorder : TrainingObserver {
  std::vector<TrainingStep> steps;
  std::vector<double> losses;  // critic loss, actor loss, alpha per update
  std::vector<TrainingDay> days;
  void OnRound(const TrainingRound& round) override {
    steps.insert(steps.end(), round.steps.begin(), round.steps.end());
    for (const UpdateStats& u : round.updates) {
      losses.push_back(u.critic_loss);
      losses.push_back(u.actor_loss);
      losses.push_back(u.alpha);
    }
  }
  void OnDay(const TrainingDay& day) override { days.push_back(day); }
};

}  // namespace vvc::agents::test
