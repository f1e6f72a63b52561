// A scenario: the time series that drives a feeder, step by step.
//
// For every step t (96 steps a day, 15 minutes each) it gives a multiplier of
// each bus's nominal load (P and Q together) and the active power of each
// IB-ER in MW. Steps are numbered from 0 over all days: t = day * 96 + k.
//
// This header is the contract shared by the environment (which applies a
// step before solving the power flow) and the reference-action cache (which
// solves the reference OPF for every step).
#pragma once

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

  int NumDays() const { return num_steps / kStepsPerDay; }
  double LoadMultiplier(int t, int bus) const {
    return load_multiplier[static_cast<size_t>(t) * num_buses + bus];
  }
  double IberP(int t, int k) const { return iber_p_mw[static_cast<size_t>(t) * num_ibers + k]; }
};

// Writes step t of `scenario` into `out`, which must be a copy of `base`
// (same buses and devices): every bus load becomes base load x multiplier,
// and IB-ER k's p_mw becomes scenario.IberP(t, k). Device reactive set-points
// are left as they are. Throws core::InputError if the shapes disagree.
void ApplyScenarioStep(const Network& base, const Scenario& scenario, int t, Network& out);

}  // namespace vvc::grid
