#include "vvc/experiment/build.h"

#include <chrono>
#include <cstdio>

#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/matpower.h"
#include "vvc/grid/profiles.h"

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

}  // namespace

grid::Network BuildNetwork(const ExperimentOptions& o) {
  const NetworkSource& n = o.network;
  if (n.network) return *n.network;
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
  grid::ValidateScenario(scenario, net, "scenario");
  return scenario;
}

opf::ReferenceActions BuildReferenceActions(const ExperimentOptions& o, const grid::Network& net,
                                            const grid::Scenario& scenario, double rx_scale,
                                            BuildObserver* observer) {
  opf::ReferenceCacheOptions co = o.CacheOptions(rx_scale);
  const std::string label = CacheLabel(rx_scale);
  if (observer) {
    co.progress = [observer, &label](int done, int total) { observer->OnCacheProgress(label, done, total); };
  }
  const auto t0 = Clock::now();
  opf::ReferenceActions ref = o.reference.disk_cache ? opf::LoadOrComputeReferenceActions(net, scenario, co)
                                                     : opf::ComputeReferenceActions(net, scenario, co);
  if (!o.reference.disk_cache) ref.cache_note = "computed, not cached";
  if (observer) {
    observer->OnCacheDone(label);
    observer->OnLog("reference actions: " + std::to_string(ref.num_steps) + " steps x " +
                    std::to_string(ref.num_devices) + " devices, rx_scale " + Format("%g", co.rx_scale) +
                    ", " + ref.cache_note + " (" + Format("%.1f", SecondsSince(t0)) + " s), " +
                    std::to_string(ref.failed_steps) + " failed steps");
  }
  return ref;
}

BaselineTables BuildBaselines(const ExperimentOptions& o, const grid::Network& net,
                              const grid::Scenario& scenario, const opf::ReferenceActions* own,
                              double own_rx_scale, BuildObserver* observer) {
  BaselineTables b;
  if (!o.baselines) return b;
  if (!o.HasReferenceModel() && observer) {
    observer->OnWarning("baselines: no algorithm.rx_scale for this network, so no WMBO baseline");
  }
  auto actions = [&](double rx_scale) {
    if (own != nullptr && own_rx_scale == rx_scale) return *own;
    return BuildReferenceActions(o, net, scenario, rx_scale, observer);
  };
  b.mbo = actions(1.0);
  if (o.HasReferenceModel()) b.wmbo = actions(o.ReferenceModelRxScale());
  return b;
}

CachePlan PlanCaches(const ExperimentOptions& options) {
  options.Validate();
  CachePlan plan;
  plan.network = BuildNetwork(options);
  plan.scenario = BuildScenario(options, plan.network);
  std::vector<double> scales;
  if (!options.reference.disk_cache) return plan;  // solved in memory: no cache files
  if (agents::UsesReference(options.training.method)) scales.push_back(options.OwnReferenceRxScale());
  if (options.baselines) {
    scales.push_back(1.0);
    if (options.HasReferenceModel()) scales.push_back(options.ReferenceModelRxScale());
  }
  for (const double rx : scales) {
    bool seen = false;
    for (const PlannedCache& c : plan.caches) seen = seen || c.options.rx_scale == rx;
    if (seen) continue;
    PlannedCache c;
    c.label = CacheLabel(rx);
    c.options = options.CacheOptions(rx);
    c.key = opf::ReferenceCacheKey(plan.network, plan.scenario, c.options);
    plan.caches.push_back(std::move(c));
  }
  return plan;
}

}  // namespace vvc::experiment
