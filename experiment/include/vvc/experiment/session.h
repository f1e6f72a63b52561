// An experiment trained into a run directory (docs/RUN_DIRECTORY.md): the
// directory taken (run_directory.h), the resolved configuration written,
// every step's and day's rows appended, checkpoints every few days and at a
// stop, the policy exported, summary.yaml and status.txt at the end, and
// --resume from the last checkpoint bit for bit. The trainer and Python's
// vvc.train(out=...) both run this; what only a program with a terminal does
// (progress bars, TensorBoard files, notes on stderr) it adds through
// SessionHooks.
//
// Errors: bad input throws core::InputError before anything in the directory
// changes (a directory in use, holding a run without overwrite, holding
// files vvc did not write, no checkpoint to resume from); I/O errors throw
// core::IoError. A run that fails in training (NaN) returns kFailed with
// status.txt saying why and its last good checkpoint kept; a `stop` returning
// true ends it after the current round with a checkpoint (kStopped).
// Changes no process-wide state (signals, threads: the caller's).
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "vvc/experiment/experiment.h"
#include "vvc/experiment/run_directory.h"

namespace vvc::experiment {

// run.name, run.checkpoint_every_days, run.export_policy, run.log_every_steps:
// how a run directory is kept (the experiment itself does not depend on them).
struct SessionOptions {
  std::string name = "run";        // the run's label; the trainer's default directory is runs/<name>
  int checkpoint_every_days = 10;  // 0: only at the end and at a stop
  bool export_policy = true;       // policy.pt at the end (learning methods)
  int log_every_steps = 96;        // progress lines when not on a terminal (hooks)
};

// What a program adds to a session; every method may be left alone. Called
// on the session's thread.
class SessionHooks : public BuildObserver {
 public:
  // The directory is taken and the experiment built; `resumed` with the
  // checkpoint's days and learner updates (a TensorBoard writer drops what
  // came after them; 0 and 0 for a run that starts again from step 0).
  // Returns lines for the run's log (repairs made).
  virtual std::vector<std::string> OnStart(RunDirectory& dir, bool resumed, std::int64_t days,
                                           std::int64_t updates) {
    return {};
  }
  virtual void OnRound(const agents::TrainingRound& round, const agents::TrainingCounters& counters,
                       const std::vector<Day>& days) {}
  virtual void OnDay(const Day& day) {}
  virtual void OnFlush() {}  // before every checkpoint: write out what is buffered
  virtual void OnEnd(const ExperimentSummary& summary, const std::string& results_table) {}
  // Something the user should see now ("was interrupted; resuming").
  virtual void OnNote(const std::string& line) {}
};

struct SessionRequest {
  ExperimentOptions experiment;
  SessionOptions session;
  std::string config_text;    // the resolved configuration, written as config.yaml (a new run)
  std::string config_source;  // where it came from, for the log
  std::string dir;
  RunDirectory::Mode mode = RunDirectory::Mode::kNew;
  std::function<bool()> stop;     // checked between rounds
  SessionHooks* hooks = nullptr;  // may be null
};

ExperimentSummary RunSession(const SessionRequest& request);

// summary.yaml's contents for a run of `options` that ended as `summary`
// with `status` ("done", "failed", "interrupted"): its identity, counters,
// wall time and the final means (ResultKeys). Python's vvc.train result
// holds the same keys.
SummaryFile SummaryOf(const ExperimentOptions& options, const ExperimentSummary& summary,
                      const std::string& status);

struct EvaluationRequest {
  ExperimentOptions experiment;  // the run's configuration with the user's overrides
  std::string config_text;       // it, written as config.yaml
  std::string config_source;
  std::string run_dir;     // the evaluated run (its policy.pt)
  std::string out_dir;     // never the run's own directory
  bool overwrite = false;  // out_dir may hold an evaluation already
  BuildObserver* observer = nullptr;
};
// `trainer --evaluate`: Evaluate() on the run's policy, written as
// out_dir/config.yaml, days.csv, summary.yaml and log.txt. InputError before
// anything is written: no policy (not finished, or a method without one),
// out_dir the run's own directory, a directory refused by RunDirectory::Take.
EvaluationSummary EvaluateIntoDirectory(const EvaluationRequest& request);

}  // namespace vvc::experiment
