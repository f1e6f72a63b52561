// The trainer's commands that train or evaluate (main.cpp parses the command
// line; the work is experiment/session.h's): a run into its directory with
// stop signals, progress and TensorBoard files, and `--evaluate`.
#pragma once

#include <string>
#include <vector>

#include "config.h"

namespace vvc::apps {

struct TrainCommand {
  TrainerConfig config;
  std::string out_dir;
  experiment::RunDirectory::Mode mode = experiment::RunDirectory::Mode::kNew;
  bool quiet = false;
};

// Runs to the end, a failure, or a SIGINT/SIGTERM (stop_signals.h, which the
// caller installs): the exit code, 0 done, 1 failed (status.txt says why),
// 128 + signal when stopped with a checkpoint. Bad input throws
// core::InputError before anything is written.
int Train(const TrainCommand& command);

struct EvaluateCommand {
  std::string run_dir;
  std::vector<std::string> overrides;  // "key=value" onto the run's configuration
  std::string out_dir;
  bool overwrite = false;
  bool quiet = false;
  char** argv = nullptr;  // the command line, for a portable configuration's restart
};
// `trainer --evaluate` (experiment::EvaluateIntoDirectory); prints the table
// unless quiet. Throws core::InputError for bad input.
void Evaluate(const EvaluateCommand& command);

// Testing hook, never a configuration key: VVC_TEST_NAN_AT_UPDATE=<n> in the
// trainer's environment poisons the batch of learner update n (1-based) with
// NaN rewards (agents::TrainingOptions::test_nan_at_update), so that tests
// can exercise the NaN handling of the real binary end to end. Unset, empty
// or 0: off. InputError for a value that is not a number.
std::int64_t TestNanAtUpdateFromEnvironment();

// run.portable: the process's arithmetic made portable (agents::
// SetPortableArithmetic). OpenBLAS chooses its kernels when it loads, so a
// trainer started without OPENBLAS_CORETYPE=Haswell restarts itself with it
// (execv of `argv`, the same command); returns when the arithmetic is set.
void MakeArithmeticPortable(char** argv);

}  // namespace vvc::apps
