// The network model of a balanced distribution feeder.
//
// Units: powers in MW / MVAr (as MATPOWER), impedances in per unit on
// base_mva, voltages in pu, angles in degrees. Buses, branches, generators and
// devices are referred to by 0-based index into their vectors; `number` keeps
// the bus number of the source file for output.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace vvc::grid {

struct ThreePhaseFeeder;  // grid/three_phase.h

enum class BusType { kPQ = 1, kPV = 2, kSlack = 3, kIsolated = 4 };

struct Bus {
  int number = 0;  // as in the case file (MATPOWER bus_i)
  BusType type = BusType::kPQ;
  double pd_mw = 0.0;    // load
  double qd_mvar = 0.0;  // load
  double gs_mw = 0.0;    // shunt conductance, MW consumed at 1 pu
  double bs_mvar = 0.0;  // shunt susceptance, MVAr injected at 1 pu
  double vm_pu = 1.0;    // initial / set-point voltage magnitude
  double va_deg = 0.0;   // initial angle
  double base_kv = 0.0;
  double vmax_pu = 1.1;
  double vmin_pu = 0.9;
};

struct Branch {
  int from = 0;  // bus index
  int to = 0;    // bus index
  double r_pu = 0.0;
  double x_pu = 0.0;
  double b_pu = 0.0;  // total line-charging susceptance
  double tap = 1.0;   // off-nominal ratio (1 when MATPOWER's ratio is 0)
  double shift_deg = 0.0;
  bool in_service = true;
};

// A conventional generator of the case file (the substation at the slack bus).
struct Generator {
  int bus = 0;  // bus index
  double pg_mw = 0.0;
  double qg_mvar = 0.0;
  double vg_pu = 1.0;  // voltage set-point (slack and PV buses)
  bool in_service = true;
};

// Controllable reactive-power devices of the Volt-Var problem.
enum class DeviceKind { kIber, kSvc };

// How an IB-ER's reactive range is limited.
//  kBox:        q in [q_min_mvar, q_max_mvar] (the authors' code, the default).
//  kCapability: |q| <= sqrt(s_rating_mva^2 - p_max_mw^2) (the paper's form,
//               with the upper active limit p_max_mw, so the range is fixed).
enum class QLimitMode { kBox, kCapability };

struct Device {
  DeviceKind kind = DeviceKind::kIber;
  int bus = 0;            // bus index
  double p_mw = 0.0;      // present active output (IB-ER; 0 for an SVC)
  double p_max_mw = 0.0;  // active capacity (IB-ER)
  double q_mvar = 0.0;    // present reactive set-point
  double q_min_mvar = 0.0;
  double q_max_mvar = 0.0;
};

struct Network {
  std::string name;
  double base_mva = 1.0;
  std::vector<Bus> buses;
  std::vector<Branch> branches;
  std::vector<Generator> generators;
  std::vector<Device> devices;  // IB-ERs first, then SVCs (the action order)
  // Set for a three-phase feeder's view (grid/three_phase.h): buses are its
  // phase nodes, there are no branches, and the physics is in here.
  std::shared_ptr<const ThreePhaseFeeder> three_phase;
  bool IsThreePhase() const { return three_phase != nullptr; }

  int BusCount() const { return static_cast<int>(buses.size()); }
  int DeviceCount() const { return static_cast<int>(devices.size()); }
  // Index of the (single) slack bus.
  int SlackBus() const;
  // Index of the bus with this case-file number; throws InputError if none.
  int BusIndex(int number) const;
  double TotalLoadMw() const;
  double TotalLoadMvar() const;
};

// Checks the structural soundness of a network: one slack bus, finite
// non-negative impedances (no zero-impedance in-service branch), valid
// indices, every bus connected to the slack through in-service branches,
// device limits ordered. Throws InputError naming `source` and what is wrong.
void ValidateNetwork(const Network& network, const std::string& source);

// A copy with every branch's R and X multiplied by `factor` (the paper's
// inaccurate "reference model"). Requires factor > 0.
Network WithScaledImpedance(const Network& network, double factor);

// Multiplies every load (P and Q) by `factor`.
void ScaleLoads(Network& network, double factor);

// Copies what a step changes (grid::ApplyScenarioStep, an environment's
// set-points) from `from` into `to`: every bus's load, every device's P and
// Q, every generator's P and Q. Throws InputError unless the two have the
// same numbers of buses, devices and generators.
void CopyOperatingPoint(const Network& from, Network& to);

// Options for placing controllable devices.
struct DeviceOptions {
  double iber_p_max_mw = 1.5;    // active capacity of each IB-ER
  double iber_q_max_mvar = 2.0;  // box form: q in [-q_max, q_max]
  double svc_q_min_mvar = 0.0;
  double svc_q_max_mvar = 2.0;
  QLimitMode q_limit = QLimitMode::kBox;
  double iber_s_rating_mva = 2.5;  // capability form only
};

// An IB-ER's reactive limit q_max (its range is [-q_max, q_max]) under
// `options`' limit mode; throws InputError for a rating below the active
// capacity or unordered limits.
double IberQLimit(const DeviceOptions& options);

// Replaces the network's devices by IB-ERs and SVCs at the given 0-based bus
// indices, with limits from `options` (IB-ERs first, then SVCs). Throws
// InputError for an index out of range, a device at the slack bus or a bus
// given twice (one device per bus).
void PlaceDevices(Network& network, const std::vector<int>& iber_buses, const std::vector<int>& svc_buses,
                  const DeviceOptions& options);

}  // namespace vvc::grid
