// A policy held fixed on whole days of a scenario: no learning, no
// exploration. What `trainer --evaluate` runs on days a policy has not seen.
//
// Each day of `days` starts with Reset(first step of the day) and takes its
// 96 steps with the policy's set-points; a day's row is a TrainingDay whose
// train_* and test_* columns both hold the policy's results (as the
// model-based methods' rows do), with the baselines on the same steps when
// their actions are given, and no learner columns.
//
// Errors: bad days throw core::InputError before anything runs; a policy
// that returns a non-finite set-point is a core::InputError from the
// environment (a broken policy), naming the step.
#pragma once

#include <functional>
#include <vector>

#include "vvc/agents/baselines.h"
#include "vvc/agents/training.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"

namespace vvc::agents {

// Fills ActionDim() set-points (MVAr) for the environment's current state
// (env.state(), env.step()).
using PolicyFunction = std::function<void(const grid::Environment& env, double* q_mvar)>;

struct EvaluationOptions {
  grid::DayRange days;  // num_days = 0: every day of the scenario
  BaselineActions baselines;
};

std::vector<TrainingDay> EvaluateDays(const grid::Environment& prototype, const PolicyFunction& policy,
                                      const EvaluationOptions& options);

}  // namespace vvc::agents
