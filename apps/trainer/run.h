// One training (or baseline) run of the trainer: builds the feeder, the
// scenario, the reference actions, the environment, the learner and the
// rollout pool from a TrainerConfig, then steps, learns, logs, checkpoints
// and exports into a run directory (docs/RUN_DIRECTORY.md).
#pragma once

#include <string>
#include <vector>

#include "config.h"

namespace vvc::apps {

enum class RunOutcome {
  kDone,
  kFailed,
  kInterrupted,  // a stop signal (stop_signals.h): checkpoint written, status.txt "interrupted"
};

struct RunRequest {
  TrainerConfig config;
  std::string out_dir;
  bool resume = false;     // continue from out_dir/checkpoint.bin
  bool overwrite = false;  // a new run may replace the run already in out_dir
  bool quiet = false;      // no progress output
};

// Runs to the end (or to a failure or a stop signal). The run directory is
// held (core::DirectoryLock) for the whole run. Bad input throws
// core::InputError before anything is written: a directory in use by another
// process, or one that already holds a run when neither resume nor overwrite
// is set. Numerical failures (NaN in training) end as kFailed with
// status.txt saying why and the last good checkpoint kept. A SIGINT/SIGTERM
// while a StopSignals lives ends the run after its current step as
// kInterrupted, with a checkpoint that --resume continues bit for bit.
RunOutcome RunTraining(const RunRequest& request);

// Reads the configuration a run directory was started with, with optional
// "key=value" overrides.
TrainerConfig LoadRunConfig(const std::string& run_dir, const std::vector<std::string>& overrides = {});

}  // namespace vvc::apps
