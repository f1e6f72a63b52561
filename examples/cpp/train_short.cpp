// A short WM-SAC experiment through the installed library alone: the same
// experiment as configs/example_short.yaml run by `trainer --config` or
// vvc.train, with the options set in code. Writes the per-day records as
// days.csv and prints the closing table.
//
//   train_short [--days <days.csv>] [--cache-dir <dir>]
#include <cstdio>
#include <cstring>
#include <string>

#include "vvc/agents/learner.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/experiment/experiment.h"
#include "vvc/experiment/run_directory.h"

int main(int argc, char** argv) {
  std::string days_path = "days.csv", cache_dir;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--days") == 0) {
      days_path = argv[i + 1];
    } else if (std::strcmp(argv[i], "--cache-dir") == 0) {
      cache_dir = argv[i + 1];
    } else {
      std::fprintf(stderr, "usage: train_short [--days <days.csv>] [--cache-dir <dir>]\n");
      return 2;
    }
  }
  namespace ex = vvc::experiment;
  ex::ExperimentOptions o;  // the paper's defaults: WM-SAC on the 33-bus feeder, lambda 0.3
  o.scenario.train_days = 2;
  o.scenario.test_days = 1;
  o.training.initial_random_steps = 96;
  o.training.updates_per_step = 1;
  o.training.sac.actor_hidden = o.training.sac.critic_hidden = {32, 32};
  o.training.td3.actor_hidden = o.training.td3.critic_hidden = {32, 32};
  o.reference.cache_dir = cache_dir;  // "": the user's cache directory, shared with the trainer
  try {
    // The one process-wide setting a training needs (the trainer makes it too).
    vvc::agents::SetComputeThreads(o.compute_threads);
    ex::Experiment experiment(o);
    const ex::ExperimentSummary s = experiment.Run();
    if (s.status != ex::ExperimentStatus::kDone) {
      std::fprintf(stderr, "error: %s\n", s.message.c_str());
      return 1;
    }
    // The columns the options record (the local baselines by default), as the trainer writes them.
    const ex::DaysCsvColumns columns = ex::DaysCsvColumns::Of(o);
    std::string csv = ex::DaysCsvHeader(columns);
    for (const ex::Day& d : s.days) csv += ex::DaysCsvRow(d, columns);
    vvc::core::WriteFileAtomically(days_path, csv);
    std::printf("%s", ex::ResultTable("this run (wm_sac)", s.final,
                                      "the final " + std::to_string(s.final.days) + " days")
                          .c_str());
    return 0;
  } catch (const vvc::core::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
