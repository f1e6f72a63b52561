// The experiment for Python (vvc/training.py wraps it): configurations read
// through the trainer's own loader (a YAML file, or a dict given to it as a
// YAML document in memory, never as text), vvc.train through the experiment
// library (a run directory's session, or no directory at all), and the run
// directory's reader (vvc.read_run, which `report` uses).
#include <pthread.h>
#include <pybind11/stl.h>
#include <signal.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <utility>

#include "bindings.h"
#include "config.h"
#include "progress.h"
#include "run_hooks.h"
#include "vvc/agents/learner.h"
#include "vvc/core/error.h"
#include "vvc/experiment/experiment.h"
#include "vvc/experiment/run_directory.h"
#include "vvc/experiment/session.h"
#include "yaml_reader.h"

namespace vvc::python {

namespace {

using core::InputError;

// A Python value as a YAML node (no text in between): dicts are mappings,
// lists and tuples sequences, bools, ints, floats and strings scalars (floats
// as their shortest round trip), None null, paths their text.
YAML::Node NodeOf(const py::handle& v, const std::string& where) {
  if (v.is_none()) return YAML::Node(YAML::NodeType::Null);
  if (py::isinstance<py::dict>(v)) {
    YAML::Node map(YAML::NodeType::Map);
    for (const auto& [k, item] : py::reinterpret_borrow<py::dict>(v)) {
      if (!py::isinstance<py::str>(k)) {
        throw InputError(where + ": keys are names (str), got " + std::string(py::repr(k)));
      }
      const std::string key = py::cast<std::string>(k);
      map[key] = NodeOf(item, where.empty() ? key : where + "." + key);
    }
    return map;
  }
  if (py::isinstance<py::bool_>(v)) return YAML::Node(py::cast<bool>(v) ? "true" : "false");
  if (py::isinstance<py::int_>(v)) return YAML::Node(std::string(py::str(v)));
  if (py::isinstance<py::float_>(v) ||
      (py::hasattr(v, "__float__") && !py::isinstance<py::str>(v) && !py::isinstance<py::sequence>(v))) {
    const double d = py::cast<double>(v);
    if (!std::isfinite(d)) throw InputError(where + ": " + std::to_string(d) + " is not a finite number");
    return YAML::Node(std::string(py::repr(py::float_(d))));
  }
  if (py::isinstance<py::str>(v)) return YAML::Node(py::cast<std::string>(v));
  if (py::hasattr(v, "__fspath__")) {
    return YAML::Node(py::cast<std::string>(py::module_::import("os").attr("fspath")(v)));
  }
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (const py::handle item : v) seq.push_back(NodeOf(item, where));
    return seq;
  }
  throw InputError(where + ": cannot pass a " +
                   std::string(py::str(py::type::handle_of(v).attr("__name__"))) +
                   " as a configuration value");
}

py::dict DaysDict(const std::vector<experiment::Day>& days) {
  py::dict out;
  py::array_t<std::int64_t> day(static_cast<py::ssize_t>(days.size()));
  py::array_t<std::int64_t> pf(static_cast<py::ssize_t>(days.size()));
  for (size_t i = 0; i < days.size(); ++i) {
    day.mutable_data()[i] = days[i].day;
    pf.mutable_data()[i] = days[i].pf_failures;
  }
  out["day"] = day;
  auto add = [&](const char* name, double experiment::Day::*field) {
    py::array_t<double> a(static_cast<py::ssize_t>(days.size()));
    for (size_t i = 0; i < days.size(); ++i) a.mutable_data()[i] = days[i].*field;
    out[py::str(name)] = a;
  };
  for (const auto& [name, field] : experiment::DayColumns()) add(name, field);
  out["pf_failures"] = pf;
  // The local baselines' and the safety layer's columns, as days.csv has
  // them: only from a run with them.
  const bool local = std::any_of(days.begin(), days.end(), [](const experiment::Day& d) {
    return std::isfinite(d.volt_var_reward) || std::isfinite(d.droop_reward);
  });
  if (local) {
    for (const auto& [name, field] : experiment::LocalBaselineDayColumns()) add(name, field);
  }
  const bool safety =
      std::any_of(days.begin(), days.end(), [](const experiment::Day& d) { return std::isfinite(d.cost); });
  if (safety) {
    for (const auto& [name, field] : experiment::SafetyDayColumns()) add(name, field);
  }
  return out;
}

// summary.yaml's keys: numbers as floats (ints for counts), the rest text.
py::dict SummaryDict(const experiment::SummaryFile& f) {
  py::dict out;
  for (const auto& [key, text] : f.entries()) {
    const std::optional<double> v = f.Number(key);
    if (!v) {
      out[py::str(key)] = text;
    } else if (std::isfinite(*v) && text.find_first_not_of("-0123456789") == std::string::npos) {
      out[py::str(key)] = static_cast<long long>(*v);
    } else {
      out[py::str(key)] = *v;
    }
  }
  return out;
}

// Stops a training between rounds on SIGINT or SIGTERM, without a signal
// handler of its own and without a thread: for the call, the calling thread
// blocks both (its own mask, restored after), so every thread the training
// starts (the rollout pool's, LibTorch's and oneDNN's OpenMP threads)
// inherits the block and no compute thread is ever interrupted (a handler
// running inside oneDNN's JIT kernels corrupted the heap: about one Ctrl-C in
// two here). A signal no thread takes stays pending and is taken here with
// sigtimedwait; one that a thread which does not block it took (Python's
// handler, on a thread started before the call) is seen by
// PyErr_CheckSignals. Either way the run ends with a checkpoint and the
// caller raises KeyboardInterrupt.
class PythonStop {
 public:
  PythonStop() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set_, &old_);
  }
  ~PythonStop() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
  PythonStop(const PythonStop&) = delete;
  PythonStop& operator=(const PythonStop&) = delete;

  bool operator()() {
    if (stopped_) return true;
    const timespec now{0, 0};
    siginfo_t info;
    if (sigtimedwait(&set_, &info, &now) > 0) {
      stopped_ = true;
      return true;
    }
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) {
      PyErr_Clear();
      stopped_ = true;
    }
    return stopped_;
  }

 private:
  sigset_t set_, old_;
  bool stopped_ = false;
};

// Progress of a training without a run directory (stderr, unless quiet).
class TrainingProgress : public agents::TrainingObserver {
 public:
  TrainingProgress(bool quiet, const std::string& label, std::int64_t total, std::int64_t every,
                   const experiment::Experiment* e)
      : e_(e) {
    if (!quiet) bar_ = std::make_unique<apps::Progress>(total, label, every);
  }
  ~TrainingProgress() override {
    if (bar_) bar_->Finish("");
  }
  void OnRound(const agents::TrainingRound&) override {
    if (bar_) bar_->Update(e_->counters().steps, "");
  }

 private:
  const experiment::Experiment* e_;
  std::unique_ptr<apps::Progress> bar_;
};

py::dict ResultDict(const experiment::ExperimentOptions& o, const experiment::ExperimentSummary& s,
                    const std::string& run_dir) {
  py::dict out;
  out["status"] = experiment::ToString(s.status);
  out["message"] = s.message;
  out["run_dir"] = run_dir.empty() ? py::object(py::none()) : py::object(py::str(run_dir));
  // summary.yaml's keys, its numbers at full precision (the file holds 9 digits).
  py::dict summary = SummaryDict(experiment::SummaryOf(o, s, experiment::ToString(s.status)));
  summary["wall_seconds"] = s.seconds;
  for (const auto& [key, value] : experiment::ResultKeys(s.final)) summary[py::str(key)] = value;
  for (const auto& [key, value] : experiment::Provenance(o)) summary[py::str(key)] = value;
  out["summary"] = summary;
  out["days"] = DaysDict(s.days);
  return out;
}

}  // namespace

apps::YamlReader ReaderOf(const py::handle& config, const std::string& source) {
  if (py::isinstance<py::dict>(config)) return apps::YamlReader::FromNode(NodeOf(config, ""), source);
  if (py::isinstance<py::str>(config) || py::hasattr(config, "__fspath__")) {
    return apps::YamlReader::FromFile(
        py::cast<std::string>(py::module_::import("os").attr("fspath")(config)));
  }
  throw InputError("config: a YAML file's path or a dict of the YAML's keys, got " +
                   std::string(py::str(py::type::handle_of(config).attr("__name__"))));
}

void ApplyOverrides(apps::YamlReader& reader, const py::handle& overrides, bool run_keys_only) {
  if (overrides.is_none()) return;
  auto check = [&](const std::string& key) {
    if (run_keys_only && key.rfind("run.", 0) != 0) {
      throw InputError("override " + key + ": a resumed run takes only run.* keys (e.g. run.max_steps)");
    }
  };
  if (py::isinstance<py::dict>(overrides)) {
    for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(overrides)) {
      if (!py::isinstance<py::str>(k) || py::cast<std::string>(k).empty())
        throw InputError("overrides: keys are dotted configuration keys, got " + std::string(py::repr(k)));
      const std::string key = py::cast<std::string>(k);
      check(key);
      reader.Set(key, NodeOf(v, key));
    }
    return;
  }
  if (py::isinstance<py::str>(overrides)) {
    throw InputError("overrides: a dict {'key': value} or a list of 'key=value' strings, not one string");
  }
  for (const py::handle item : overrides) {
    if (!py::isinstance<py::str>(item) || py::cast<std::string>(item).find('=') == std::string::npos)
      throw InputError("overrides: expected 'key=value', got " + std::string(py::repr(item)));
    const std::string text = py::cast<std::string>(item);
    check(text.substr(0, text.find('=')));
    reader.Override(text);
  }
}

void BindTrain(py::module_& m) {
  py::class_<apps::TrainerConfig>(m, "Config",
                                  "A configuration as the trainer reads it (use vvc.load_config)")
      .def_property_readonly("source", [](const apps::TrainerConfig& c) { return c.source; })
      .def_property_readonly("name", [](const apps::TrainerConfig& c) { return c.run.name; })
      .def_property_readonly(
          "method",
          [](const apps::TrainerConfig& c) { return agents::ToString(c.experiment.training.method); })
      .def_property_readonly("total_steps",
                             [](const apps::TrainerConfig& c) { return c.experiment.TotalSteps(); })
      .def_property_readonly("feeder",
                             [](const apps::TrainerConfig& c) { return c.experiment.network.feeder; })
      .def_property_readonly(
          "three_phase", [](const apps::TrainerConfig& c) { return c.experiment.network.IsThreePhase(); },
          "A three-phase feeder (a built-in one or an OpenDSS case file): the multiphase power flow and the "
          "three-phase OPF; no safety layer or local controllers")
      .def_property_readonly("case_file",
                             [](const apps::TrainerConfig& c) { return c.experiment.network.case_file; })
      .def_property_readonly("lambda_",
                             [](const apps::TrainerConfig& c) { return c.experiment.training.lambda; })
      .def_property_readonly("seed", [](const apps::TrainerConfig& c) { return c.experiment.seed; })
      .def_property_readonly("v_min_pu",
                             [](const apps::TrainerConfig& c) { return c.experiment.env.v_min_pu; })
      .def_property_readonly("v_max_pu",
                             [](const apps::TrainerConfig& c) { return c.experiment.env.v_max_pu; })
      .def_property_readonly("safety_mode", &apps::SafetyModeName)
      .def_property_readonly(
          "base",
          [](const apps::TrainerConfig& c) {
            // What the run's residual corrects: "wmbo" for the OPF (and for
            // methods without a base), "volt_var" or "droop".
            return std::string(experiment::ToString(
                c.experiment.UsesLocalBase() ? c.experiment.base : experiment::ResidualBase::kWmbo));
          })
      .def_property_readonly("reference_model",
                             [](const apps::TrainerConfig& c) {
                               // The reference model's error (grid::ModelError::Label), "" without one.
                               return c.experiment.HasReferenceModel()
                                          ? c.experiment.ReferenceModelError().Label()
                                          : std::string();
                             })
      .def_property_readonly(
          "pv_scale", [](const apps::TrainerConfig& c) { return c.experiment.scenario.options.pv_scale; })
      .def_property_readonly(
          "load_scale", [](const apps::TrainerConfig& c) { return c.experiment.scenario.options.load_scale; })
      .def_property_readonly("topology",
                             [](const apps::TrainerConfig& c) {
                               // "" for the case file's topology every day; else the switching and where
                               // (grid::TopologyOptions::Label, topology.applies_to).
                               const experiment::TopologySource& t = c.experiment.topology;
                               if (!t.options.Changes()) return std::string();
                               return t.options.Label() + " in " + experiment::ToString(t.applies_to);
                             })
      .def_property_readonly("train_days",
                             [](const apps::TrainerConfig& c) { return c.experiment.scenario.train_days; })
      .def_property_readonly("test_days",
                             [](const apps::TrainerConfig& c) { return c.experiment.scenario.test_days; })
      .def("to_yaml", &apps::ToYaml, "The resolved configuration as config.yaml writes it");

  m.def(
      "load_config",
      [](const py::handle& config, const py::handle& overrides) {
        apps::YamlReader reader = ReaderOf(config);
        ApplyOverrides(reader, overrides, /*run_keys_only=*/false);
        return apps::LoadTrainerConfig(reader);
      },
      py::arg("config"), py::arg("overrides") = py::none(),
      "A configuration (a YAML file's path or a dict of its keys) with overrides, checked as the trainer "
      "checks "
      "it");
  m.def(
      "load_resume_config",
      [](const std::string& run_dir, const py::handle& overrides) {
        apps::LoadRunConfig(run_dir);  // "not a run directory" when it holds no config.yaml
        apps::YamlReader reader = apps::YamlReader::FromFile(run_dir + "/config.yaml");
        ApplyOverrides(reader, overrides, /*run_keys_only=*/true);
        return apps::LoadTrainerConfig(reader);
      },
      py::arg("run_dir"), py::arg("overrides") = py::none());

  m.def(
      "train",
      [](const apps::TrainerConfig& config, const std::string& out, const std::string& mode, bool quiet,
         std::int64_t test_nan_at_update) {
        apps::TrainerConfig c = config;
        c.experiment.training.test_nan_at_update = test_nan_at_update;
        PythonStop stop;
        experiment::ExperimentSummary s;
        {
          py::gil_scoped_release release;
          // The trainer's process-wide compute settings (documented in vvc.train).
          agents::SetComputeThreads(c.experiment.compute_threads);
          if (c.experiment.portable) agents::SetPortableArithmetic();
          if (out.empty()) {
            apps::CacheProgress build(quiet);
            experiment::Experiment e(c.experiment, &build);
            TrainingProgress progress(quiet, c.run.name, c.experiment.TotalSteps(), c.run.log_every_steps,
                                      &e);
            s = e.Run(&progress, [&stop] { return stop(); });
          } else {
            const experiment::RunDirectory::Mode run_mode =
                mode == "resume"      ? experiment::RunDirectory::Mode::kResume
                : mode == "overwrite" ? experiment::RunDirectory::Mode::kOverwrite
                                      : experiment::RunDirectory::Mode::kNew;
            experiment::SessionRequest request = apps::SessionRequestOf(c, out, run_mode);
            apps::RunHooks hooks(quiet, c.run.name, c.experiment.TotalSteps(), c.run.log_every_steps);
            request.hooks = &hooks;
            request.stop = [&stop] { return stop(); };
            s = experiment::RunSession(request);
          }
        }
        return ResultDict(c.experiment, s, out);
      },
      py::arg("config"), py::arg("out"), py::arg("mode"), py::arg("quiet"), py::arg("test_nan_at_update"),
      "The experiment of a configuration, into a run directory or none (use vvc.train)");

  m.def(
      "read_run",
      [](const std::string& dir, bool with_days) {
        const experiment::RunRecord r = experiment::ReadRun(dir, with_days);
        py::dict out;
        out["dir"] = r.dir;
        out["status"] = r.status;
        out["state"] = experiment::ToString(r.state);
        out["holder"] = r.holder ? py::object(py::int_(*r.holder)) : py::object(py::none());
        out["has_checkpoint"] = r.has_checkpoint;
        out["has_policy"] = r.has_policy;
        out["resumable"] = r.Resumable();
        out["summary"] = SummaryDict(r.summary);
        out["days"] = DaysDict(r.days);
        return out;
      },
      py::arg("dir"), py::arg("with_days") = true,
      "A run directory as the trainer reads it (use vvc.read_run)");

  m.def(
      "final_means",
      [](const py::dict& days, int final_days) {
        // The days back from their arrays (DaysDict's layout).
        const py::array_t<double> day = py::cast<py::array_t<double>>(days["day"]);
        std::vector<experiment::Day> records(static_cast<size_t>(day.size()));
        for (size_t i = 0; i < records.size(); ++i) records[i].day = static_cast<int>(day.at(i));
        std::vector<std::pair<const char*, double experiment::Day::*>> columns = experiment::DayColumns();
        for (const auto& c : experiment::SafetyDayColumns()) columns.push_back(c);
        for (const auto& c : experiment::LocalBaselineDayColumns()) columns.push_back(c);
        for (const auto& [name, field] : columns) {
          if (!days.contains(name)) continue;
          const py::array_t<double> a = py::cast<py::array_t<double>>(days[name]);
          if (static_cast<size_t>(a.size()) != records.size())
            throw InputError(std::string("days['") + name + "']: not as long as days['day']");
          for (size_t i = 0; i < records.size(); ++i) records[i].*field = a.at(i);
        }
        const size_t n = records.size(), k = static_cast<size_t>(std::max(final_days, 1));
        py::dict out;
        for (const auto& [key, value] :
             experiment::ResultKeys(experiment::MeansFrom(records, n > k ? n - k : 0)))
          out[py::str(key)] = value;
        return out;
      },
      py::arg("days"), py::arg("final_days") = experiment::kFinalDays,
      "summary.yaml's result keys over the final days of per-day records (use vvc.final_means)");
  m.def(
      "gap_closed_percent", &experiment::GapClosedPercent, py::arg("reward"), py::arg("wmbo"), py::arg("mbo"),
      "The share of the WMBO -> MBO testing-reward gap a reward closes, in % (NaN when the gap is rounding)");
  m.attr("FINAL_DAYS") = experiment::kFinalDays;
}

}  // namespace vvc::python
