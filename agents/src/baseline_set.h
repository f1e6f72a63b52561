// The evaluators of a run's baselines (baselines.h), filling each step's
// (TrainingStep::mbo / wmbo / volt_var / droop). Private to agents: the
// training loop and the evaluation share it. Thread-safety: one thread.
#pragma once

#include <optional>

#include "vvc/agents/baselines.h"
#include "vvc/agents/training.h"

namespace vvc::agents::detail {

class Baselines {
 public:
  Baselines(const grid::Environment& env, const BaselineActions& actions) {
    if (actions.mbo) mbo_.emplace(env, *actions.mbo);
    if (actions.wmbo) wmbo_.emplace(env, *actions.wmbo);
    if (actions.volt_var) volt_var_.emplace(env, *actions.volt_var);
    if (actions.droop) droop_.emplace(env, *actions.droop);
  }

  // The baselines at s.step.
  void Fill(TrainingStep& s) {
    if (mbo_) s.mbo = mbo_->At(s.step);
    if (wmbo_) s.wmbo = wmbo_->At(s.step);
    if (volt_var_) s.volt_var = volt_var_->At(s.step);
    if (droop_) s.droop = droop_->At(s.step);
  }

 private:
  std::optional<BaselineEvaluator> mbo_, wmbo_, volt_var_, droop_;
};

}  // namespace vvc::agents::detail
