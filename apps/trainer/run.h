// One training (or baseline) run of the trainer: builds the feeder, the
// scenario, the reference actions, the environment, the learner and the
// rollout pool from a TrainerConfig, then steps, learns, logs, checkpoints
// and exports into a run directory (docs/RUN_DIRECTORY.md).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "config.h"
#include "vvc/grid/network.h"
#include "vvc/grid/scenario.h"
#include "vvc/opf/reference_cache.h"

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

struct EvaluateRequest {
  std::string run_dir;                 // a finished learner run (config.yaml, policy.pt)
  std::vector<std::string> overrides;  // "key=value" onto the run's configuration
  std::string out_dir;
  bool overwrite = false;  // out_dir may already hold an evaluation
  bool quiet = false;      // no progress output, no closing table
};

// `trainer --evaluate`: the run's exported policy (policy.pt), without
// learning or exploration, on the test days (scenario.test_days after
// scenario.train_days) of the scenario the run's configuration with the
// overrides describes, with the MBO and WMBO baselines on the same steps.
// Writes out_dir/config.yaml (the evaluated configuration), days.csv and
// summary.yaml (docs/RUN_DIRECTORY.md). Bad input throws core::InputError
// before anything is written: no policy in the run, a method without one,
// no test days, a feeder whose state or device count does not fit the policy.
void RunEvaluation(const EvaluateRequest& request);

// The reference-action caches a run of `config` reads (`trainer
// --build-cache`): its network and scenario, and per cache a label and the
// cache options (the run's own reference actions, and with run.baselines the
// accurate and reference models'; each model once). Throws core::InputError
// for a bad configuration.
struct CachePlan {
  grid::Network network;
  grid::Scenario scenario;
  std::vector<std::pair<std::string, opf::ReferenceCacheOptions>> caches;
};
CachePlan PlanCaches(const TrainerConfig& config);
// The options of the cache of the model with R and X times rx_scale (1: the
// accurate model), and its label in progress lines.
opf::ReferenceCacheOptions CacheOptions(const TrainerConfig& config, double rx_scale);
std::string CacheLabel(double rx_scale);

// Reads the configuration a run directory was started with, with optional
// "key=value" overrides.
TrainerConfig LoadRunConfig(const std::string& run_dir, const std::vector<std::string>& overrides = {});
// The configuration to resume a run with: LoadRunConfig, where only run.*
// keys (length, logging, checkpoints) may be overridden, since anything else
// would change the experiment mid-way. InputError naming the key otherwise.
TrainerConfig LoadResumeConfig(const std::string& run_dir, const std::vector<std::string>& overrides);

}  // namespace vvc::apps
