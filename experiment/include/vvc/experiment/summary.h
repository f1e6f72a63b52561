// How an experiment ended and what it measured, each figure defined once:
// the per-day records (agents::TrainingDay, days.csv's columns), the means
// over the final days (the paper's 50), and the share of the WMBO -> MBO gap
// a policy closed. The trainer's summary.yaml and closing table, Python's
// vvc.train result and `report` all take them from here.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "vvc/agents/training.h"

namespace vvc::experiment {

using Day = agents::TrainingDay;

// The paper averages its results over the final 50 days.
inline constexpr int kFinalDays = 50;

// days.csv's columns between `day` and `pf_failures`, each a TrainingDay
// field (empty in the CSV when not finite): the one list behind the CSV's
// header and rows, its reader, the TensorBoard tags (`day/<column>`) and
// Python's per-day arrays.
const std::vector<std::pair<const char*, double Day::*>>& DayColumns();
// The safety layer's day columns (TrainingDay::cost ... test_unsafe_steps),
// written after `pf_failures` only by runs with it, so that days.csv of a
// run without it is what it always was. Its time (safety_ms) is not one:
// days.csv holds no timing, so that a rerun gives the same bytes.
const std::vector<std::pair<const char*, double Day::*>>& SafetyDayColumns();
// The local controllers' baseline columns (volt_var_reward ...
// droop_violation_rate), written after `pf_failures` by runs that evaluate
// them (ExperimentOptions::RecordsLocalBaselines).
const std::vector<std::pair<const char*, double Day::*>>& LocalBaselineDayColumns();

// The share of the WMBO -> MBO testing-reward gap that `reward` closes, in %
// (0: as good as the reference OPF alone, 100: as good as the accurate
// model's). NaN when a value is missing (not finite) or when MBO is not
// better than WMBO by more than 1e-5 of their size (mbo - wmbo <= 1e-5
// max(|mbo|, |wmbo|)): below that the "gap" is the baselines' float rounding
// and the share is noise (a one-step run whose policy is WMBO's action
// printed 0.2 %).
double GapClosedPercent(double reward, double wmbo, double mbo);

// Means over days [first, end) of a run's records, non-finite values left
// out (NaN when none is finite).
struct FinalMetrics {
  std::size_t first_day = 0;  // index of the first day averaged
  int days = 0;               // days averaged
  double train_reward = 0, test_reward = 0, critic_loss = 0;
  double loss_mw = 0, test_loss_mw = 0;
  double violation_rate = 0, test_violation_rate = 0;
  double mbo_test_reward = 0, mbo_test_loss_mw = 0, mbo_test_violation_rate = 0;
  double wmbo_test_reward = 0, wmbo_test_loss_mw = 0, wmbo_test_violation_rate = 0;
  double gap_closed_percent = 0;
  // With the local baselines (the days carry their columns).
  bool local_baselines = false;
  double volt_var_test_reward = 0, volt_var_test_loss_mw = 0, volt_var_test_violation_rate = 0;
  double droop_test_reward = 0, droop_test_loss_mw = 0, droop_test_violation_rate = 0;
  // With the safety layer (the days carry its columns): means of the cost and
  // the layer's columns; sums of violating and unsafe steps. safety_ms: the
  // mean over the days this process recorded (days read back from days.csv
  // have no timing).
  bool safety = false;
  double cost = 0, test_cost = 0, corrected_rate = 0, test_corrected_rate = 0;
  double correction_mvar = 0, safety_ms = 0;
  double multiplier = 0;  // the last day's (Lagrangian learning), NaN otherwise
  double violating_steps = 0, test_violating_steps = 0, unsafe_steps = 0, test_unsafe_steps = 0;
};
// Over the final min(kFinalDays, days.size()) days, or over days [first, end).
FinalMetrics FinalMeans(const std::vector<Day>& days);
FinalMetrics MeansFrom(const std::vector<Day>& days, std::size_t first);
// summary.yaml's result keys in order ("final_test_reward", ...) with their
// values; the one list behind the file and Python's summary. The local
// baselines' keys ("volt_var_test_reward", ...) only when m.local_baselines,
// the safety layer's ("final_test_cost", ...) only when m.safety.
std::vector<std::pair<std::string, double>> ResultKeys(const FinalMetrics& m);

enum class ExperimentStatus { kDone, kStopped, kFailed };
const char* ToString(ExperimentStatus status);  // "done", "interrupted", "failed"

struct ExperimentSummary {
  ExperimentStatus status = ExperimentStatus::kDone;
  std::string message;         // why it failed
  bool update_failed = false;  // failed in a learner update (non-finite loss), not the rollout
  agents::TrainingCounters counters;
  double seconds = 0.0;   // wall time of the calls that made it (resumed sessions included when known)
  std::vector<Day> days;  // every day recorded, the run's first included
  FinalMetrics final;     // FinalMeans(days)
};

// The closing table (the trainer prints it, summary.yaml holds its numbers):
// `label` names the policy's row, `over` the days ("the final 50 days").
std::string ResultTable(const std::string& label, const FinalMetrics& m, const std::string& over);

}  // namespace vvc::experiment
