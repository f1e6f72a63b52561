// A scenario: the time series that drives a feeder, step by step.
//
// For every step t (96 steps a day, 15 minutes each) it gives a multiplier of
// each bus's nominal load (P and Q together) and the active power of each
// IB-ER in MW. Steps are numbered from 0 over all days: t = day * 96 + k.
// It may also give the branches' statuses step by step (tie lines switched:
// grid/topology.h builds them); without, every step has the network's own.
//
// This header is the contract shared by the environment (which applies a
// step before solving the power flow) and the reference-action cache (which
// solves the reference OPF for every step).
#pragma once

#include <cstdint>
#include <vector>

#include "vvc/grid/network.h"

namespace vvc::grid {

inline constexpr int kStepsPerDay = 96;

struct Scenario {
  int num_steps = 0;
  int num_buses = 0;                    // multipliers per step (one per bus, in bus order)
  int num_ibers = 0;                    // IB-ER active powers per step (in device order)
  std::vector<double> load_multiplier;  // [t * num_buses + bus]
  std::vector<double> iber_p_mw;        // [t * num_ibers + k]

  // Topology (empty step_topology: the network's own branch statuses at
  // every step). Step t's branch l is in service when
  // branch_status[step_topology[t] * num_branches + l] is 1: the scenario's
  // distinct topologies, numbered 0, 1, ..., one row of num_branches each.
  int num_branches = 0;
  std::vector<std::uint8_t> branch_status;  // [k * num_branches + l], 1 in service
  std::vector<int> step_topology;           // [t] -> k

  int NumDays() const { return num_steps / kStepsPerDay; }
  bool HasTopology() const { return !step_topology.empty(); }
  int NumTopologies() const {
    return num_branches > 0 ? static_cast<int>(branch_status.size()) / num_branches : 0;
  }
  // The topology of step t; -1 without (the network's own).
  int TopologyOf(int t) const { return HasTopology() ? step_topology[static_cast<size_t>(t)] : -1; }
  bool BranchInService(int k, int l) const {
    return branch_status[static_cast<size_t>(k) * num_branches + l] != 0;
  }
  double LoadMultiplier(int t, int bus) const {
    return load_multiplier[static_cast<size_t>(t) * num_buses + bus];
  }
  double IberP(int t, int k) const { return iber_p_mw[static_cast<size_t>(t) * num_ibers + k]; }
};

// Writes step t of `scenario` into `out`, which must be a copy of `base`
// (same buses and devices): every bus load becomes base load x multiplier,
// and IB-ER k's p_mw becomes scenario.IberP(t, k); with a topology, every
// branch's in_service becomes step t's. Device reactive set-points are left
// as they are. Throws core::InputError if the shapes disagree.
void ApplyScenarioStep(const Network& base, const Scenario& scenario, int t, Network& out);

// `network` with the branch statuses of the scenario's topology k (k = -1:
// `network` itself).
Network WithTopology(const Network& network, const Scenario& scenario, int k);

// Branches whose status differs, in some topology of the scenario, from the
// network's own (ascending; empty without a topology): the lines a policy's
// state reports (EnvironmentOptions::topology_in_state).
std::vector<int> SwitchedBranches(const Network& network, const Scenario& scenario);

}  // namespace vvc::grid
