// Trial states and index.csv (what a trial directory says is experiment::ReadRun's).
#pragma once

#include <string>
#include <vector>

#include "sweep_spec.h"

namespace vvc::apps {

enum class TrialStatus { kPending, kRunning, kDone, kFailed, kInterrupted };
const char* ToString(TrialStatus status);

struct TrialState {
  TrialStatus status = TrialStatus::kPending;
  bool resume = false;       // the next start continues from the checkpoint
  int exit_code = -1;        // of the last attempt in this session (-1: none; 128 + n: killed by signal n)
  int attempts = 0;          // starts in this session
  double wall_seconds = -1;  // of the last attempt, or summary.yaml's for a trial found done
  int rank = 0;              // MPI rank that owns the trial
  std::string message;       // why it failed, or "resumed" / "found done"
};

// index.csv: trial,status,run_dir,<spec columns>,exit_code,attempts,wall_seconds,rank,message
// (RFC 4180 quoting; run_dir is "trials/<name>", relative to the sweep dir).
std::string FormatIndex(const SweepSpec& spec, const std::vector<Trial>& trials,
                        const std::vector<TrialState>& states);
// Parses a CSV document into rows of fields (RFC 4180 quoting); for tests and tools.
std::vector<std::vector<std::string>> ParseCsv(const std::string& text);

}  // namespace vvc::apps
