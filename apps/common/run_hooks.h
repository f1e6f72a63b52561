// What the doors add to a run-directory session (experiment/session.h):
// TensorBoard event files in <run>/tb/ (docs/RUN_DIRECTORY.md), progress
// bars for the reference caches and the training on stderr, notes and the
// closing table. The trainer and Python's vvc.train(out=...) both use it, so
// their run directories are the same.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "progress.h"
#include "tensorboard.h"
#include "vvc/experiment/session.h"

namespace vvc::apps {

class RunHooks : public experiment::SessionHooks {
 public:
  // quiet: no progress, warnings or table (errors and TensorBoard files
  // still); `label`
  // prefixes the training's progress lines (run.name); progress lines every
  // `plain_every` steps when stderr is not a terminal.
  RunHooks(bool quiet, std::string label, std::int64_t total_steps, std::int64_t plain_every);
  ~RunHooks() override;

  void OnCacheProgress(const std::string& label, int done, int total) override;
  void OnCacheDone(const std::string& label) override;
  void OnWarning(const std::string& line) override;
  std::vector<std::string> OnStart(experiment::RunDirectory& dir, bool resumed, std::int64_t days,
                                   std::int64_t updates) override;
  void OnRound(const agents::TrainingRound& round, const agents::TrainingCounters& counters,
               const std::vector<experiment::Day>& days) override;
  void OnDay(const experiment::Day& day) override;
  void OnFlush() override;
  void OnEnd(const experiment::ExperimentSummary& summary, const std::string& results_table) override;
  void OnNote(const std::string& line) override;

 private:
  bool quiet_;
  std::string label_;
  std::int64_t total_steps_, plain_every_;
  std::unique_ptr<Progress> cache_bar_, bar_;
  std::unique_ptr<TensorBoardWriter> tb_;
};

// Progress of cache builds only (an evaluation, `trainer --build-cache`).
class CacheProgress : public experiment::BuildObserver {
 public:
  explicit CacheProgress(bool quiet) : quiet_(quiet) {}
  void OnCacheProgress(const std::string& label, int done, int total) override;
  void OnCacheDone(const std::string& label) override;
  void OnWarning(const std::string& line) override;

 private:
  bool quiet_;
  std::unique_ptr<Progress> bar_;
};

}  // namespace vvc::apps
