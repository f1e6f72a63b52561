#include "vvc/experiment/options.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/multiphase.h"
#include "vvc/grid/opendss.h"

namespace vvc::experiment {
namespace {

using core::InputError;

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

[[noreturn]] void Fail(const std::string& key, const std::string& what) {
  throw InputError(key + ": " + what);
}

void RequireIn(const std::string& key, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi)) Fail(key, "= " + Num(v) + ": must be in [" + Num(lo) + ", " + Num(hi) + "]");
}

void CheckNetwork(const NetworkSource& n) {
  const int sources = !n.feeder.empty() + !n.case_file.empty() + (n.network != nullptr);
  if (sources != 1) {
    Fail("network", "give exactly one of network.feeder (" + Join(FeederNames()) + ") or network.case_file" +
                        (sources > 1 && n.network ? " (a given network takes neither)" : ""));
  }
  if (!n.feeder.empty() &&
      std::find(FeederNames().begin(), FeederNames().end(), n.feeder) == FeederNames().end())
    Fail("network.feeder", "'" + n.feeder + "' is not one of " + Join(FeederNames()));
  if (!n.case_file.empty() && !n.IsThreePhase() && n.iber_buses.empty() && n.svc_buses.empty())
    Fail("network.iber_buses", "a case_file needs device buses (network.iber_buses / network.svc_buses)");
  RequireIn("network.tap_load_level", n.tap_load_level, 0, 10);
  if (n.tap_load_level > 0 && !n.IsThreePhase())
    Fail("network.tap_load_level", "is for three-phase feeders (their regulators' fixed taps)");
  if (n.per_phase_devices && !n.IsThreePhase())
    Fail("network.per_phase_devices",
         "is for three-phase feeders; '" + (n.feeder.empty() ? n.case_file : n.feeder) + "' is balanced");
  if (n.network) {
    if (!n.iber_buses.empty() || !n.svc_buses.empty())
      Fail("network.iber_buses", "a given network has its devices placed already: give no device buses");
    if (n.network->DeviceCount() == 0) {
      Fail("network", "network '" + n.network->name +
                          "' has no controllable devices (place IB-ERs or SVCs on it: grid::PlaceDevices)");
    }
  }
  const grid::DeviceOptions& d = n.devices;
  RequireIn("network.iber_p_max_mw", d.iber_p_max_mw, 0, 1e4);
  RequireIn("network.iber_q_max_mvar", d.iber_q_max_mvar, 0, 1e4);
  if (!std::isfinite(d.svc_q_min_mvar)) Fail("network.svc_q_min_mvar", "must be finite");
  if (!std::isfinite(d.svc_q_max_mvar)) Fail("network.svc_q_max_mvar", "must be finite");
  if (d.svc_q_min_mvar > d.svc_q_max_mvar)
    Fail("network.svc_q_min_mvar", "must be <= network.svc_q_max_mvar");
  if (!(d.iber_s_rating_mva > 0) || !std::isfinite(d.iber_s_rating_mva))
    Fail("network.iber_s_rating_mva", "= " + Num(d.iber_s_rating_mva) + ": must be > 0");
}

void CheckScenario(const ScenarioSource& s) {
  if (s.source != "builtin" && s.source != "npy" && s.source != "csv")
    Fail("scenario.source", "'" + s.source + "' is not one of builtin, npy, csv");
  if (s.profiles && (s.source != "builtin" || !s.load_file.empty() || !s.gen_file.empty()))
    Fail("scenario.source", "given profiles take the place of scenario.source and its files: give neither");
  if (s.source == "npy" && (s.load_file.empty() || s.gen_file.empty()))
    Fail("scenario.load_file", "scenario.source npy needs scenario.load_file and scenario.gen_file");
  if (s.source == "csv" && s.load_file.empty())
    Fail("scenario.load_file", "scenario.source csv needs scenario.load_file (the CSV file)");
  RequireIn("scenario.train_days", s.train_days, 1, 100000);
  RequireIn("scenario.test_days", s.test_days, 0, 100000);
  RequireIn("scenario.noise", s.noise, 0, 0.99);
  s.ResolvedOptions().Validate();
}

// algorithm.rx_scale, reference_error and its keys (the network's branch
// range is checked when the model is built: grid::ApplyModelError).
void CheckReferenceError(const grid::ModelError& e) {
  RequireIn("algorithm.rx_scale", e.rx_scale, 0, 100);
  if (!(e.load_scale > 0.0 && e.load_scale <= 100.0))
    Fail("algorithm.model_load_scale", "= " + Num(e.load_scale) + ": must be in (0, 100]");
  if (e.per_line_distribution == grid::PerLineDistribution::kLogNormal) {
    RequireIn("algorithm.per_line_spread", e.per_line_spread, 0, 3);
  } else if (!(e.per_line_spread >= 0.0 && e.per_line_spread < 1.0)) {
    Fail("algorithm.per_line_spread",
         "= " + Num(e.per_line_spread) + ": a uniform spread (half-width) must be in [0, 1)");
  }
  const bool lines = e.kind == grid::ModelErrorKind::kLines;
  if (lines && e.lines.empty())
    Fail("algorithm.error_lines", "reference_error 'lines' needs the branches whose R and X are wrong");
  if (!lines && !e.lines.empty()) {
    Fail("algorithm.error_lines", std::string("given, but algorithm.reference_error is '") +
                                      grid::ToString(e.kind) + "' (error_lines are for 'lines')");
  }
  for (const int l : e.lines) {
    if (l < 0)
      Fail("algorithm.error_lines", "branch " + std::to_string(l) + ": branches are 0-based indices");
  }
  for (const int l : e.switched_lines) {
    if (l < 0)
      Fail("algorithm.switched_lines", "branch " + std::to_string(l) + ": branches are 0-based indices");
  }
  grid::ModelError scaled = e;
  scaled.rx_scale = 1.0;  // 0 (the feeder's default) is resolved later
  try {
    scaled.Validate();
  } catch (const InputError& error) {
    Fail("algorithm.reference_error", error.what());
  }
}

// local_control.*, named by the field the library's message names.
void CheckLocalControl(const grid::LocalControlOptions& o) {
  try {
    o.Validate();
  } catch (const InputError& error) {
    const std::string what = error.what();
    for (const char* field : {"volt_var_v_pu", "volt_var_q_pu", "droop_v_ref_pu", "droop_gain",
                              "tolerance_mvar", "max_iterations"}) {
      if (what.find(field) != std::string::npos) Fail(std::string("local_control.") + field, what);
    }
    Fail("local_control", what);
  }
}

}  // namespace

const char* ToString(ResidualBase base) {
  switch (base) {
    case ResidualBase::kWmbo:
      return "wmbo";
    case ResidualBase::kVoltVar:
      return "volt_var";
    case ResidualBase::kDroop:
      return "droop";
  }
  return "?";
}

bool ExperimentOptions::UsesLocalBase() const {
  return base != ResidualBase::kWmbo && agents::UsesReference(training.method) &&
         training.method != agents::Method::kMbo && training.method != agents::Method::kWmbo;
}

grid::LocalControlOptions ExperimentOptions::LocalControl(grid::LocalControlKind kind) const {
  grid::LocalControlOptions o = local_control;
  o.kind = kind;
  o.power_flow = env.power_flow;
  return o;
}

const std::vector<std::string>& FeederNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> all = grid::BuiltinFeederNames();
    for (const std::string& n : grid::BuiltinThreePhaseNames()) all.push_back(n);
    return all;
  }();
  return names;
}

bool IsThreePhaseFeeder(const std::string& feeder) {
  const std::vector<std::string> names = grid::BuiltinThreePhaseNames();
  return std::find(names.begin(), names.end(), feeder) != names.end();
}

bool NetworkSource::IsThreePhase() const {
  if (network) return network->IsThreePhase();
  if (!case_file.empty()) {
    std::string tail = case_file.size() >= 4 ? case_file.substr(case_file.size() - 4) : "";
    for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return tail == ".dss";
  }
  return IsThreePhaseFeeder(feeder);
}

grid::ScenarioOptions ScenarioSource::ResolvedOptions() const {
  grid::ScenarioOptions o = options;
  o.num_days = NumDays();
  o.noise_low = 1.0 - noise;
  o.noise_high = 1.0 + noise;
  return o;
}

void ExperimentOptions::Validate() const {
  CheckNetwork(network);
  CheckScenario(scenario);
  env.Validate();
  CheckReferenceError(reference.error);
  CheckLocalControl(local_control);
  topology.options.Validate();
  if (network.IsThreePhase()) {
    // What vvc has on three-phase feeders: the multiphase power flow, the
    // environment, the three-phase OPF (opf/multiphase_opf.h) and the local
    // controllers (grid/local_control.h).
    const std::string feeder = "on the three-phase feeder '" + FeederLabel() + "'";
    if (env.safety_projection)
      Fail("safety.mode",
           "projection needs the balanced safety layer, which vvc does not have " + feeder + " yet");
    if (topology.options.Changes()) Fail("topology.mode", "topology changes are not modelled " + feeder);
    const grid::PowerFlowOptions balanced = grid::EnvironmentOptions::DefaultPowerFlowOptions();
    const grid::MultiphasePowerFlowOptions multiphase;
    char tolerance[32];
    std::snprintf(tolerance, sizeof tolerance, "%g", multiphase.tolerance_amps);
    if (env.power_flow.tolerance_pu != balanced.tolerance_pu)
      Fail("env.pf_tolerance_pu", "sets the balanced power flow; the multiphase one " + feeder +
                                      " keeps its own tolerance (a relative current mismatch of " +
                                      tolerance + ")");
    if (env.power_flow.max_iterations != balanced.max_iterations)
      Fail("env.pf_max_iterations", "sets the balanced power flow; the multiphase one " + feeder +
                                        " keeps its own (" + std::to_string(multiphase.max_iterations) +
                                        " iterations)");
  }
  const bool residual = agents::UsesReference(training.method) && training.method != agents::Method::kMbo &&
                        training.method != agents::Method::kWmbo;
  if (base != ResidualBase::kWmbo && !residual) {
    Fail("algorithm.base", std::string(ToString(base)) +
                               " is the base of a residual method (wm_sac, wm_sac_w, "
                               "wm_td3); " +
                               agents::ToString(training.method) + " has none");
  }
  RequireIn("algorithm.cache_jobs", reference.cache_jobs, 1, 256);
  if (agents::UsesReference(training.method) && training.method != agents::Method::kMbo && !UsesLocalBase() &&
      !HasReferenceModel()) {
    Fail("algorithm.rx_scale", std::string("required for ") + agents::ToString(training.method) + " on " +
                                   (network.network ? "a given network" : "a network.case_file") +
                                   ": the reference model's R and X factor (no default but on a built-in "
                                   "feeder)");
  }
  RequireIn("agent.threads", compute_threads, 1, 256);
  RequireIn("run.max_memory_gb", max_memory_gb, 0, 1e6);
  if (max_steps < 0) Fail("run.max_steps", "= " + std::to_string(max_steps) + ": must be >= 0");
  if (training.buffer_size < training.sac.batch_size) {
    Fail("agent.buffer_size", "= " + std::to_string(training.buffer_size) +
                                  ": must be >= agent.batch_size (" +
                                  std::to_string(training.sac.batch_size) + ")");
  }
  if (training.num_threads > training.num_envs) Fail("workers.threads", "must be <= workers.count");
  ResolvedTraining({0, scenario.train_days}).Validate();
}

std::int64_t ExperimentOptions::TotalSteps() const {
  const std::int64_t full = static_cast<std::int64_t>(scenario.train_days) * grid::kStepsPerDay;
  return max_steps > 0 && max_steps < full ? max_steps : full;
}

agents::TrainingOptions ExperimentOptions::ResolvedTraining(const grid::DayRange& train_days) const {
  agents::TrainingOptions o = training;
  o.total_steps = TotalSteps();
  o.seed = o.sac.seed = o.td3.seed = seed;
  o.train_days = train_days;
  return o;
}

const char* ToString(TopologyTarget target) {
  switch (target) {
    case TopologyTarget::kBoth:
      return "both";
    case TopologyTarget::kField:
      return "field";
    case TopologyTarget::kModel:
      return "model";
  }
  return "?";
}

bool ExperimentOptions::HasReferenceModel() const {
  return reference.error.rx_scale > 0.0 || !network.feeder.empty();
}

grid::ModelError ExperimentOptions::ReferenceModelError() const {
  grid::ModelError e = reference.error;
  if (e.rx_scale > 0.0) return e;
  if (network.feeder.empty()) {
    Fail("algorithm.rx_scale",
         std::string("required for ") + (network.network ? "a given network" : "a network.case_file") +
             " (the reference model's R and X factor; no default but on a built-in feeder)");
  }
  e.rx_scale = opf::DefaultRxScale(network.feeder);
  return e;
}

grid::ModelError ExperimentOptions::OwnReferenceModel() const {
  return training.method == agents::Method::kMbo ? grid::ModelError::Exact() : ReferenceModelError();
}

opf::ReferenceCacheOptions ExperimentOptions::CacheOptions(const grid::ModelError& model) const {
  opf::ReferenceCacheOptions o;
  o.model = model;
  o.opf.mode = reference.opf_mode;
  o.opf.cv = env.cv;
  o.opf.vmin_pu = env.v_min_pu;
  o.opf.vmax_pu = env.v_max_pu;
  o.jobs = reference.cache_jobs;
  o.cache_dir = !reference.disk_cache         ? ""
                : reference.cache_dir.empty() ? opf::DefaultReferenceCacheDir()
                                              : reference.cache_dir;
  return o;
}

std::string ExperimentOptions::FeederLabel() const {
  if (!network.feeder.empty()) return network.feeder;
  if (!network.case_file.empty()) return network.case_file;
  return network.network ? network.network->name : "";
}

std::string CacheLabel(const grid::ModelError& model) {
  if (model.IsExact()) return "OPF, accurate model";
  return "OPF, reference model (" + model.Label() + ")";
}

}  // namespace vvc::experiment
