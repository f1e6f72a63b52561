#include "vvc/grid/network.h"

#include <cmath>
#include <map>
#include <numeric>
#include <sstream>

#include "vvc/core/error.h"

namespace vvc::grid {
namespace {

using core::InputError;

bool IsFinite(double v) { return std::isfinite(v); }

// "33 buses, 4 devices, 1 generators": what CopyOperatingPoint compares.
std::string Counts(const Network& n) {
  return std::to_string(n.BusCount()) + " buses, " + std::to_string(n.DeviceCount()) + " devices, " +
         std::to_string(n.generators.size()) + " generators";
}

}  // namespace

int Network::SlackBus() const {
  for (int i = 0; i < BusCount(); ++i) {
    if (buses[i].type == BusType::kSlack) return i;
  }
  throw InputError("network '" + name + "' has no slack bus");
}

int Network::BusIndex(int number) const {
  for (int i = 0; i < BusCount(); ++i) {
    if (buses[i].number == number) return i;
  }
  throw InputError("network '" + name + "' has no bus number " + std::to_string(number));
}

double Network::TotalLoadMw() const {
  return std::accumulate(buses.begin(), buses.end(), 0.0, [](double s, const Bus& b) { return s + b.pd_mw; });
}

double Network::TotalLoadMvar() const {
  return std::accumulate(buses.begin(), buses.end(), 0.0,
                         [](double s, const Bus& b) { return s + b.qd_mvar; });
}

void ValidateNetwork(const Network& net, const std::string& source) {
  auto fail = [&](const std::string& what) { throw InputError(source + ": " + what); };
  if (net.IsThreePhase()) {
    fail("'" + net.name +
         "' is a three-phase feeder; this needs a balanced one (on three-phase feeders vvc has the "
         "multiphase power flow, the environment and the three-phase OPF, not yet the safety layer, the "
         "local controllers or topology changes)");
  }
  const int n = net.BusCount();
  if (n == 0) fail("network has no buses");
  if (!(net.base_mva > 0.0) || !IsFinite(net.base_mva)) {
    fail("baseMVA must be a positive number, got " + std::to_string(net.base_mva));
  }
  int slack_count = 0;
  for (int i = 0; i < n; ++i) {
    const Bus& b = net.buses[i];
    for (double v : {b.pd_mw, b.qd_mvar, b.gs_mw, b.bs_mvar, b.vm_pu, b.va_deg}) {
      if (!IsFinite(v)) fail("bus " + std::to_string(b.number) + " has a non-finite value");
    }
    if (b.vm_pu <= 0.0) fail("bus " + std::to_string(b.number) + " has Vm <= 0");
    if (b.type == BusType::kSlack) ++slack_count;
  }
  if (slack_count != 1) {
    fail("network must have exactly one slack bus (type 3), found " + std::to_string(slack_count));
  }
  for (size_t k = 0; k < net.branches.size(); ++k) {
    const Branch& br = net.branches[k];
    const std::string label = "branch " + std::to_string(k + 1);
    if (br.from < 0 || br.from >= n || br.to < 0 || br.to >= n) fail(label + " refers to an unknown bus");
    if (br.from == br.to) fail(label + " connects a bus to itself");
    for (double v : {br.r_pu, br.x_pu, br.b_pu, br.tap, br.shift_deg}) {
      if (!IsFinite(v)) fail(label + " has a non-finite value");
    }
    if (br.r_pu < 0.0 || br.x_pu < 0.0) fail(label + " has a negative resistance or reactance");
    if (br.in_service && br.r_pu == 0.0 && br.x_pu == 0.0) fail(label + " has zero impedance");
    if (br.tap <= 0.0) fail(label + " has a non-positive tap ratio");
  }
  for (size_t g = 0; g < net.generators.size(); ++g) {
    const Generator& gen = net.generators[g];
    if (gen.bus < 0 || gen.bus >= n) fail("generator " + std::to_string(g + 1) + " refers to an unknown bus");
    for (double v : {gen.pg_mw, gen.qg_mvar, gen.vg_pu}) {
      if (!IsFinite(v)) fail("generator " + std::to_string(g + 1) + " has a non-finite value");
    }
  }
  for (size_t d = 0; d < net.devices.size(); ++d) {
    const Device& dev = net.devices[d];
    const std::string label = "device " + std::to_string(d);
    if (dev.bus < 0 || dev.bus >= n) fail(label + " refers to an unknown bus");
    for (double v : {dev.p_mw, dev.p_max_mw, dev.q_mvar, dev.q_min_mvar, dev.q_max_mvar}) {
      if (!IsFinite(v)) fail(label + " has a non-finite value");
    }
    if (dev.q_min_mvar > dev.q_max_mvar) fail(label + " has q_min > q_max");
  }

  // Connectivity: every bus must reach the slack through in-service branches.
  const int slack = net.SlackBus();
  std::vector<std::vector<int>> adjacency(n);
  for (const Branch& br : net.branches) {
    if (!br.in_service) continue;
    adjacency[br.from].push_back(br.to);
    adjacency[br.to].push_back(br.from);
  }
  std::vector<char> seen(n, 0);
  std::vector<int> stack{slack};
  seen[slack] = 1;
  while (!stack.empty()) {
    const int u = stack.back();
    stack.pop_back();
    for (int v : adjacency[u]) {
      if (!seen[v]) {
        seen[v] = 1;
        stack.push_back(v);
      }
    }
  }
  std::ostringstream islanded;
  int islanded_count = 0;
  for (int i = 0; i < n; ++i) {
    if (!seen[i] && net.buses[i].type != BusType::kIsolated) {
      if (islanded_count < 5) islanded << (islanded_count ? ", " : "") << net.buses[i].number;
      ++islanded_count;
    }
  }
  if (islanded_count > 0) {
    fail(std::to_string(islanded_count) +
         " bus(es) are not connected to the slack bus (island without slack): " + islanded.str() +
         (islanded_count > 5 ? ", ..." : ""));
  }
}

Network WithScaledImpedance(const Network& network, double factor) {
  if (!(factor > 0.0) || !std::isfinite(factor)) {
    throw InputError("impedance scale factor must be positive, got " + std::to_string(factor));
  }
  Network scaled = network;
  for (Branch& br : scaled.branches) {
    br.r_pu *= factor;
    br.x_pu *= factor;
  }
  return scaled;
}

void ScaleLoads(Network& network, double factor) {
  for (Bus& b : network.buses) {
    b.pd_mw *= factor;
    b.qd_mvar *= factor;
  }
}

void CopyOperatingPoint(const Network& from, Network& to) {
  if (from.BusCount() != to.BusCount() || from.DeviceCount() != to.DeviceCount() ||
      from.generators.size() != to.generators.size()) {
    throw InputError("network '" + from.name + "' (" + Counts(from) +
                     ") cannot give its loads and set-points to '" + to.name + "' (" + Counts(to) + ")");
  }
  for (int i = 0; i < from.BusCount(); ++i) {
    to.buses[i].pd_mw = from.buses[i].pd_mw;
    to.buses[i].qd_mvar = from.buses[i].qd_mvar;
  }
  for (int d = 0; d < from.DeviceCount(); ++d) {
    to.devices[d].p_mw = from.devices[d].p_mw;
    to.devices[d].q_mvar = from.devices[d].q_mvar;
  }
  for (size_t g = 0; g < from.generators.size(); ++g) {
    to.generators[g].pg_mw = from.generators[g].pg_mw;
    to.generators[g].qg_mvar = from.generators[g].qg_mvar;
  }
}

double IberQLimit(const DeviceOptions& options) {
  double iber_q = options.iber_q_max_mvar;
  if (options.q_limit == QLimitMode::kCapability) {
    const double s2 = options.iber_s_rating_mva * options.iber_s_rating_mva;
    const double p2 = options.iber_p_max_mw * options.iber_p_max_mw;
    if (s2 < p2) {
      throw InputError("IB-ER rating " + std::to_string(options.iber_s_rating_mva) +
                       " MVA is below its active capacity " + std::to_string(options.iber_p_max_mw) + " MW");
    }
    iber_q = std::sqrt(s2 - p2);
  }
  if (iber_q < 0.0 || options.svc_q_min_mvar > options.svc_q_max_mvar) {
    throw InputError("device reactive limits are not ordered");
  }
  return iber_q;
}

void PlaceDevices(Network& network, const std::vector<int>& iber_buses, const std::vector<int>& svc_buses,
                  const DeviceOptions& options) {
  const int slack = network.SlackBus();
  auto check_bus = [&](int bus, const char* what) {
    if (bus < 0 || bus >= network.BusCount()) {
      throw InputError(std::string(what) + " bus index " + std::to_string(bus) + " is out of range [0, " +
                       std::to_string(network.BusCount() - 1) + "]");
    }
    if (bus == slack) {
      throw InputError(std::string(what) + " cannot be placed at the slack bus " + std::to_string(bus));
    }
  };
  const double iber_q = IberQLimit(options);
  // One device per bus: a second one there would be a typo (the state has
  // one entry per device, and both would act on the same bus).
  std::map<int, const char*> placed;
  const auto place = [&](int bus, const char* what) {
    check_bus(bus, what);
    const auto [at, fresh] = placed.emplace(bus, what);
    if (!fresh) {
      throw InputError("bus " + std::to_string(bus) + " is given twice (" + at->second + " and " + what +
                       "): place one device per bus");
    }
  };
  for (int bus : iber_buses) place(bus, "IB-ER");
  for (int bus : svc_buses) place(bus, "SVC");
  network.devices.clear();
  for (int bus : iber_buses) {
    Device d;
    d.kind = DeviceKind::kIber;
    d.bus = bus;
    d.p_max_mw = options.iber_p_max_mw;
    d.q_min_mvar = -iber_q;
    d.q_max_mvar = iber_q;
    network.devices.push_back(d);
  }
  for (int bus : svc_buses) {
    Device d;
    d.kind = DeviceKind::kSvc;
    d.bus = bus;
    d.q_min_mvar = options.svc_q_min_mvar;
    d.q_max_mvar = options.svc_q_max_mvar;
    network.devices.push_back(d);
  }
}

}  // namespace vvc::grid
