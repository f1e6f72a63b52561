#include "vvc/opf/records.h"

#include <cstdint>
#include <limits>
#include <string>

namespace vvc::opf {
namespace {

void WriteInt(core::RecordWriter& w, int v) { w.I64(v); }

int ReadInt(core::RecordReader& r, const char* field) {
  const std::int64_t v = r.I64();
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
    r.Fail(std::string(field) + " " + std::to_string(v) + " does not fit an int");
  }
  return static_cast<int>(v);
}

// A u64 element count, checked against the bytes left (each element takes at
// least `min_bytes`), so a corrupt count cannot ask for a huge allocation.
std::size_t ReadCount(core::RecordReader& r, std::size_t min_bytes, const char* what) {
  const std::uint64_t n = r.U64();
  if (n > r.remaining() / min_bytes) r.Fail(std::string(what) + " count " + std::to_string(n) + " too large");
  return static_cast<std::size_t>(n);
}

// Fixed byte sizes of the elements below (for ReadCount).
constexpr std::size_t kBusBytes = 8 + 8 + 9 * 8;
constexpr std::size_t kBranchBytes = 8 + 8 + 5 * 8 + 1;
constexpr std::size_t kGeneratorBytes = 8 + 3 * 8 + 1;
constexpr std::size_t kDeviceBytes = 8 + 8 + 5 * 8;

}  // namespace

void WriteNetwork(core::RecordWriter& w, const grid::Network& net) {
  w.F64(net.base_mva);
  w.U64(net.buses.size());
  for (const grid::Bus& b : net.buses) {
    WriteInt(w, b.number);
    WriteInt(w, static_cast<int>(b.type));
    for (double v :
         {b.pd_mw, b.qd_mvar, b.gs_mw, b.bs_mvar, b.vm_pu, b.va_deg, b.base_kv, b.vmax_pu, b.vmin_pu}) {
      w.F64(v);
    }
  }
  w.U64(net.branches.size());
  for (const grid::Branch& br : net.branches) {
    WriteInt(w, br.from);
    WriteInt(w, br.to);
    for (double v : {br.r_pu, br.x_pu, br.b_pu, br.tap, br.shift_deg}) w.F64(v);
    w.Bool(br.in_service);
  }
  w.U64(net.generators.size());
  for (const grid::Generator& g : net.generators) {
    WriteInt(w, g.bus);
    for (double v : {g.pg_mw, g.qg_mvar, g.vg_pu}) w.F64(v);
    w.Bool(g.in_service);
  }
  w.U64(net.devices.size());
  for (const grid::Device& d : net.devices) {
    WriteInt(w, static_cast<int>(d.kind));
    WriteInt(w, d.bus);
    for (double v : {d.p_mw, d.p_max_mw, d.q_mvar, d.q_min_mvar, d.q_max_mvar}) w.F64(v);
  }
}

grid::Network ReadNetwork(core::RecordReader& r) {
  grid::Network net;
  net.base_mva = r.F64();
  net.buses.resize(ReadCount(r, kBusBytes, "bus"));
  for (grid::Bus& b : net.buses) {
    b.number = ReadInt(r, "bus number");
    const int type = ReadInt(r, "bus type");
    if (type < static_cast<int>(grid::BusType::kPQ) || type > static_cast<int>(grid::BusType::kIsolated)) {
      r.Fail("bus type " + std::to_string(type));
    }
    b.type = static_cast<grid::BusType>(type);
    for (double* v : {&b.pd_mw, &b.qd_mvar, &b.gs_mw, &b.bs_mvar, &b.vm_pu, &b.va_deg, &b.base_kv, &b.vmax_pu,
                      &b.vmin_pu}) {
      *v = r.F64();
    }
  }
  net.branches.resize(ReadCount(r, kBranchBytes, "branch"));
  for (grid::Branch& br : net.branches) {
    br.from = ReadInt(r, "branch from");
    br.to = ReadInt(r, "branch to");
    for (double* v : {&br.r_pu, &br.x_pu, &br.b_pu, &br.tap, &br.shift_deg}) *v = r.F64();
    br.in_service = r.Bool();
  }
  net.generators.resize(ReadCount(r, kGeneratorBytes, "generator"));
  for (grid::Generator& g : net.generators) {
    g.bus = ReadInt(r, "generator bus");
    for (double* v : {&g.pg_mw, &g.qg_mvar, &g.vg_pu}) *v = r.F64();
    g.in_service = r.Bool();
  }
  net.devices.resize(ReadCount(r, kDeviceBytes, "device"));
  for (grid::Device& d : net.devices) {
    const int kind = ReadInt(r, "device kind");
    if (kind != static_cast<int>(grid::DeviceKind::kIber) &&
        kind != static_cast<int>(grid::DeviceKind::kSvc)) {
      r.Fail("device kind " + std::to_string(kind));
    }
    d.kind = static_cast<grid::DeviceKind>(kind);
    d.bus = ReadInt(r, "device bus");
    for (double* v : {&d.p_mw, &d.p_max_mw, &d.q_mvar, &d.q_min_mvar, &d.q_max_mvar}) *v = r.F64();
  }
  return net;
}

void WriteScenario(core::RecordWriter& w, const grid::Scenario& s) {
  WriteInt(w, s.num_steps);
  WriteInt(w, s.num_buses);
  WriteInt(w, s.num_ibers);
  w.Vector(s.load_multiplier);
  w.Vector(s.iber_p_mw);
}

grid::Scenario ReadScenario(core::RecordReader& r) {
  grid::Scenario s;
  s.num_steps = ReadInt(r, "scenario steps");
  s.num_buses = ReadInt(r, "scenario buses");
  s.num_ibers = ReadInt(r, "scenario IB-ERs");
  if (s.num_steps < 0 || s.num_buses < 0 || s.num_ibers < 0) r.Fail("negative scenario dimensions");
  s.load_multiplier = r.Vector<double>();
  s.iber_p_mw = r.Vector<double>();
  if (s.load_multiplier.size() != static_cast<std::size_t>(s.num_steps) * s.num_buses ||
      s.iber_p_mw.size() != static_cast<std::size_t>(s.num_steps) * s.num_ibers) {
    r.Fail("scenario arrays do not have num_steps x columns entries");
  }
  return s;
}

void WriteScenarioTopology(core::RecordWriter& w, const grid::Scenario& s) {
  WriteInt(w, s.num_branches);
  w.Vector(s.branch_status);
  w.Vector(s.step_topology);
}

void ReadScenarioTopology(core::RecordReader& r, grid::Scenario& s) {
  s.num_branches = ReadInt(r, "scenario branches");
  s.branch_status = r.Vector<std::uint8_t>();
  s.step_topology = r.Vector<int>();
  if (s.num_branches < 0 || (s.num_branches == 0 && !s.branch_status.empty()) ||
      (s.num_branches > 0 && s.branch_status.size() % static_cast<std::size_t>(s.num_branches) != 0) ||
      (!s.step_topology.empty() && s.step_topology.size() != static_cast<std::size_t>(s.num_steps))) {
    r.Fail("scenario topology arrays do not match its branches and steps");
  }
  const int topologies = s.NumTopologies();
  for (const int k : s.step_topology) {
    if (k < 0 || k >= topologies) r.Fail("a step's topology " + std::to_string(k) + " out of range");
  }
}

void WriteOpfOptions(core::RecordWriter& w, const OpfOptions& o) {
  WriteInt(w, static_cast<int>(o.mode));
  for (double v : {o.cv, o.vmin_pu, o.vmax_pu, o.tolerance}) w.F64(v);
  WriteInt(w, o.max_iterations);
  w.Bool(o.warm_start);
}

OpfOptions ReadOpfOptions(core::RecordReader& r) {
  OpfOptions o;
  const int mode = ReadInt(r, "voltage mode");
  if (mode != static_cast<int>(VoltageMode::kHard) && mode != static_cast<int>(VoltageMode::kSoft)) {
    r.Fail("voltage mode " + std::to_string(mode));
  }
  o.mode = static_cast<VoltageMode>(mode);
  for (double* v : {&o.cv, &o.vmin_pu, &o.vmax_pu, &o.tolerance}) *v = r.F64();
  o.max_iterations = ReadInt(r, "max_iterations");
  o.warm_start = r.Bool();
  o.print_level = 0;
  return o;
}

}  // namespace vvc::opf
