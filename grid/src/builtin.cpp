#include "vvc/grid/builtin.h"

#include "builtin_feeders_data.h"
#include "vvc/core/error.h"

namespace vvc::grid {
namespace {

const detail::FeederTable& Table(const std::string& name) {
  for (int i = 0; i < detail::kFeederTableCount; ++i) {
    if (name == detail::kFeederTables[i].key) return detail::kFeederTables[i];
  }
  std::string known;
  for (const auto& n : BuiltinFeederNames()) known += (known.empty() ? "" : ", ") + n;
  throw core::InputError("unknown built-in feeder '" + name + "' (known: " + known + ")");
}

}  // namespace

std::vector<std::string> BuiltinFeederNames() {
  std::vector<std::string> names;
  for (int i = 0; i < detail::kFeederTableCount; ++i) names.push_back(detail::kFeederTables[i].key);
  return names;
}

DevicePlacement PaperPlacement(const std::string& name) {
  Table(name);  // validates the name
  if (name == "ieee33") return {{17, 21, 24}, {32}};
  if (name == "ieee69") return {{5, 22, 44, 63}, {13}};
  return {{33, 50, 53, 68, 74, 97, 107, 111}, {44, 104}};
}

Network BuiltinNetwork(const std::string& name) {
  const detail::FeederTable& t = Table(name);
  Network net;
  net.name = name;
  net.base_mva = t.base_mva;
  for (int i = 0; i < t.bus_count; ++i) {
    const detail::BusRow& r = t.buses[i];
    Bus b;
    b.number = r.number;
    b.type = static_cast<BusType>(r.type);
    b.pd_mw = r.pd_mw;
    b.qd_mvar = r.qd_mvar;
    b.gs_mw = r.gs_mw;
    b.bs_mvar = r.bs_mvar;
    b.vm_pu = r.vm_pu;
    b.va_deg = r.va_deg;
    b.base_kv = r.base_kv;
    b.vmax_pu = r.vmax_pu;
    b.vmin_pu = r.vmin_pu;
    net.buses.push_back(b);
  }
  for (int i = 0; i < t.gen_count; ++i) {
    const detail::GenRow& r = t.gens[i];
    Generator g;
    g.bus = net.BusIndex(r.bus);
    g.pg_mw = r.pg_mw;
    g.qg_mvar = r.qg_mvar;
    g.vg_pu = r.vg_pu;
    g.in_service = r.status > 0;
    if (g.in_service && net.buses[g.bus].type != BusType::kPQ) net.buses[g.bus].vm_pu = g.vg_pu;
    net.generators.push_back(g);
  }
  for (int i = 0; i < t.branch_count; ++i) {
    const detail::BranchRow& r = t.branches[i];
    Branch br;
    br.from = net.BusIndex(r.from);
    br.to = net.BusIndex(r.to);
    br.r_pu = r.r_pu;
    br.x_pu = r.x_pu;
    br.b_pu = r.b_pu;
    br.tap = r.ratio == 0.0 ? 1.0 : r.ratio;
    br.shift_deg = r.angle_deg;
    br.in_service = r.status > 0;
    net.branches.push_back(br);
  }
  ValidateNetwork(net, "built-in feeder " + name);
  return net;
}

Network BuiltinFeeder(const std::string& name, const DeviceOptions& options) {
  Network net = BuiltinNetwork(name);
  const DevicePlacement placement = PaperPlacement(name);
  PlaceDevices(net, placement.iber_buses, placement.svc_buses, options);
  return net;
}

}  // namespace vvc::grid
