#include "vvc/grid/scenario.h"

#include <string>

#include "vvc/core/error.h"

namespace vvc::grid {
namespace {

void CheckBranchCount(const Network& network, const Scenario& scenario) {
  if (scenario.num_branches != static_cast<int>(network.branches.size())) {
    throw core::InputError("scenario topology has " + std::to_string(scenario.num_branches) +
                           " branches, network '" + network.name + "' has " +
                           std::to_string(network.branches.size()));
  }
}

}  // namespace

void ApplyScenarioStep(const Network& base, const Scenario& scenario, int t, Network& out) {
  if (scenario.num_buses != base.BusCount() || out.BusCount() != base.BusCount() ||
      out.DeviceCount() != base.DeviceCount()) {
    throw core::InputError("scenario has " + std::to_string(scenario.num_buses) + " load columns, network '" +
                           base.name + "' has " + std::to_string(base.BusCount()) + " buses");
  }
  if (t < 0 || t >= scenario.num_steps) {
    throw core::InputError("scenario step " + std::to_string(t) + " out of range [0, " +
                           std::to_string(scenario.num_steps) + ")");
  }
  for (int i = 0; i < base.BusCount(); ++i) {
    const double m = scenario.LoadMultiplier(t, i);
    out.buses[i].pd_mw = base.buses[i].pd_mw * m;
    out.buses[i].qd_mvar = base.buses[i].qd_mvar * m;
  }
  int k = 0;
  for (int d = 0; d < base.DeviceCount(); ++d) {
    if (base.devices[d].kind != DeviceKind::kIber) continue;
    if (k >= scenario.num_ibers) {
      throw core::InputError("scenario has " + std::to_string(scenario.num_ibers) +
                             " IB-ER columns, network '" + base.name + "' has more IB-ERs");
    }
    out.devices[d].p_mw = scenario.IberP(t, k++);
  }
  if (k != scenario.num_ibers) {
    throw core::InputError("scenario has " + std::to_string(scenario.num_ibers) +
                           " IB-ER columns, network '" + base.name + "' has " + std::to_string(k));
  }
  if (!scenario.HasTopology()) return;
  CheckBranchCount(base, scenario);
  const int topology = scenario.TopologyOf(t);
  for (int l = 0; l < scenario.num_branches; ++l)
    out.branches[l].in_service = scenario.BranchInService(topology, l);
}

Network WithTopology(const Network& network, const Scenario& scenario, int k) {
  Network out = network;
  if (k < 0) return out;
  CheckBranchCount(network, scenario);
  if (k >= scenario.NumTopologies()) {
    throw core::InputError("scenario topology " + std::to_string(k) + " out of range [0, " +
                           std::to_string(scenario.NumTopologies()) + ")");
  }
  for (int l = 0; l < scenario.num_branches; ++l) out.branches[l].in_service = scenario.BranchInService(k, l);
  return out;
}

std::vector<int> SwitchedBranches(const Network& network, const Scenario& scenario) {
  std::vector<int> out;
  if (!scenario.HasTopology()) return out;
  CheckBranchCount(network, scenario);
  for (int l = 0; l < scenario.num_branches; ++l) {
    bool differs = false;
    for (int k = 0; k < scenario.NumTopologies() && !differs; ++k)
      differs = scenario.BranchInService(k, l) != network.branches[l].in_service;
    if (differs) out.push_back(l);
  }
  return out;
}

}  // namespace vvc::grid
