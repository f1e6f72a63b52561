// vvc.train: the trainer's run (apps/trainer/run.h) in this process, with
// the GIL released for the whole run.
#include <pybind11/stl.h>

#include <mutex>
#include <optional>
#include <utility>

#include "bindings.h"
#include "run.h"
#include "stop_signals.h"
#include "vvc/core/error.h"

namespace vvc::python {

namespace {

// One run at a time per process: the run sets process-wide state (LibTorch's
// and OpenBLAS's threads, the stop-signal handlers) for its duration.
std::mutex g_train_mutex;

// ("done" | "failed" | "interrupted", the run directory).
std::pair<std::string, std::string> Train(const std::string& config, const std::string& out,
                                          const std::vector<std::string>& overrides,
                                          const std::string& resume, bool overwrite, bool quiet,
                                          bool handle_signals) {
  std::unique_lock<std::mutex> lock(g_train_mutex, std::try_to_lock);
  if (!lock.owns_lock()) throw std::runtime_error("vvc.train is already running in this process");
  apps::RunRequest request;
  request.quiet = quiet;
  request.overwrite = overwrite;
  if (!resume.empty()) {
    if (!config.empty())
      throw core::InputError("resume continues a run with its own config.yaml: give no config");
    if (overwrite) throw core::InputError("overwrite replaces a run, resume continues one: give one of them");
    request.config = apps::LoadResumeConfig(resume, overrides);
    request.out_dir = resume;
    request.resume = true;
  } else {
    if (config.empty())
      throw core::InputError("give config (a YAML file, configs/README.md) or resume (a run directory)");
    apps::YamlReader reader = apps::YamlReader::FromFile(config);
    for (const std::string& o : overrides) reader.Override(o);
    request.config = apps::LoadTrainerConfig(reader);
    request.out_dir = out.empty() ? "runs/" + request.config.run.name : out;
  }
  apps::RunOutcome outcome;
  {
    py::gil_scoped_release release;
    // Ctrl-C / SIGTERM as in the trainer: the run stops after its current
    // step with a checkpoint (a second signal ends the process).
    std::optional<apps::StopSignals> signals;
    if (handle_signals) signals.emplace();
    outcome = apps::RunTraining(request);
  }
  switch (outcome) {
    case apps::RunOutcome::kDone:
      return {"done", request.out_dir};
    case apps::RunOutcome::kFailed:
      return {"failed", request.out_dir};
    case apps::RunOutcome::kInterrupted:
      break;
  }
  return {"interrupted", request.out_dir};
}

}  // namespace

void BindTrain(py::module_& m) {
  m.def("train", &Train, py::arg("config"), py::arg("out"), py::arg("overrides"), py::arg("resume"),
        py::arg("overwrite"), py::arg("quiet"), py::arg("handle_signals"),
        "The trainer's run in this process (use vvc.train).");
}

}  // namespace vvc::python
