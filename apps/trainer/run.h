// One training (or baseline) run of the trainer: builds the feeder, the
// scenario, the reference actions, the environment, the learner and the
// rollout pool from a TrainerConfig, then steps, learns, logs, checkpoints
// and exports into a run directory (docs/RUN_DIRECTORY.md).
#pragma once

#include <string>
#include <vector>

#include "config.h"

namespace vvc::apps {

enum class RunOutcome { kDone, kFailed };

struct RunRequest {
  TrainerConfig config;
  std::string out_dir;
  bool resume = false;  // continue from out_dir/checkpoint.bin
  bool quiet = false;   // no progress output
};

// Runs to the end (or to a failure). Bad input throws core::InputError before
// anything is written; numerical failures (NaN in training) end as kFailed
// with status.txt saying why and the last good checkpoint kept.
RunOutcome RunTraining(const RunRequest& request);

// Reads the configuration a run directory was started with, with optional
// "key=value" overrides.
TrainerConfig LoadRunConfig(const std::string& run_dir, const std::vector<std::string>& overrides = {});

}  // namespace vvc::apps
