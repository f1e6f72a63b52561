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

namespace {

void WriteMatrix(core::RecordWriter& w, const Eigen::MatrixXcd& m) {
  w.I64(m.rows());
  w.I64(m.cols());
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      w.F64(m(i, j).real());
      w.F64(m(i, j).imag());
    }
  }
}

Eigen::MatrixXcd ReadMatrix(core::RecordReader& r) {
  const int rows = ReadInt(r, "matrix rows"), cols = ReadInt(r, "matrix columns");
  if (rows < 0 || cols < 0 || rows > 64 || cols > 64)
    r.Fail("a matrix of " + std::to_string(rows) + " x " + std::to_string(cols));
  Eigen::MatrixXcd m(rows, cols);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      const double re = r.F64();
      m(i, j) = grid::Complex(re, r.F64());
    }
  }
  return m;
}

void WriteTerminal(core::RecordWriter& w, const grid::Terminal& t) {
  WriteInt(w, t.bus);
  w.Vector(t.conductors);
}

grid::Terminal ReadTerminal(core::RecordReader& r, int buses) {
  grid::Terminal t;
  t.bus = ReadInt(r, "terminal bus");
  if (t.bus < 0 || t.bus >= buses) r.Fail("a terminal's bus " + std::to_string(t.bus) + " out of range");
  t.conductors = r.Vector<int>();
  return t;
}

void WriteStrings(core::RecordWriter& w, const std::vector<std::string>& v) {
  w.U64(v.size());
  for (const std::string& s : v) w.Bytes(s);
}

std::vector<std::string> ReadStrings(core::RecordReader& r, const char* what) {
  std::vector<std::string> v(ReadCount(r, 8, what));
  for (std::string& s : v) s = r.Bytes();
  return v;
}

}  // namespace

void WriteThreePhaseFeeder(core::RecordWriter& w, const grid::ThreePhaseFeeder& f) {
  const grid::MultiphaseNetwork& n = f.network;
  w.Bytes(n.name);
  w.F64(n.frequency_hz);
  WriteStrings(w, n.bus_names);
  w.Vector(n.bus_kv_base);
  WriteTerminal(w, n.source.terminal);
  for (double v : {n.source.kv_ll, n.source.pu, n.source.angle_deg}) w.F64(v);
  WriteMatrix(w, n.source.z_ohm);
  w.U64(n.lines.size());
  for (const grid::MpLine& l : n.lines) {
    w.Bytes(l.name);
    WriteTerminal(w, l.from);
    WriteTerminal(w, l.to);
    WriteMatrix(w, l.z_ohm);
    WriteMatrix(w, l.y_shunt);
    w.Bool(l.in_service);
  }
  w.U64(n.transformers.size());
  for (const grid::MpTransformer& t : n.transformers) {
    w.Bytes(t.name);
    WriteInt(w, t.phases);
    w.F64(t.xhl_percent);
    w.F64(t.ppm_antifloat);
    for (const grid::MpWinding& wd : t.windings) {
      WriteTerminal(w, wd.terminal);
      w.Bool(wd.delta);
      for (double v : {wd.kv, wd.kva, wd.r_percent, wd.tap}) w.F64(v);
    }
  }
  w.U64(n.loads.size());
  for (const grid::MpLoad& l : n.loads) {
    w.Bytes(l.name);
    WriteTerminal(w, l.terminal);
    WriteInt(w, l.phases);
    w.Bool(l.delta);
    WriteInt(w, static_cast<int>(l.model));
    for (double v : {l.kw, l.kvar, l.kv, l.vmin_pu, l.vmax_pu, l.cvr_watts, l.cvr_vars}) w.F64(v);
    w.Bool(l.is_device);
  }
  w.U64(n.capacitors.size());
  for (const grid::MpCapacitor& c : n.capacitors) {
    w.Bytes(c.name);
    WriteTerminal(w, c.terminal);
    WriteInt(w, c.phases);
    w.Bool(c.delta);
    w.F64(c.kvar);
    w.F64(c.kv);
    w.Bool(c.in_service);
  }
  w.U64(n.regulators.size());
  for (const grid::MpRegulator& g : n.regulators) {
    w.Bytes(g.name);
    WriteInt(w, g.transformer);
    WriteInt(w, g.winding);
    for (double v : {g.vreg, g.band, g.ptratio, g.ctprim, g.r, g.x, g.tap_step}) w.F64(v);
    WriteInt(w, g.max_tap_change);
    w.F64(g.min_tap);
    w.F64(g.max_tap);
  }
  const grid::MultiphasePowerFlowOptions& o = f.power_flow;
  w.F64(o.tolerance_amps);
  WriteInt(w, o.max_iterations);
  w.F64(o.base_mva);
  w.Bool(o.warm_start);
  w.Bool(o.regulate);
  WriteInt(w, o.max_control_iterations);
  WriteInt(w, f.first_device_load);
  w.Vector(f.position_node);
  WriteStrings(w, f.position_names);
  w.Vector(f.taps);
}

std::shared_ptr<const grid::ThreePhaseFeeder> ReadThreePhaseFeeder(core::RecordReader& r) {
  auto f = std::make_shared<grid::ThreePhaseFeeder>();
  grid::MultiphaseNetwork& n = f->network;
  n.name = r.Bytes();
  n.frequency_hz = r.F64();
  n.bus_names = ReadStrings(r, "three-phase bus");
  n.bus_kv_base = r.Vector<double>();
  const int buses = static_cast<int>(n.bus_names.size());
  if (n.bus_kv_base.size() != n.bus_names.size()) r.Fail("bus bases do not match the bus names");
  n.source.terminal = ReadTerminal(r, buses);
  for (double* v : {&n.source.kv_ll, &n.source.pu, &n.source.angle_deg}) *v = r.F64();
  const Eigen::MatrixXcd zs = ReadMatrix(r);
  if (zs.rows() != 3 || zs.cols() != 3) r.Fail("the source impedance is not 3 x 3");
  n.source.z_ohm = zs;
  n.lines.resize(ReadCount(r, 8, "three-phase line"));
  for (grid::MpLine& l : n.lines) {
    l.name = r.Bytes();
    l.from = ReadTerminal(r, buses);
    l.to = ReadTerminal(r, buses);
    l.z_ohm = ReadMatrix(r);
    l.y_shunt = ReadMatrix(r);
    l.in_service = r.Bool();
  }
  n.transformers.resize(ReadCount(r, 8, "transformer"));
  for (grid::MpTransformer& t : n.transformers) {
    t.name = r.Bytes();
    t.phases = ReadInt(r, "transformer phases");
    t.xhl_percent = r.F64();
    t.ppm_antifloat = r.F64();
    for (grid::MpWinding& wd : t.windings) {
      wd.terminal = ReadTerminal(r, buses);
      wd.delta = r.Bool();
      for (double* v : {&wd.kv, &wd.kva, &wd.r_percent, &wd.tap}) *v = r.F64();
    }
  }
  n.loads.resize(ReadCount(r, 8, "three-phase load"));
  for (grid::MpLoad& l : n.loads) {
    l.name = r.Bytes();
    l.terminal = ReadTerminal(r, buses);
    l.phases = ReadInt(r, "load phases");
    l.delta = r.Bool();
    const int model = ReadInt(r, "load model");
    if (model != 1 && model != 2 && model != 4 && model != 5) r.Fail("load model " + std::to_string(model));
    l.model = static_cast<grid::MpLoadModel>(model);
    for (double* v : {&l.kw, &l.kvar, &l.kv, &l.vmin_pu, &l.vmax_pu, &l.cvr_watts, &l.cvr_vars}) *v = r.F64();
    l.is_device = r.Bool();
  }
  n.capacitors.resize(ReadCount(r, 8, "capacitor"));
  for (grid::MpCapacitor& c : n.capacitors) {
    c.name = r.Bytes();
    c.terminal = ReadTerminal(r, buses);
    c.phases = ReadInt(r, "capacitor phases");
    c.delta = r.Bool();
    c.kvar = r.F64();
    c.kv = r.F64();
    c.in_service = r.Bool();
  }
  n.regulators.resize(ReadCount(r, 8, "regulator"));
  for (grid::MpRegulator& g : n.regulators) {
    g.name = r.Bytes();
    g.transformer = ReadInt(r, "regulator transformer");
    if (g.transformer < 0 || g.transformer >= static_cast<int>(n.transformers.size()))
      r.Fail("a regulator's transformer out of range");
    g.winding = ReadInt(r, "regulator winding");
    if (g.winding < 0 || g.winding > 1) r.Fail("a regulator's winding out of range");
    for (double* v : {&g.vreg, &g.band, &g.ptratio, &g.ctprim, &g.r, &g.x, &g.tap_step}) *v = r.F64();
    g.max_tap_change = ReadInt(r, "regulator max_tap_change");
    g.min_tap = r.F64();
    g.max_tap = r.F64();
  }
  grid::MultiphasePowerFlowOptions& o = f->power_flow;
  o.tolerance_amps = r.F64();
  o.max_iterations = ReadInt(r, "power flow max_iterations");
  o.base_mva = r.F64();
  o.warm_start = r.Bool();
  o.regulate = r.Bool();
  o.max_control_iterations = ReadInt(r, "power flow max_control_iterations");
  f->first_device_load = ReadInt(r, "first device load");
  if (f->first_device_load < 0 || f->first_device_load > static_cast<int>(n.loads.size()))
    r.Fail("the first device load out of range");
  f->position_node = r.Vector<int>();
  f->position_names = ReadStrings(r, "position name");
  if (f->position_names.size() != f->position_node.size())
    r.Fail("position names do not match the positions");
  f->taps = r.Vector<double>();
  return f;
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
