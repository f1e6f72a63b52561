// Large synthetic feeders for scaling studies: N copies of a feeder hung off
// the first copy's substation bus.
//
// Copy 0 is the base feeder itself. Every other copy k has the base's buses,
// branches, loads and devices, its buses numbered number + k * (largest base
// bus number); its substation (the base's slack bus) becomes a PQ bus without
// its generator (other generators are copied), tied to copy 0's slack bus by a short line of impedance
// tie_r_pu + j tie_x_pu. So the result has N times the buses, N times the
// devices (IB-ERs of every copy first, then SVCs: the action order) and one
// slack bus, and each copy sees nearly the base's voltages (lower by the tie
// line's drop, about 1e-3 pu x the copy's load in pu by default).
#pragma once

#include "vvc/grid/network.h"

namespace vvc::grid {

struct ReplicateOptions {
  int copies = 2;          // >= 1 (1: the base itself)
  double tie_r_pu = 1e-3;  // the tie line of each copy (per unit on base_mva, > 0 in R or X)
  double tie_x_pu = 1e-3;
  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// Throws core::InputError for bad options or a base that is not a valid
// network (ValidateNetwork).
Network ReplicateFeeder(const Network& base, const ReplicateOptions& options);

}  // namespace vvc::grid
