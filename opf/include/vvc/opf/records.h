// Binary records (core::RecordWriter / RecordReader) of the OPF's inputs: a
// network, a scenario and the OPF options.
//
// One writer/reader pair per type. The reference-action cache hashes these
// records into its key (reference_cache.h) and ships them to its worker
// processes in job files (reference_worker.h), so whatever the actions depend
// on is written exactly once, bit for bit (doubles as their IEEE-754 bits).
//
// What a record leaves out on purpose, because no solution depends on it:
// the network's name and OpfOptions::print_level. Callers that need them
// (the job file) write them beside the record.
//
// The readers throw core::InputError naming the record (RecordReader's `what`)
// for a truncated or inconsistent record: an enum out of range, an index that
// does not fit an int, a count larger than the record, a scenario whose arrays
// do not have num_steps x columns entries.
#pragma once

#include <memory>

#include "vvc/core/binary_record.h"
#include "vvc/grid/network.h"
#include "vvc/grid/scenario.h"
#include "vvc/grid/three_phase.h"
#include "vvc/opf/options.h"

namespace vvc::opf {

// base_mva, then buses, branches, generators and devices (each a u64 count and
// the elements' fields in declaration order). The name is not written.
void WriteNetwork(core::RecordWriter& w, const grid::Network& network);
grid::Network ReadNetwork(core::RecordReader& r);  // name left empty

// A three-phase view's feeder (grid/three_phase.h): its multiphase network
// (every element and field, impedance matrices entry by entry), the power
// flow options, first_device_load, position_node, position_names and taps.
// Written beside WriteNetwork's record of the view (which leaves it out, so
// that a balanced network's record stays the one vvc always used).
// MultiphaseOpf checks a view against its feeder (positions, devices).
void WriteThreePhaseFeeder(core::RecordWriter& w, const grid::ThreePhaseFeeder& feeder);
std::shared_ptr<const grid::ThreePhaseFeeder> ReadThreePhaseFeeder(core::RecordReader& r);

// num_steps, num_buses, num_ibers, load_multiplier, iber_p_mw.
void WriteScenario(core::RecordWriter& w, const grid::Scenario& scenario);
grid::Scenario ReadScenario(core::RecordReader& r);

// The scenario's topology (num_branches, branch_status, step_topology; three
// empty fields without one). Apart from WriteScenario so that a cache key of a
// scenario without a topology stays the one vvc always used.
void WriteScenarioTopology(core::RecordWriter& w, const grid::Scenario& scenario);
void ReadScenarioTopology(core::RecordReader& r, grid::Scenario& scenario);

// mode, cv, vmin_pu, vmax_pu, tolerance, max_iterations, warm_start (not
// print_level).
void WriteOpfOptions(core::RecordWriter& w, const OpfOptions& options);
OpfOptions ReadOpfOptions(core::RecordReader& r);  // print_level 0

}  // namespace vvc::opf
