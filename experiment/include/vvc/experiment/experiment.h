// An experiment as a library call: ExperimentOptions in, the feeder, its
// scenario, the reference OPF's actions and the baselines built from them
// (build.h), then Run(observer) -> ExperimentSummary; and a saved policy on
// other days (Evaluate).
//
// Nothing here writes files but the reference-action cache (opf/
// reference_cache.h), or changes process-wide state (threads, signals, the
// allocator: agents::SetComputeThreads is the caller's), or reads the
// environment. A run directory is session.h's.
//
// Errors: bad options and inputs throw core::InputError (the option named by
// its YAML key) before anything runs; an unreadable file or a failed cache
// build core::IoError. During Run, numerical trouble is a status
// (ExperimentStatus::kFailed with the message), as in agents/training.h.
// Thread-safety: one thread per Experiment.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vvc/agents/baselines.h"
#include "vvc/agents/training.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/provenance.h"
#include "vvc/experiment/build.h"
#include "vvc/experiment/options.h"
#include "vvc/experiment/summary.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/network.h"
#include "vvc/grid/scenario.h"
#include "vvc/opf/reference_cache.h"

namespace vvc::experiment {

class Experiment {
 public:
  // Validates the options and builds everything a run needs (the caches
  // included, which may take a minute on a new scenario).
  explicit Experiment(const ExperimentOptions& options, BuildObserver* observer = nullptr);
  ~Experiment();
  Experiment(const Experiment&) = delete;
  Experiment& operator=(const Experiment&) = delete;

  // Trains to options().TotalSteps(), a failure, or `stop` returning true
  // (checked between rounds). `observer` sees every round and day (the
  // experiment records the days itself). Returns the summary of every day
  // recorded so far, earlier Runs and LoadState's included.
  ExperimentSummary Run(agents::TrainingObserver* observer = nullptr, const std::function<bool()>& stop = {});
  ExperimentSummary Summary() const;

  // The training state (agents::Training::SaveState) in `w`; LoadState takes
  // it back with the days recorded before it (a run directory's days.csv),
  // and the experiment continues bit for bit.
  void SaveState(core::RecordWriter& w) const;
  void LoadState(std::string_view training_state, std::vector<Day> days, double seconds_before = 0.0);

  // The TorchScript policy (learning methods; InputError for mbo / wmbo).
  // `identity` goes into the file (ScriptedPolicy::identity).
  void ExportPolicy(const std::string& path, const std::string& identity = "") const;

  const ExperimentOptions& options() const { return options_; }
  const grid::Network& network() const { return network_; }
  const grid::DaySplit& split() const { return split_; }
  const agents::Training& training() const { return *training_; }
  agents::TrainingCounters counters() const;
  const std::vector<Day>& days() const { return days_; }

 private:
  class Recorder;
  ExperimentOptions options_;
  grid::Network network_;
  grid::DaySplit split_;
  std::optional<opf::ReferenceActions> reference_;
  BaselineTables baselines_;
  std::unique_ptr<agents::Training> training_;
  std::vector<Day> days_;
  double seconds_ = 0.0;
  ExperimentStatus status_ = ExperimentStatus::kDone;
  std::string message_;
  bool update_failed_ = false;
};

// Where a run's records came from: the build and the machine
// (core::BuildAndMachine), the learner's arithmetic
// (agents::ComputeProvenance, for the learning methods), the OPF solver and
// the linear algebra libraries.
core::Provenance Provenance(const ExperimentOptions& options);

// A saved policy (policy.pt) on the test days of the scenario `options`
// describe (days train_days .. train_days + test_days - 1), without learning
// or exploration, with the baselines beside it.
struct EvaluationSummary {
  grid::DayRange days;       // the scenario days evaluated
  std::vector<Day> records;  // one per day: the policy's results in train_* and test_*
  FinalMetrics means;        // over every day evaluated
  double seconds = 0.0;
};
// InputError before anything runs: no test days, a policy whose state or
// device count does not fit the feeder, a file that is not a vvc policy.
EvaluationSummary Evaluate(const ExperimentOptions& options, const std::string& policy_path,
                           BuildObserver* observer = nullptr);

}  // namespace vvc::experiment
