#include "vvc/grid/three_phase.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "vvc/core/error.h"
#include "vvc/grid/profiles.h"

namespace vvc::grid {
namespace {

using core::InputError;

constexpr double kSqrt3 = 1.7320508075688772;

// The phase conductors (1, 2, 3) of each bus that the power flow has nodes for.
std::vector<std::vector<int>> PhasesOfBuses(const MultiphasePowerFlow& pf, int buses) {
  std::vector<std::vector<int>> phases(static_cast<size_t>(buses));
  for (int k = 0; k < pf.NodeCount(); ++k) {
    const int c = pf.NodeConductor(k);
    if (c >= 1 && c <= 3) phases[static_cast<size_t>(pf.NodeBus(k))].push_back(c);
  }
  for (std::vector<int>& p : phases) std::sort(p.begin(), p.end());
  return phases;
}

// Hops (lines and transformers) from bus `from` to every bus.
std::vector<int> Hops(const MultiphaseNetwork& net, int from) {
  std::vector<std::vector<int>> adjacent(static_cast<size_t>(net.BusCount()));
  const auto link = [&](int a, int b) {
    adjacent[static_cast<size_t>(a)].push_back(b);
    adjacent[static_cast<size_t>(b)].push_back(a);
  };
  for (const MpLine& l : net.lines) {
    if (l.in_service) link(l.from.bus, l.to.bus);
  }
  for (const MpTransformer& t : net.transformers)
    link(t.windings[0].terminal.bus, t.windings[1].terminal.bus);
  std::vector<int> hops(static_cast<size_t>(net.BusCount()), -1);
  std::vector<int> queue{from};
  hops[static_cast<size_t>(from)] = 0;
  for (size_t q = 0; q < queue.size(); ++q) {
    const int b = queue[q];
    for (const int c : adjacent[static_cast<size_t>(b)]) {
      if (hops[static_cast<size_t>(c)] >= 0) continue;
      hops[static_cast<size_t>(c)] = hops[static_cast<size_t>(b)] + 1;
      queue.push_back(c);
    }
  }
  return hops;
}

// The script's circuit solved with every load at `level` times its nominal
// value, under its own control.
MultiphaseResult SolveAtLevel(const MultiphaseNetwork& net, const MultiphasePowerFlowOptions& options,
                              double level, const std::string& what) {
  MultiphasePowerFlow pf(net, options);
  pf.SetLoadMultipliers(std::vector<double>(net.loads.size(), level));
  const MultiphaseResult r = pf.Solve();
  if (!r.converged()) {
    throw InputError(what + ": the power flow at " + std::to_string(level) + " x the nominal loads ended " +
                     std::string(ToString(r.status)));
  }
  return r;
}

}  // namespace

double DefaultTapLoadLevel() {
  const std::vector<double> shape = BuiltinDailyLoadShape();
  double sum = 0.0;
  for (const double v : shape) sum += v;
  return sum / static_cast<double>(shape.size());
}

DeviceOptions DefaultThreePhaseRatings(const OpenDssCircuit& circuit, int iber_count) {
  double kw = 0.0;
  for (const MpLoad& l : circuit.network.loads) {
    if (!l.is_device) kw += l.kw;
  }
  DeviceOptions o;
  o.iber_p_max_mw = kw / 1e3 / (2.0 * std::max(iber_count, 1));
  o.iber_q_max_mvar = o.iber_p_max_mw * 4.0 / 3.0;
  o.iber_s_rating_mva = o.iber_p_max_mw * 5.0 / 3.0;
  o.svc_q_min_mvar = 0.0;
  o.svc_q_max_mvar = o.iber_q_max_mvar;
  return o;
}

ThreePhasePlacement DefaultThreePhasePlacement(const OpenDssCircuit& circuit) {
  const MultiphaseNetwork& net = circuit.network;
  MultiphasePowerFlow pf(net, circuit.PowerFlowOptions());
  const MultiphaseResult& r = pf.Solve();
  if (!r.converged())
    throw InputError("three-phase device placement: the power flow at the nominal loads did not converge");
  // The primary voltage: the base of most of the load.
  std::map<double, double> load_at_base;
  for (const MpLoad& l : net.loads)
    load_at_base[net.bus_kv_base[static_cast<size_t>(l.terminal.bus)]] += l.kw;
  double primary = 0.0, most = -1.0;
  for (const auto& [kv, kw] : load_at_base) {
    if (kw > most) {
      most = kw;
      primary = kv;
    }
  }
  std::set<int> excluded{net.source.terminal.bus};
  for (const MpRegulator& g : net.regulators) {
    for (const MpWinding& w : net.transformers.at(static_cast<size_t>(g.transformer)).windings)
      excluded.insert(w.terminal.bus);
  }
  // Candidates: three-phase buses at the primary voltage, by their lowest phase voltage.
  const std::vector<std::vector<int>> phases = PhasesOfBuses(pf, net.BusCount());
  std::vector<double> lowest(static_cast<size_t>(net.BusCount()), HUGE_VAL);
  int phase_nodes = 0;
  for (int k = 0; k < pf.NodeCount(); ++k) {
    const int c = pf.NodeConductor(k);
    if (c < 1 || c > 3) continue;
    ++phase_nodes;
    double& v = lowest[static_cast<size_t>(pf.NodeBus(k))];
    v = std::min(v, r.node_vm_pu[static_cast<size_t>(k)]);
  }
  std::vector<int> candidates;
  for (int b = 0; b < net.BusCount(); ++b) {
    if (phases[static_cast<size_t>(b)].size() == 3 && !excluded.count(b) &&
        std::fabs(net.bus_kv_base[static_cast<size_t>(b)] - primary) < 1e-9)
      candidates.push_back(b);
  }
  // Lowest voltage first, ties by bus order.
  std::sort(candidates.begin(), candidates.end(), [&](int a, int b) {
    const double va = lowest[static_cast<size_t>(a)], vb = lowest[static_cast<size_t>(b)];
    return va < vb || (va == vb && a < b);
  });
  const int ibers = std::max(2, static_cast<int>(std::lround(phase_nodes / 70.0)));
  const int svcs = std::max(1, ibers / 2);
  std::vector<int> picked;
  std::vector<std::vector<int>> picked_hops;
  for (const int b : candidates) {
    if (static_cast<int>(picked.size()) == ibers + svcs) break;
    bool apart = true;
    for (const std::vector<int>& h : picked_hops)
      apart = apart && (h[static_cast<size_t>(b)] < 0 || h[static_cast<size_t>(b)] >= 3);
    if (!apart) continue;
    picked.push_back(b);
    picked_hops.push_back(Hops(net, b));
  }
  if (static_cast<int>(picked.size()) < ibers + svcs) {
    throw InputError("three-phase device placement: feeder '" + net.name + "' has " +
                     std::to_string(picked.size()) + " three-phase buses at " + std::to_string(primary) +
                     " kV far enough apart, " + std::to_string(ibers + svcs) +
                     " needed; give network.iber_buses and network.svc_buses");
  }
  ThreePhasePlacement p;
  for (int i = 0; i < ibers + svcs; ++i)
    (i < ibers ? p.iber_buses : p.svc_buses).push_back(net.bus_names[static_cast<size_t>(picked[i])]);
  return p;
}

Network ThreePhaseNetwork(const OpenDssCircuit& circuit, const ThreePhaseOptions& devices,
                          const std::string& name) {
  auto feeder = std::make_shared<ThreePhaseFeeder>();
  feeder->network = circuit.network;
  MultiphaseNetwork& net = feeder->network;
  // Taps: those the script's control reaches at the tap load level.
  const double level = devices.tap_load_level > 0.0 ? devices.tap_load_level : DefaultTapLoadLevel();
  if (!(level > 0.0) || !std::isfinite(level) || level > 10.0)
    throw InputError("tap_load_level must be in (0, 10], got " + std::to_string(devices.tap_load_level));
  const MultiphaseResult set = SolveAtLevel(net, circuit.PowerFlowOptions(), level, "feeder '" + name + "'");
  for (size_t g = 0; g < net.regulators.size(); ++g) {
    const MpRegulator& reg = net.regulators[g];
    net.transformers.at(static_cast<size_t>(reg.transformer)).windings[reg.winding].tap = set.taps[g];
  }
  feeder->taps = set.taps;
  feeder->power_flow = circuit.PowerFlowOptions();
  feeder->power_flow.regulate = false;

  // The devices, as constant-power loads on their buses' phases.
  ThreePhasePlacement placement{devices.iber_buses, devices.svc_buses};
  if (placement.iber_buses.empty() && placement.svc_buses.empty())
    placement = DefaultThreePhasePlacement(circuit);
  const std::vector<std::vector<int>> phases =
      PhasesOfBuses(MultiphasePowerFlow(net, feeder->power_flow), net.BusCount());
  const double share = devices.per_phase ? 1.0 / 3.0 : 1.0;
  const double iber_q = IberQLimit(devices.ratings) * share;
  // Devices connect wye to ground, or delta where every load at their
  // voltage is delta: a three-wire feeder (IEEE 37), where a wye injection
  // to ground would meet no ground reference but the anti-float.
  std::map<double, double> wye_kw, delta_kw;
  for (const MpLoad& l : net.loads) {
    (l.delta ? delta_kw : wye_kw)[net.bus_kv_base[static_cast<size_t>(l.terminal.bus)]] += l.kw;
  }
  const auto delta_at = [&](int bus) {
    const double kv = net.bus_kv_base[static_cast<size_t>(bus)];
    return delta_kw[kv] > 0.0 && wye_kw[kv] == 0.0;
  };
  struct Placed {
    DeviceKind kind;
    int bus;
    std::vector<int> conductors;
    bool delta;
  };
  std::vector<Placed> placed;
  std::set<int> used;
  const auto place = [&](const std::string& bus_name, DeviceKind kind) {
    const std::string what =
        std::string(kind == DeviceKind::kIber ? "IB-ER" : "SVC") + " bus '" + bus_name + "'";
    const int bus = net.FindBus(bus_name);
    if (bus < 0) throw InputError(what + ": feeder '" + name + "' has no such bus");
    if (bus == net.source.terminal.bus) throw InputError(what + " is the source's");
    if (!used.insert(bus).second) throw InputError(what + " is given twice: place one device per bus");
    const std::vector<int>& ph = phases[static_cast<size_t>(bus)];
    if (ph.empty()) throw InputError(what + " has no phase conductors");
    const bool delta = delta_at(bus);
    if (!delta) {
      if (devices.per_phase) {
        for (const int c : ph) placed.push_back({kind, bus, {c}, false});
      } else {
        placed.push_back({kind, bus, ph, false});
      }
      return;
    }
    // Delta: across conductor pairs (1-2, 2-3, 3-1 on three phases; the pair on two).
    if (ph.size() < 2)
      throw InputError(what + ": a delta-connected device needs two phases, the bus has one");
    if (ph.size() == 2 || !devices.per_phase) {
      placed.push_back({kind, bus, ph, true});
      return;
    }
    for (int p = 0; p < 3; ++p) placed.push_back({kind, bus, {ph[p], ph[(p + 1) % 3]}, true});
  };
  for (const std::string& b : placement.iber_buses) place(b, DeviceKind::kIber);
  for (const std::string& b : placement.svc_buses) place(b, DeviceKind::kSvc);
  feeder->first_device_load = static_cast<int>(net.loads.size());
  for (const Placed& d : placed) {
    MpLoad l;
    const std::string& bus = net.bus_names[static_cast<size_t>(d.bus)];
    l.name = std::string(d.kind == DeviceKind::kIber ? "vvc_iber_" : "vvc_svc_") + bus;
    if (devices.per_phase) {
      for (const int c : d.conductors) l.name += "_" + std::to_string(c);
    }
    l.terminal = Terminal{d.bus, d.conductors};
    l.delta = d.delta;
    // A delta pair is one connection (phases 1); three conductors in delta or wye are three.
    l.phases = d.delta && d.conductors.size() == 2 ? 1 : static_cast<int>(d.conductors.size());
    const double base_ll = net.bus_kv_base[static_cast<size_t>(d.bus)];
    l.kv = l.phases == 1 && !d.delta ? base_ll / kSqrt3 : base_ll;
    l.is_device = true;
    net.loads.push_back(l);
  }

  MultiphasePowerFlow pf(net, feeder->power_flow);
  Network out;
  out.name = name;
  out.base_mva = 1.0;
  std::vector<int> position_of(static_cast<size_t>(pf.NodeCount()), -1);
  const std::vector<int>& source_nodes = pf.SourceNodes();
  for (int k = 0; k < pf.NodeCount(); ++k) {
    const int c = pf.NodeConductor(k);
    if (c < 1 || c > 3) continue;
    position_of[static_cast<size_t>(k)] = static_cast<int>(feeder->position_node.size());
    feeder->position_node.push_back(k);
    feeder->position_names.push_back(pf.NodeName(k));
    Bus b;
    b.number = static_cast<int>(out.buses.size()) + 1;
    if (std::find(source_nodes.begin(), source_nodes.end(), k) != source_nodes.end())
      b.type = k == source_nodes[0] ? BusType::kSlack : BusType::kPV;
    b.base_kv = net.bus_kv_base[static_cast<size_t>(pf.NodeBus(k))];
    out.buses.push_back(b);
  }
  for (const MultiphasePowerFlow::ConnectionInfo& c : pf.Connections()) {
    if (c.load >= feeder->first_device_load) continue;
    const int pos = position_of[static_cast<size_t>(c.node)];
    if (pos < 0) continue;
    out.buses[static_cast<size_t>(pos)].pd_mw += c.kw / 1e3;
    out.buses[static_cast<size_t>(pos)].qd_mvar += c.kvar / 1e3;
  }
  for (const Placed& d : placed) {
    Device dev;
    dev.kind = d.kind;
    int first = -1;
    for (int k = 0; k < pf.NodeCount() && first < 0; ++k) {
      if (pf.NodeBus(k) == d.bus && pf.NodeConductor(k) == d.conductors[0]) first = k;
    }
    dev.bus = position_of[static_cast<size_t>(first)];
    if (d.kind == DeviceKind::kIber) {
      dev.p_max_mw = devices.ratings.iber_p_max_mw * share;
      dev.q_min_mvar = -iber_q;
      dev.q_max_mvar = iber_q;
    } else {
      dev.q_min_mvar = devices.ratings.svc_q_min_mvar * share;
      dev.q_max_mvar = devices.ratings.svc_q_max_mvar * share;
    }
    out.devices.push_back(dev);
  }
  out.three_phase = std::move(feeder);
  return out;
}

void RequireBalanced(const Network& network, const std::string& what) {
  if (network.IsThreePhase()) {
    throw InputError(what + " needs a balanced feeder; '" + network.name +
                     "' is a three-phase one (vvc has no three-phase safety layer or local controllers yet)");
  }
}

}  // namespace vvc::grid
