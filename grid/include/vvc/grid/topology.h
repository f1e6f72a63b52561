// Topology that changes during a scenario: the feeder's branches switched day
// by day (a tie line closed, a sectionalising line opened), written into the
// scenario (Scenario::step_topology, grid/scenario.h) so that everything that
// applies a step follows it: the environment's power flows and safety layer,
// the OPF of the reference actions and the local controllers.
//
// Modes (docs/EXPERIMENT_AXES.md):
//  kFixed     the network's own statuses every day: the scenario gets no topology.
//  kSchedule  changes {first_day, switched}: from first_day on, until the next
//             change, the branches in `switched` have the other status than in
//             the network (as ModelError::switched_lines does for a model).
//             Days before the first change have the network's own statuses.
//  kRandom    every day on its own: with probability change_probability the
//             network's topology after `exchanges` random branch exchanges,
//             else the network's own. A branch exchange closes an open
//             switchable branch chosen uniformly, which on a radial network
//             closes exactly one loop, and opens a closed switchable branch of
//             that loop chosen uniformly (not the one just closed), so the
//             network is radial again with every bus fed (the branch exchange
//             of Civanlar, Grainger, Yin and Lee, "Distribution feeder
//             reconfiguration for loss reduction", IEEE Trans. Power Delivery
//             3(3), 1988); several exchanges follow each other (a later one
//             may undo an earlier). Day d's draw has its own stream of `seed`, so it
//             does not depend on how many days the scenario has.
// Radiality: kRandom keeps it by construction and needs a radial network;
// kSchedule's topologies must each leave every bus fed and, unless
// allow_meshed, be radial (in-service branches = buses - 1).
// Branches are 0-based indices into Network::branches (the case file's order:
// case33bw's tie lines are 32-36, case118zh's 117-131).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vvc/grid/network.h"
#include "vvc/grid/scenario.h"

namespace vvc::grid {

enum class TopologyMode { kFixed, kSchedule, kRandom };
const char* ToString(TopologyMode mode);  // "fixed", "schedule", "random"
// Throws core::InputError naming the known values.
TopologyMode ParseTopologyMode(const std::string& name);

struct TopologyChange {
  int first_day = 0;
  std::vector<int> switched;  // branches with the other status than the network's
  bool operator==(const TopologyChange& o) const {
    return first_day == o.first_day && switched == o.switched;
  }
};

struct TopologyOptions {
  TopologyMode mode = TopologyMode::kFixed;
  std::vector<TopologyChange> schedule;  // kSchedule: first days strictly increasing
  int exchanges = 1;                     // kRandom: branch exchanges per changed day (>= 1)
  double change_probability = 1.0;       // kRandom: in [0, 1]
  // kRandom: the branches that may be closed or opened; empty: every branch.
  std::vector<int> switchable_lines;
  std::uint64_t seed = 0;     // kRandom
  bool allow_meshed = false;  // kSchedule: topologies with loops allowed

  bool Changes() const { return mode != TopologyMode::kFixed; }
  // "random (1 exchange a day, p 1, seed 0)", "schedule (day 100: 35, 6 switched)", "fixed".
  std::string Label() const;
  // Throws core::InputError naming the bad field (keys as in the trainer's
  // YAML: topology.*); with a network, also branches out of its range.
  void Validate() const;
  void Validate(const Network& network) const;
  bool operator==(const TopologyOptions& o) const;
  bool operator!=(const TopologyOptions& o) const { return !(*this == o); }
};

// Writes the topology of every step of `scenario` (whole days of its
// num_steps) for `network`; kFixed removes any. Throws core::InputError for
// bad options, a schedule whose topology islands buses (naming the day and
// the buses) or has a loop without allow_meshed, or kRandom on a network
// that is not radial or has no open switchable branch.
void AttachTopology(const Network& network, const TopologyOptions& options, Scenario& scenario);

// Every in-service branch toggled in `switched` (each scenario topology),
// then checked again: a reference model that has these lines wrong while it
// follows the field's switching. Throws core::InputError when a topology then
// islands buses.
void SwitchInEveryTopology(const Network& network, const std::vector<int>& switched, Scenario& scenario);

// Every bus fed from the slack through in-service branches, with no loop.
bool IsRadial(const Network& network);

}  // namespace vvc::grid
