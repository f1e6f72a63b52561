#include "vvc/experiment/build.h"

#include <chrono>
#include <cstdio>
#include <optional>

#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/matpower.h"
#include "vvc/grid/opendss.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/three_phase.h"

namespace vvc::experiment {
namespace {

using core::InputError;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string Format(const char* fmt, double a) {
  char text[64];
  std::snprintf(text, sizeof text, fmt, a);
  return text;
}

// The parameters of a fully connected network in -> hidden... -> out.
double MlpParameters(int in, const std::vector<int>& hidden, int out) {
  double n = 0;
  int from = in;
  for (const int h : hidden) {
    n += static_cast<double>(from) * h + h;
    from = h;
  }
  return n + static_cast<double>(from) * out + out;
}

std::string Gigabytes(double bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f GB", bytes / 1e9);
  return text;
}

// /proc/meminfo's MemAvailable in bytes; 0 when unknown.
double AvailableBytes() {
  std::FILE* f = std::fopen("/proc/meminfo", "r");
  if (f == nullptr) return 0;
  char line[256];
  double kb = 0;
  while (std::fgets(line, sizeof line, f)) {
    if (std::sscanf(line, "MemAvailable: %lf kB", &kb) == 1) break;
  }
  std::fclose(f);
  return kb * 1024.0;
}

}  // namespace

std::string MemoryEstimate::Text() const {
  return "about " + Gigabytes(total_bytes) + " (replay buffer " + Gigabytes(replay_bytes) + ", networks " +
         Gigabytes(networks_bytes) + ", scenario and reference tables " + Gigabytes(scenario_bytes) + ")";
}

MemoryEstimate EstimateMemory(const ExperimentOptions& o, const grid::Network& net) {
  const double n = net.BusCount(), m = net.DeviceCount();
  const double state = 3 * n + m;
  const double steps = static_cast<double>(o.scenario.NumDays()) * grid::kStepsPerDay;
  MemoryEstimate e;
  // The scenario (loads and IB-ER powers) and up to three reference tables;
  // the environments share them.
  e.scenario_bytes = steps * (n + m) * 8.0 + 3.0 * steps * m * 8.0;
  if (agents::UsesLearner(o.training.method)) {
    const agents::TrainingOptions& t = o.training;
    const bool td3 = agents::IsTd3(t.method);
    const agents::LearnerOptions& l = td3 ? static_cast<const agents::LearnerOptions&>(t.td3)
                                          : static_cast<const agents::LearnerOptions&>(t.sac);
    const double scalar = l.precision == agents::Precision::kFloat64 ? 8.0 : 4.0;
    const double actor =
        MlpParameters(static_cast<int>(state), l.actor_hidden, static_cast<int>((td3 ? 1 : 2) * m));
    const double critic = MlpParameters(static_cast<int>(state + m), l.critic_hidden, 1);
    const bool targets = l.gamma > 0.0;
    // Parameters, gradients and two Adam moments; target copies; a batch's
    // activations and their gradients.
    double hidden = 0;
    for (const int h : l.actor_hidden) hidden += h;
    for (const int h : l.critic_hidden) hidden += 2.0 * h;
    e.networks_bytes = (actor + 2 * critic) * scalar * 4.0 +
                       (targets ? (2 * critic + (td3 ? actor : 0)) * scalar : 0.0) +
                       static_cast<double>(l.batch_size) * hidden * scalar * 6.0;
    // float32 rows: state, action, reward, next state, done.
    e.replay_bytes = static_cast<double>(t.buffer_size) * (2 * state + m + 2) * 4.0;
  }
  // A checkpoint's save holds the state once more, a resume twice more.
  e.total_bytes = 3.0 * (e.replay_bytes + e.networks_bytes) + e.scenario_bytes + 256e6;
  return e;
}

void CheckMemory(const ExperimentOptions& o, const grid::Network& net) {
  const MemoryEstimate e = EstimateMemory(o, net);
  const double limit = o.max_memory_gb > 0.0 ? o.max_memory_gb * 1e9 : AvailableBytes();
  if (limit <= 0.0 || e.total_bytes <= limit) return;
  throw InputError(std::string(o.max_memory_gb > 0.0 ? "run.max_memory_gb" : "memory") +
                   ": this run would need " + e.Text() + ", more than the " + Gigabytes(limit) +
                   (o.max_memory_gb > 0.0 ? " it allows" : " this machine has available") +
                   "; make agent.buffer_size, agent.hidden or scenario.train_days smaller" +
                   (o.max_memory_gb > 0.0 ? "" : " (or set run.max_memory_gb to allow more)"));
}

std::string NetworkText(const grid::Network& net) {
  if (!net.IsThreePhase()) {
    return net.name + ": " + std::to_string(net.BusCount()) + " buses, " + std::to_string(net.DeviceCount()) +
           " devices";
  }
  const grid::ThreePhaseFeeder& f = *net.three_phase;
  std::string ibers, svcs;
  for (const grid::Device& d : net.devices) {
    std::string& list = d.kind == grid::DeviceKind::kIber ? ibers : svcs;
    list += (list.empty() ? "" : " ") + f.position_names[static_cast<size_t>(d.bus)];
  }
  return net.name + ": three-phase, " + std::to_string(net.BusCount()) + " phase nodes, " +
         std::to_string(net.DeviceCount()) + " devices (IB-ERs at " + (ibers.empty() ? "none" : ibers) +
         "; SVCs at " + (svcs.empty() ? "none" : svcs) + ")";
}

grid::Network BuildNetwork(const ExperimentOptions& o) {
  const NetworkSource& n = o.network;
  if (n.network) return *n.network;
  if (n.IsThreePhase()) {
    const grid::OpenDssCircuit circuit =
        n.case_file.empty() ? grid::BuiltinOpenDss(n.feeder) : grid::ReadOpenDss(n.case_file);
    grid::ThreePhaseOptions devices;
    for (const int b : n.iber_buses) devices.iber_buses.push_back(std::to_string(b));
    for (const int b : n.svc_buses) devices.svc_buses.push_back(std::to_string(b));
    devices.per_phase = n.per_phase_devices;
    devices.tap_load_level = n.tap_load_level;
    devices.ratings = n.devices;
    return grid::ThreePhaseNetwork(circuit, devices, n.case_file.empty() ? n.feeder : circuit.network.name);
  }
  grid::Network net =
      n.case_file.empty() ? grid::BuiltinNetwork(n.feeder) : grid::ReadMatpowerCase(n.case_file);
  std::vector<int> ibers = n.iber_buses, svcs = n.svc_buses;
  if (ibers.empty() && svcs.empty()) {
    const grid::DevicePlacement p = grid::PaperPlacement(n.feeder);
    ibers = p.iber_buses;
    svcs = p.svc_buses;
  }
  grid::PlaceDevices(net, ibers, svcs, n.devices);
  if (net.DeviceCount() == 0)
    throw InputError("network.iber_buses / network.svc_buses: no devices to control");
  return net;
}

grid::Scenario BuildScenario(const ExperimentOptions& o, const grid::Network& net) {
  const ScenarioSource& s = o.scenario;
  const grid::ScenarioOptions so = s.ResolvedOptions();
  grid::Scenario scenario;
  if (s.profiles) {
    scenario = grid::BuildScenario(net, *s.profiles, so);
  } else if (s.source == "builtin") {
    scenario = grid::BuiltinScenario(net, so);
  } else {
    const grid::Profiles profiles =
        s.source == "npy" ? grid::ReadProfilesNpy(s.load_file, s.gen_file, net)
                          : grid::ReadProfilesCsv(s.load_file, {s.csv_load_column}, {s.csv_gen_column}, net);
    const int profile_days = profiles.num_steps / grid::kStepsPerDay;
    // A one-day profile is a daily shape meant to repeat; a longer one is a
    // record of real days that must cover the run.
    if (profile_days > 1 && profile_days < so.num_days) {
      throw InputError(
          "scenario: " + s.load_file + " holds " + std::to_string(profile_days) +
          " days, the run needs scenario.train_days + scenario.test_days = " + std::to_string(so.num_days));
    }
    scenario = grid::BuildScenario(net, profiles, so);
  }
  if (o.topology.InField()) grid::AttachTopology(net, o.topology.options, scenario);
  grid::ValidateScenario(scenario, net, "scenario");
  return scenario;
}

grid::Scenario ModelScenario(const ExperimentOptions& o, const grid::Network& net,
                             const grid::Scenario& scenario, const grid::ModelError& model) {
  if (model.IsExact() || !o.topology.options.Changes()) return scenario;
  grid::Scenario s = scenario;
  if (o.topology.InModel()) {
    if (!s.HasTopology()) grid::AttachTopology(net, o.topology.options, s);
    grid::SwitchInEveryTopology(grid::ApplyModelError(net, model), model.switched_lines, s);
  } else {
    grid::AttachTopology(net, grid::TopologyOptions{}, s);  // the model keeps the case file's
  }
  return s;
}

opf::ReferenceActions BuildReferenceActions(const ExperimentOptions& o, const grid::Network& net,
                                            const grid::Scenario& scenario, const grid::ModelError& model,
                                            BuildObserver* observer) {
  opf::ReferenceCacheOptions co = o.CacheOptions(model);
  const std::string label = CacheLabel(model);
  if (observer) {
    co.progress = [observer, &label](int done, int total) { observer->OnCacheProgress(label, done, total); };
  }
  const auto t0 = Clock::now();
  // The model's own scenario only when its topology differs from the field's (a copy of every step).
  std::optional<grid::Scenario> own;
  if (o.topology.options.Changes() && !model.IsExact()) own = ModelScenario(o, net, scenario, model);
  const grid::Scenario& seen = own ? *own : scenario;
  opf::ReferenceActions ref = o.reference.disk_cache ? opf::LoadOrComputeReferenceActions(net, seen, co)
                                                     : opf::ComputeReferenceActions(net, seen, co);
  if (!o.reference.disk_cache) ref.cache_note = "computed, not cached";
  if (observer) {
    observer->OnCacheDone(label);
    observer->OnLog("reference actions: " + std::to_string(ref.num_steps) + " steps x " +
                    std::to_string(ref.num_devices) + " devices, model " + co.model.Label() + ", " +
                    ref.cache_note + " (" + Format("%.1f", SecondsSince(t0)) + " s), " +
                    std::to_string(ref.failed_steps) + " failed steps");
  }
  return ref;
}

opf::ReferenceActions BuildLocalControlActions(const ExperimentOptions& o, const grid::Network& net,
                                               const grid::Scenario& scenario, grid::LocalControlKind kind,
                                               BuildObserver* observer) {
  const auto t0 = Clock::now();
  const grid::LocalControlActions local = grid::SolveLocalControl(net, scenario, o.LocalControl(kind));
  opf::ReferenceActions a;
  a.num_steps = local.num_steps;
  a.num_devices = local.num_devices;
  a.q_mvar = local.q_mvar;
  a.status.reserve(local.status.size());
  for (const grid::LocalControlStatus s : local.status) {
    a.status.push_back(s == grid::LocalControlStatus::kConverged ? opf::OpfStatus::kOptimal
                                                                 : opf::OpfStatus::kFailed);
  }
  a.failed_steps = local.failed_steps;
  a.cache_note = "solved in memory";
  if (observer) {
    observer->OnLog(std::string("local control ") + grid::ToString(kind) + ": " +
                    std::to_string(a.num_steps) + " steps x " + std::to_string(a.num_devices) + " devices, " +
                    Format("%.1f", static_cast<double>(local.power_flows) / std::max(a.num_steps, 1)) +
                    " power flows per step (" + Format("%.1f", SecondsSince(t0)) + " s), " +
                    std::to_string(a.failed_steps) + " steps not converged");
    if (a.failed_steps > 0) {
      observer->OnWarning("local control " + std::string(grid::ToString(kind)) + ": " +
                          std::to_string(a.failed_steps) +
                          " steps did not reach the equilibrium; their last iterate stands");
    }
  }
  return a;
}

namespace {

grid::LocalControlKind LocalKindOf(ResidualBase base) {
  return base == ResidualBase::kDroop ? grid::LocalControlKind::kDroop : grid::LocalControlKind::kVoltVar;
}

}  // namespace

opf::ReferenceActions BuildOwnReference(const ExperimentOptions& o, const grid::Network& net,
                                        const grid::Scenario& scenario, BuildObserver* observer) {
  if (o.UsesLocalBase()) return BuildLocalControlActions(o, net, scenario, LocalKindOf(o.base), observer);
  return BuildReferenceActions(o, net, scenario, o.OwnReferenceModel(), observer);
}

BaselineTables BuildBaselines(const ExperimentOptions& o, const grid::Network& net,
                              const grid::Scenario& scenario, const opf::ReferenceActions* own,
                              BuildObserver* observer) {
  BaselineTables b;
  if (!o.baselines) return b;
  if (!o.HasReferenceModel() && observer) {
    observer->OnWarning("baselines: no algorithm.rx_scale for this network, so no WMBO baseline");
  }
  const bool own_opf = own != nullptr && !o.UsesLocalBase();
  const grid::ModelError own_model = own_opf ? o.OwnReferenceModel() : grid::ModelError{};
  auto actions = [&](const grid::ModelError& model) {
    if (own_opf && own_model == model) return *own;
    return BuildReferenceActions(o, net, scenario, model, observer);
  };
  b.mbo = actions(grid::ModelError::Exact());
  if (o.HasReferenceModel()) b.wmbo = actions(o.ReferenceModelError());
  if (o.RecordsLocalBaselines()) {
    auto local = [&](ResidualBase base) {
      if (own != nullptr && o.UsesLocalBase() && o.base == base) return *own;
      return BuildLocalControlActions(o, net, scenario, LocalKindOf(base), observer);
    };
    b.volt_var = local(ResidualBase::kVoltVar);
    b.droop = local(ResidualBase::kDroop);
  }
  return b;
}

CachePlan PlanCaches(const ExperimentOptions& options) {
  options.Validate();
  CachePlan plan;
  plan.network = BuildNetwork(options);
  plan.scenario = BuildScenario(options, plan.network);
  std::vector<grid::ModelError> models;
  if (!options.reference.disk_cache) return plan;  // solved in memory: no cache files
  if (agents::UsesReference(options.training.method) && !options.UsesLocalBase())
    models.push_back(options.OwnReferenceModel());
  if (options.baselines) {
    models.push_back(grid::ModelError::Exact());
    if (options.HasReferenceModel()) models.push_back(options.ReferenceModelError());
  }
  for (const grid::ModelError& model : models) {
    bool seen = false;
    for (const PlannedCache& c : plan.caches) seen = seen || c.options.model == model;
    if (seen) continue;
    PlannedCache c;
    c.label = CacheLabel(model);
    c.options = options.CacheOptions(model);
    c.key = options.topology.options.Changes()
                ? opf::ReferenceCacheKey(
                      plan.network, ModelScenario(options, plan.network, plan.scenario, model), c.options)
                : opf::ReferenceCacheKey(plan.network, plan.scenario, c.options);
    plan.caches.push_back(std::move(c));
  }
  return plan;
}

}  // namespace vvc::experiment
