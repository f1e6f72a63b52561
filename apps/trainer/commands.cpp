#include "commands.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "run_hooks.h"
#include "stop_signals.h"
#include "vvc/agents/learner.h"
#include "vvc/core/error.h"

namespace vvc::apps {

int Train(const TrainCommand& c) {
  experiment::SessionRequest request = SessionRequestOf(c.config, c.out_dir, c.mode);
  RunHooks hooks(c.quiet, c.config.run.name, c.config.experiment.TotalSteps(), c.config.run.log_every_steps);
  request.hooks = &hooks;
  // Stop signals are acted on between rounds: the round in progress finishes.
  request.stop = [] { return StopSignal() != 0; };
  const std::int64_t nan_at = c.config.experiment.training.test_nan_at_update;
  if (nan_at > 0) {
    std::fprintf(
        stderr,
        "warning: VVC_TEST_NAN_AT_UPDATE=%lld is set (a testing hook): the run will fail at that update\n",
        static_cast<long long>(nan_at));
  }
  const experiment::ExperimentSummary s = experiment::RunSession(request);
  switch (s.status) {
    case experiment::ExperimentStatus::kDone:
      std::printf("run finished: %s\n", c.out_dir.c_str());
      return 0;
    case experiment::ExperimentStatus::kStopped:
      std::fprintf(stderr,
                   "interrupted by signal %d: checkpoint written; continue with: trainer --resume %s\n",
                   StopSignal(), c.out_dir.c_str());
      return 128 + StopSignal();
    case experiment::ExperimentStatus::kFailed:
      break;
  }
  return 1;
}

void Evaluate(const EvaluateCommand& c) {
  const TrainerConfig config = LoadRunConfig(c.run_dir, c.overrides);
  if (config.experiment.portable && c.argv != nullptr) MakeArithmeticPortable(c.argv);
  experiment::EvaluationRequest request;
  request.experiment = config.experiment;
  request.config_text = ToYaml(config);
  request.config_source = config.source;
  request.run_dir = c.run_dir;
  request.out_dir = c.out_dir;
  request.overwrite = c.overwrite;
  CacheProgress progress(c.quiet);
  request.observer = &progress;
  const experiment::EvaluationSummary e = experiment::EvaluateIntoDirectory(request);
  if (c.quiet) return;
  const experiment::FinalMetrics& m = e.means;
  std::printf(
      "%s",
      experiment::ResultTable(
          std::string("policy (") + agents::ToString(config.experiment.training.method) + ")", m,
          std::to_string(e.records.size()) + " test days (scenario days " + std::to_string(e.days.first_day) +
              " to " + std::to_string(e.days.first_day + e.days.num_days - 1) + ")")
          .c_str());
}

std::int64_t TestNanAtUpdateFromEnvironment() {
  constexpr char kName[] = "VVC_TEST_NAN_AT_UPDATE";
  const char* text = std::getenv(kName);
  if (text == nullptr || *text == '\0') return 0;
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(text, &end, 10);
  if (*end != '\0' || errno != 0 || n < 0) {
    throw core::InputError(std::string(kName) + "='" + text + "': expected an update number (>= 0)");
  }
  return n;
}

void MakeArithmeticPortable(char** argv) {
  const auto is = [](const char* name, const std::string& value) {
    const char* v = std::getenv(name);
    return v != nullptr && value == v;
  };
  if (!is("OPENBLAS_CORETYPE", "Haswell") || !is("ATEN_CPU_CAPABILITY", "avx2")) {
    if (std::getenv("VVC_PORTABLE_RESTARTED") != nullptr) {
      throw core::InputError(
          "run.portable: the restarted trainer lost OPENBLAS_CORETYPE or ATEN_CPU_CAPABILITY");
    }
    // Both libraries choose their kernels when the program starts.
    ::setenv("OPENBLAS_CORETYPE", "Haswell", 1);
    ::setenv("ATEN_CPU_CAPABILITY", "avx2", 1);
    ::setenv("VVC_PORTABLE_RESTARTED", "1", 1);
    ::execv("/proc/self/exe", argv);
    throw core::IoError(std::string("run.portable: cannot restart the trainer: ") + std::strerror(errno));
  }
  agents::SetPortableArithmetic();
}

}  // namespace vvc::apps
