// The multiphase power flow (grid/multiphase.h).
//
// Unknowns: every node's complex voltage in per unit of its base,
// x_i = V_i / Vb_i, as real and imaginary parts. Equations: every node's
// current balance in per unit of its base current Ib_i = S_base / Vb_i,
//   F_i = (sum_j Y_ij V_j + c_i + sum over load connections at i of +-I_load) / Ib_i = 0,
// with c_i the source's fixed internal voltages seen through its impedance.
// The linear part's Jacobian is constant; each load connection adds a 4x4
// real block (its two nodes). Newton starts from the no-load solution of
// the linear part (which carries every transformer's phase shift), so no
// guess of the angles is needed.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>

#include "vvc/core/error.h"
#include "vvc/grid/multiphase.h"
#include "vvc/grid/sparse_lu.h"

namespace vvc::grid {
namespace {

using core::InputError;
constexpr double kSqrt3 = 1.7320508075688772;
constexpr double kPi = 3.14159265358979323846;

// A two-node connection of a load, a device or a capacitor: node a to node
// b (-1: ground).
struct Connection {
  int a = -1, b = -1;
  double p0 = 0.0, q0 = 0.0;  // W, var at u0 (the load's multiplier applied)
  double p_nominal = 0.0, q_nominal = 0.0;
  double u0 = 1.0;  // volts
  double alpha = 0.0, beta = 0.0;
  double u_low = 0.0, u_high = HUGE_VAL;  // constant impedance outside (volts)
  int load = -1;                          // index into the network's loads
};

// P (or Q) of a connection at |u| = r and its derivative in r.
void Power(double s0, double exponent, const Connection& c, double r, double* s, double* ds) {
  double edge = 0.0;
  if (r < c.u_low) edge = c.u_low;
  if (r > c.u_high) edge = c.u_high;
  if (edge > 0.0) {  // constant impedance matched at the limit
    const double at_edge = s0 * std::pow(edge / c.u0, exponent);
    *s = at_edge * (r / edge) * (r / edge);
    *ds = 2.0 * *s / r;
    return;
  }
  *s = exponent == 0.0 ? s0 : s0 * std::pow(r / c.u0, exponent);
  *ds = exponent == 0.0 ? 0.0 : exponent * *s / r;
}

// The current a connection draws (from a to b) at u = V_a - V_b, and its
// derivatives d(Re I, Im I) / d(Re u, Im u).
struct LoadCurrent {
  Complex i;
  double dre_dx, dre_dy, dim_dx, dim_dy;
};

LoadCurrent CurrentOf(const Connection& c, Complex u) {
  const double x = u.real(), y = u.imag();
  const double r2 = x * x + y * y, r = std::sqrt(r2);
  double p, dp, q, dq;
  Power(c.p0, c.alpha, c, r, &p, &dp);
  Power(c.q0, c.beta, c, r, &q, &dq);
  const double dpx = dp * x / r, dpy = dp * y / r, dqx = dq * x / r, dqy = dq * y / r;
  const double nre = p * x + q * y, nim = p * y - q * x;
  const double r4 = r2 * r2;
  LoadCurrent out;
  out.i = Complex(nre / r2, nim / r2);
  out.dre_dx = ((dpx * x + p + dqx * y) * r2 - nre * 2.0 * x) / r4;
  out.dre_dy = ((dpy * x + dqy * y + q) * r2 - nre * 2.0 * y) / r4;
  out.dim_dx = ((dpx * y - dqx * x - q) * r2 - nim * 2.0 * x) / r4;
  out.dim_dy = ((dpy * y + p - dqy * x) * r2 - nim * 2.0 * y) / r4;
  return out;
}

std::string TerminalText(const MultiphaseNetwork& net, const Terminal& t) {
  std::string s = t.bus >= 0 && t.bus < net.BusCount() ? net.bus_names[t.bus] : "?";
  for (const int c : t.conductors) s += "." + std::to_string(c);
  return s;
}

}  // namespace

int MultiphaseNetwork::FindBus(const std::string& bus) const {
  for (int i = 0; i < BusCount(); ++i) {
    if (bus_names[i] == bus) return i;
  }
  return -1;
}

void MultiphasePowerFlowOptions::Validate() const {
  if (!(tolerance_amps > 0.0 && tolerance_amps < 1.0))
    throw InputError("multiphase power flow: tolerance must be in (0, 1), got " +
                     std::to_string(tolerance_amps));
  if (max_iterations < 1 || max_iterations > 1000)
    throw InputError("multiphase power flow: max_iterations must be in [1, 1000]");
  if (!(base_mva > 0.0) || !std::isfinite(base_mva))
    throw InputError("multiphase power flow: base_mva must be > 0");
  if (max_control_iterations < 1 || max_control_iterations > 1000)
    throw InputError("multiphase power flow: max_control_iterations must be in [1, 1000]");
}

void AssignVoltageBases(MultiphaseNetwork& net, const std::vector<double>& voltage_bases) {
  const int n = net.BusCount();
  std::vector<double> kv(n, 0.0);
  // Edges: (bus, bus, ratio of the second's kV to the first's).
  struct Edge {
    int a, b;
    double ratio;
  };
  std::vector<Edge> edges;
  for (const MpLine& l : net.lines) edges.push_back({l.from.bus, l.to.bus, 1.0});
  const auto line_to_line = [](const MpTransformer& t, const MpWinding& w) {
    return t.phases == 1 && !w.delta ? w.kv * kSqrt3 : w.kv;
  };
  for (const MpTransformer& t : net.transformers) {
    edges.push_back({t.windings[0].terminal.bus, t.windings[1].terminal.bus,
                     line_to_line(t, t.windings[1]) / line_to_line(t, t.windings[0])});
  }
  std::vector<std::vector<std::pair<int, double>>> adjacent(n);
  for (const Edge& e : edges) {
    adjacent[e.a].push_back({e.b, e.ratio});
    adjacent[e.b].push_back({e.a, 1.0 / e.ratio});
  }
  std::vector<int> stack{net.source.terminal.bus};
  kv[net.source.terminal.bus] = net.source.kv_ll;
  while (!stack.empty()) {
    const int u = stack.back();
    stack.pop_back();
    for (const auto& [v, ratio] : adjacent[u]) {
      if (kv[v] > 0.0) continue;
      kv[v] = kv[u] * ratio;
      stack.push_back(v);
    }
  }
  // Buses some element connects to (a name no element uses needs no base).
  std::vector<char> used(n, 0);
  used[net.source.terminal.bus] = 1;
  for (const MpLine& l : net.lines) used[l.from.bus] = used[l.to.bus] = 1;
  for (const MpTransformer& t : net.transformers)
    used[t.windings[0].terminal.bus] = used[t.windings[1].terminal.bus] = 1;
  for (const MpLoad& l : net.loads) used[l.terminal.bus] = 1;
  for (const MpCapacitor& c : net.capacitors) used[c.terminal.bus] = 1;
  for (int i = 0; i < n; ++i) {
    if (!used[i]) continue;
    if (kv[i] <= 0.0) {
      throw InputError("network '" + net.name + "': bus " + net.bus_names[i] +
                       " is not connected to the source through lines and transformers");
    }
    if (voltage_bases.empty()) continue;
    double best = voltage_bases[0];
    for (const double b : voltage_bases) {
      if (std::fabs(std::log(b / kv[i])) < std::fabs(std::log(best / kv[i]))) best = b;
    }
    kv[i] = best;
  }
  net.bus_kv_base = kv;
}

struct MultiphasePowerFlow::Impl {
  MultiphaseNetwork net;
  MultiphasePowerFlowOptions options;
  int n = 0;                                 // nodes
  std::vector<std::pair<int, int>> node_of;  // (bus, conductor)
  std::map<std::pair<int, int>, int> index;  // (bus, conductor) -> node
  Eigen::VectorXd vb;                        // base volts per node (line-to-neutral)
  double sb = 1e6;                           // VA
  // The linear part, in per unit: F_lin = Yp x + cp.
  std::map<std::pair<int, int>, Complex> y;          // (row node, column node) -> per unit
  std::map<std::pair<int, int>, Complex> y_network;  // y without the source's admittance
  Eigen::VectorXcd fixed;                            // per unit: the source's term
  Eigen::VectorXcd source_volts;                     // the source's internal voltages
  Eigen::Matrix3cd source_y;                         // its admittance
  std::vector<int> source_nodes;                     // its terminal's nodes
  std::vector<Connection> connections;
  std::vector<MultiphasePowerFlow::ConnectionInfo> connection_info;
  // The regulators' transformer windings' taps are in `net`; the Y part of
  // each transformer is rebuilt when a tap moves.
  // Sparse pattern (CSC over 2n unknowns) and the position of each block.
  std::vector<int> col_ptr, row_idx;
  std::map<std::pair<int, int>, int> block_pos;  // (row node, col node) -> first of 4 value slots
  std::vector<int> slot;                         // value index of each (block, k) k = 0..3
  std::vector<double> values;
  // The linear part in compressed rows (per unit), its Jacobian values, and
  // each connection's Jacobian positions (-1: a ground end), so that an
  // iteration is one pass over each with no lookup.
  std::vector<int> y_row_ptr, y_col;
  std::vector<Complex> y_val;
  std::vector<double> linear_values;
  std::vector<std::array<int, 4>> connection_blocks;  // (a,a), (a,b), (b,a), (b,b): first slot, or -1
  Eigen::VectorXd row_scale;                          // 1 + sum_j |Y_ij| |x_j| of the last evaluation
  std::unique_ptr<SparseLu> jacobian_lu;
  Eigen::VectorXcd x;  // the last solution (per unit)
  // Newton's scratch, sized once: no allocation per solve after the first.
  Eigen::VectorXcd mismatch_, iterate_;
  std::vector<double> rhs_;
  bool have_solution = false;
  MultiphaseResult result;

  Impl(const MultiphaseNetwork& network, const MultiphasePowerFlowOptions& o) : net(network), options(o) {
    options.Validate();
    sb = options.base_mva * 1e6;
    if (net.bus_kv_base.size() != static_cast<size_t>(net.BusCount())) AssignVoltageBases(net, {});
    IndexNodes();
    BuildLinear();
    BuildConnections();
    BuildPattern();
  }

  int NodeOf(int bus, int conductor, const std::string& element) {
    if (bus < 0 || bus >= net.BusCount()) throw InputError(element + ": a bus index out of range");
    if (conductor == 0) return -1;
    if (conductor < 0) throw InputError(element + ": conductor " + std::to_string(conductor));
    const auto key = std::make_pair(bus, conductor);
    const auto it = index.find(key);
    if (it != index.end()) return it->second;
    const int k = static_cast<int>(node_of.size());
    index[key] = k;
    node_of.push_back(key);
    return k;
  }

  void IndexNodes() {
    const auto add = [&](const Terminal& t, const std::string& element) {
      for (const int k : t.conductors) NodeOf(t.bus, k, element);
    };
    add(net.source.terminal, "the source");
    for (const MpLine& l : net.lines) {
      if (!l.in_service) continue;
      add(l.from, "line " + l.name);
      add(l.to, "line " + l.name);
    }
    for (const MpTransformer& t : net.transformers) {
      for (const MpWinding& w : t.windings) add(w.terminal, "transformer " + t.name);
    }
    for (const MpLoad& l : net.loads) add(l.terminal, "load " + l.name);
    for (const MpCapacitor& cap : net.capacitors) add(cap.terminal, "capacitor " + cap.name);
    n = static_cast<int>(node_of.size());
    vb.resize(n);
    for (int k = 0; k < n; ++k) vb[k] = net.bus_kv_base[node_of[k].first] * 1e3 / kSqrt3;
  }

  std::vector<int> Nodes(const Terminal& t, const std::string& element) {
    std::vector<int> out;
    for (const int cond : t.conductors) out.push_back(NodeOf(t.bus, cond, element));
    return out;
  }

  // Adds a primitive admittance (siemens) over nodes (-1: ground).
  void AddPrimitive(const std::vector<int>& nodes, const Eigen::MatrixXcd& yprim) {
    for (size_t i = 0; i < nodes.size(); ++i) {
      if (nodes[i] < 0) continue;
      for (size_t j = 0; j < nodes.size(); ++j) {
        if (nodes[j] < 0) continue;
        const Complex v = yprim(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
        if (v == Complex(0.0, 0.0)) continue;
        y[{nodes[i], nodes[j]}] += v * vb[nodes[j]] * vb[nodes[i]] / sb;
      }
    }
  }

  void AddLine(const MpLine& l) {
    const Eigen::Index k = static_cast<Eigen::Index>(l.from.conductors.size());
    if (l.to.conductors.size() != l.from.conductors.size() || l.z_ohm.rows() != k || l.z_ohm.cols() != k ||
        l.y_shunt.rows() != k || l.y_shunt.cols() != k) {
      throw InputError("line " + l.name + ": " + std::to_string(k) + " conductors at " +
                       TerminalText(net, l.from) + ", " + std::to_string(l.to.conductors.size()) + " at " +
                       TerminalText(net, l.to) + ", impedance matrices of " + std::to_string(l.z_ohm.rows()));
    }
    if (!l.z_ohm.allFinite() || !l.y_shunt.allFinite())
      throw InputError("line " + l.name + ": a non-finite impedance");
    Eigen::FullPivLU<Eigen::MatrixXcd> z_lu(l.z_ohm);
    if (!z_lu.isInvertible()) throw InputError("line " + l.name + ": its impedance matrix is singular");
    const Eigen::MatrixXcd ys = z_lu.inverse();
    Eigen::MatrixXcd prim(2 * k, 2 * k);
    prim.topLeftCorner(k, k) = ys + l.y_shunt / 2.0;
    prim.topRightCorner(k, k) = -ys;
    prim.bottomLeftCorner(k, k) = -ys;
    prim.bottomRightCorner(k, k) = ys + l.y_shunt / 2.0;
    std::vector<int> nodes = Nodes(l.from, "line " + l.name);
    const std::vector<int> to = Nodes(l.to, "line " + l.name);
    nodes.insert(nodes.end(), to.begin(), to.end());
    AddPrimitive(nodes, prim);
  }

  // The phase a delta winding of phase p ends on: p + 1 or p - 1. OpenDSS's
  // ANSI default: the low-voltage side lags the high-voltage side by 30
  // degrees, so a high-voltage delta runs p -> p - 1, a low-voltage delta
  // p -> p + 1 (and p + 1 when both windings are alike).
  static int DeltaDirection(const MpTransformer& t) {
    const MpWinding &w1 = t.windings[0], &w2 = t.windings[1];
    if (w1.delta == w2.delta) return 1;
    const MpWinding& high = w1.kv >= w2.kv ? w1 : w2;
    return high.delta ? -1 : 1;
  }

  // One winding's (plus, minus) nodes for phase p.
  std::pair<int, int> WindingNodes(const MpTransformer& t, const MpWinding& w, int p) {
    const std::string element = "transformer " + t.name;
    const std::vector<int>& cs = w.terminal.conductors;
    const int phases = t.phases;
    if (w.delta) {
      if (phases == 1) {
        if (cs.size() != 2) throw InputError(element + ": a single-phase delta winding needs two conductors");
        return {NodeOf(w.terminal.bus, cs[0], element), NodeOf(w.terminal.bus, cs[1], element)};
      }
      if (static_cast<int>(cs.size()) < phases)
        throw InputError(element + ": a delta winding on " + TerminalText(net, w.terminal) + " needs " +
                         std::to_string(phases) + " conductors");
      const int next = (p + DeltaDirection(t) + phases) % phases;
      return {NodeOf(w.terminal.bus, cs[p], element), NodeOf(w.terminal.bus, cs[next], element)};
    }
    if (static_cast<int>(cs.size()) < phases)
      throw InputError(element + ": a wye winding on " + TerminalText(net, w.terminal) + " needs " +
                       std::to_string(phases) + " conductors");
    const int neutral = static_cast<int>(cs.size()) > phases ? cs[phases] : 0;
    return {NodeOf(w.terminal.bus, cs[p], element), NodeOf(w.terminal.bus, neutral, element)};
  }

  // A winding's rated volts: line-to-neutral for a three-phase wye, the
  // winding's own otherwise; untapped.
  static double WindingVolts(const MpTransformer& t, const MpWinding& w) {
    return (t.phases > 1 && !w.delta ? w.kv / kSqrt3 : w.kv) * 1e3;
  }

  // One single-phase unit of a transformer: its series admittance referred
  // to winding 1 and its turns ratio, both on the tapped voltages:
  // [i1; i2] = y1 [1, -n; -n, n^2] [v1; v2], winding currents into each "+"
  // terminal.
  struct Unit {
    Complex y1;
    double ratio = 1.0;
    double va_base = 1.0;  // the unit's VA (winding 1's rating per phase)
  };
  static Unit UnitOf(const MpTransformer& t) {
    const MpWinding &w1 = t.windings[0], &w2 = t.windings[1];
    const double v1 = WindingVolts(t, w1) * w1.tap, v2 = WindingVolts(t, w2) * w2.tap;
    Unit u;
    u.va_base = w1.kva * 1e3 / t.phases;
    if (!(v1 > 0.0 && v2 > 0.0 && u.va_base > 0.0) || !std::isfinite(v1 * v2 * u.va_base))
      throw InputError("transformer " + t.name + ": kV and kVA must be > 0");
    const Complex z_pu((w1.r_percent + w2.r_percent) / 100.0, t.xhl_percent / 100.0);
    if (std::abs(z_pu) == 0.0) throw InputError("transformer " + t.name + ": zero impedance");
    u.y1 = 1.0 / (z_pu * v1 * v1 / u.va_base);
    u.ratio = v1 / v2;
    return u;
  }

  void AddTransformer(const MpTransformer& t) {
    const MpWinding &w1 = t.windings[0], &w2 = t.windings[1];
    const Unit u = UnitOf(t);
    const Complex y1 = u.y1;
    const double ratio = u.ratio, s_unit = u.va_base;
    Eigen::Matrix2cd unit;
    unit << y1, -ratio * y1, -ratio * y1, ratio * ratio * y1;
    for (int p = 0; p < t.phases; ++p) {
      const auto [a1, b1] = WindingNodes(t, w1, p);
      const auto [a2, b2] = WindingNodes(t, w2, p);
      // Node voltages -> winding voltages: v_w = V_plus - V_minus.
      Eigen::Matrix<Complex, 2, 4> incidence;
      incidence << 1, -1, 0, 0, 0, 0, 1, -1;
      Eigen::Matrix4cd prim = incidence.transpose() * unit * incidence;
      // The anti-float reactance at each winding terminal (OpenDSS's Y_PPM).
      for (int w = 0; w < 2; ++w) {
        const double vw = WindingVolts(t, w == 0 ? w1 : w2);  // the winding's base, untapped
        const Complex adder(0.0, -t.ppm_antifloat * 1e-6 * s_unit / (vw * vw) / 2.0);
        prim(2 * w, 2 * w) += adder;
        prim(2 * w + 1, 2 * w + 1) += adder;
      }
      AddPrimitive({a1, b1, a2, b2}, prim);
    }
  }

  // The connections of a load-like element: (node a, node b, rated volts).
  struct Link {
    int a, b;
    double u0;
  };
  std::vector<Link> Links(const Terminal& t, int phases, bool delta, double kv, const std::string& element) {
    const std::vector<int>& cs = t.conductors;
    std::vector<Link> out;
    if (phases < 1 || static_cast<int>(cs.size()) < phases)
      throw InputError(element + ": " + std::to_string(phases) + " phases on " + TerminalText(net, t));
    const double u0 = (phases == 1 ? kv : (delta ? kv : kv / kSqrt3)) * 1e3;
    if (!(u0 > 0.0) || !std::isfinite(u0)) throw InputError(element + ": kV must be > 0");
    if (delta) {
      if (phases == 1) {
        if (cs.size() < 2)
          throw InputError(element + ": a single-phase delta connection needs two conductors");
        out.push_back({NodeOf(t.bus, cs[0], element), NodeOf(t.bus, cs[1], element), u0});
        return out;
      }
      if (phases == 2) throw InputError(element + ": two-phase delta connections are not supported");
      for (int p = 0; p < phases; ++p)
        out.push_back({NodeOf(t.bus, cs[p], element), NodeOf(t.bus, cs[(p + 1) % phases], element), u0});
      return out;
    }
    const int neutral = static_cast<int>(cs.size()) > phases ? cs[phases] : 0;
    for (int p = 0; p < phases; ++p)
      out.push_back({NodeOf(t.bus, cs[p], element), NodeOf(t.bus, neutral, element), u0});
    return out;
  }

  void AddCapacitor(const MpCapacitor& cap) {
    if (!cap.in_service) return;
    const std::string element = "capacitor " + cap.name;
    const std::vector<Link> links = Links(cap.terminal, cap.phases, cap.delta, cap.kv, element);
    for (const Link& l : links) {
      const Complex yc(0.0, cap.kvar * 1e3 / static_cast<double>(links.size()) / (l.u0 * l.u0));
      Eigen::Matrix2cd prim;
      prim << yc, -yc, -yc, yc;
      AddPrimitive({l.a, l.b}, prim);
    }
  }

  // The admittance of the lines (but those marked in `skip`), transformers
  // and capacitors.
  std::map<std::pair<int, int>, Complex> NetworkAdmittance(const std::vector<char>& skip) {
    std::map<std::pair<int, int>, Complex> saved;
    saved.swap(y);
    for (size_t k = 0; k < net.lines.size(); ++k) {
      if (net.lines[k].in_service && !skip[k]) AddLine(net.lines[k]);
    }
    for (const MpTransformer& t : net.transformers) AddTransformer(t);
    for (const MpCapacitor& cap : net.capacitors) AddCapacitor(cap);
    std::map<std::pair<int, int>, Complex> out;
    out.swap(y);
    y.swap(saved);
    return out;
  }

  void BuildLinear() {
    y.clear();
    for (const MpLine& l : net.lines) {
      if (l.in_service) AddLine(l);
    }
    for (const MpTransformer& t : net.transformers) AddTransformer(t);
    for (const MpCapacitor& cap : net.capacitors) AddCapacitor(cap);
    y_network = y;
    // The source: internal voltages behind z_ohm.
    const MpSource& s = net.source;
    if (s.terminal.conductors.size() != 3) throw InputError("the source needs three conductors");
    Eigen::FullPivLU<Eigen::Matrix3cd> z_lu(s.z_ohm);
    if (!z_lu.isInvertible() || !s.z_ohm.allFinite()) throw InputError("the source impedance is singular");
    source_y = z_lu.inverse();
    source_nodes = Nodes(s.terminal, "the source");
    source_volts.resize(3);
    const double vln = s.pu * s.kv_ll * 1e3 / kSqrt3;
    for (int p = 0; p < 3; ++p) source_volts[p] = std::polar(vln, (s.angle_deg - 120.0 * p) * kPi / 180.0);
    fixed = Eigen::VectorXcd::Zero(n);
    for (int i = 0; i < 3; ++i) {
      const int a = source_nodes[i];
      if (a < 0) continue;
      for (int j = 0; j < 3; ++j) {
        const int b = source_nodes[j];
        if (b >= 0) y[{a, b}] += source_y(i, j) * vb[b] * vb[a] / sb;
        fixed[a] -= source_y(i, j) * source_volts[j] * vb[a] / sb;  // (current) / Ib_a
      }
    }
  }

  void BuildConnections() {
    connections.clear();
    connection_info.clear();
    for (int k = 0; k < static_cast<int>(net.loads.size()); ++k) {
      const MpLoad& l = net.loads[k];
      const std::string element = "load " + l.name;
      if (!std::isfinite(l.kw) || !std::isfinite(l.kvar))
        throw InputError(element + ": non-finite kW or kvar");
      const std::vector<Link> links = Links(l.terminal, l.phases, l.delta, l.kv, element);
      for (const Link& link : links) {
        Connection cn;
        cn.a = link.a;
        cn.b = link.b;
        cn.u0 = link.u0;
        cn.p0 = l.kw * 1e3 / static_cast<double>(links.size());
        cn.q0 = l.kvar * 1e3 / static_cast<double>(links.size());
        cn.load = k;
        cn.p_nominal = cn.p0;
        cn.q_nominal = cn.q0;
        switch (l.model) {
          case MpLoadModel::kConstantPower:
            break;
          case MpLoadModel::kConstantImpedance:
            cn.alpha = cn.beta = 2.0;
            break;
          case MpLoadModel::kConstantCurrent:
            cn.alpha = cn.beta = 1.0;
            break;
          case MpLoadModel::kCvr:
            cn.alpha = l.cvr_watts;
            cn.beta = l.cvr_vars;
            break;
        }
        if (!l.is_device) {
          cn.u_low = l.vmin_pu * cn.u0;
          cn.u_high = l.vmax_pu * cn.u0;
        }
        connections.push_back(cn);
        connection_info.push_back({k, cn.a, cn.b, cn.p0 / 1e3, cn.q0 / 1e3});
      }
    }
  }

  // Value slots of the 2x2 real block (row node i, column node j).
  void BuildPattern() {
    std::map<std::pair<int, int>, int> blocks;
    for (const auto& [ij, v] : y) blocks[ij] = 0;
    for (int i = 0; i < n; ++i) blocks[{i, i}] = 0;
    for (const Connection& cn : connections) {
      for (const int a : {cn.a, cn.b}) {
        for (const int b : {cn.a, cn.b}) {
          if (a >= 0 && b >= 0) blocks[{a, b}] = 0;
        }
      }
    }
    // Scalar entries (row, column) of every block, in CSC order.
    std::vector<std::vector<int>> rows_of(2 * n);
    for (const auto& [ij, unused] : blocks) {
      for (int dr = 0; dr < 2; ++dr) {
        for (int dc = 0; dc < 2; ++dc) rows_of[2 * ij.second + dc].push_back(2 * ij.first + dr);
      }
    }
    col_ptr.assign(2 * n + 1, 0);
    row_idx.clear();
    for (int col = 0; col < 2 * n; ++col) {
      std::sort(rows_of[col].begin(), rows_of[col].end());
      row_idx.insert(row_idx.end(), rows_of[col].begin(), rows_of[col].end());
      col_ptr[col + 1] = static_cast<int>(row_idx.size());
    }
    block_pos.clear();
    slot.clear();
    for (const auto& [ij, unused] : blocks) {
      block_pos[ij] = static_cast<int>(slot.size());
      for (int dr = 0; dr < 2; ++dr) {
        for (int dc = 0; dc < 2; ++dc) {
          const int col = 2 * ij.second + dc, row = 2 * ij.first + dr;
          const auto begin = row_idx.begin() + col_ptr[col], end = row_idx.begin() + col_ptr[col + 1];
          slot.push_back(static_cast<int>(std::lower_bound(begin, end, row) - row_idx.begin()));
        }
      }
    }
    values.assign(row_idx.size(), 0.0);
    connection_blocks.clear();
    for (const Connection& cn : connections) {
      const auto at = [&](int i, int j) { return i >= 0 && j >= 0 ? block_pos.at({i, j}) : -1; };
      connection_blocks.push_back({at(cn.a, cn.a), at(cn.a, cn.b), at(cn.b, cn.a), at(cn.b, cn.b)});
    }
    LinearTables();
    jacobian_lu = std::make_unique<SparseLu>();
    if (jacobian_lu->Analyze(2 * n, col_ptr, row_idx) != LuStatus::kOk)
      throw InputError("multiphase power flow: the Jacobian's analysis failed");
  }

  // The linear part's rows and Jacobian values (after BuildLinear).
  void LinearTables() {
    y_row_ptr.assign(n + 1, 0);
    y_col.clear();
    y_val.clear();
    for (const auto& [ij, a] : y) ++y_row_ptr[ij.first + 1];
    for (int i = 0; i < n; ++i) y_row_ptr[i + 1] += y_row_ptr[i];
    for (const auto& [ij, a] : y) {  // the map is ordered by row, then column
      y_col.push_back(ij.second);
      y_val.push_back(a);
    }
    std::fill(values.begin(), values.end(), 0.0);
    for (const auto& [ij, a] : y) AddBlock(block_pos.at(ij), a.real(), -a.imag(), a.imag(), a.real());
    linear_values = values;
  }

  // d(Re F_i, Im F_i)/d(Re x_j, Im x_j) += the block (rr, ri; ir, ii) at block position p.
  void AddBlock(int p, double rr, double ri, double ir, double ii) {
    values[slot[p]] += rr;
    values[slot[p + 1]] += ri;
    values[slot[p + 2]] += ir;
    values[slot[p + 3]] += ii;
  }

  // Mismatch F (complex, per unit) at x, and with `jacobian`, the values;
  // row_scale gets each row's 1 + sum_j |Y_ij x_j| (the convergence test's).
  const Eigen::VectorXcd& Evaluate(const Eigen::VectorXcd& xv, bool jacobian) {
    Eigen::VectorXcd& f = mismatch_;
    f = fixed;
    row_scale.resize(n);
    for (int i = 0; i < n; ++i) {
      Complex sum = f[i];
      double scale = 1.0;
      for (int k = y_row_ptr[i]; k < y_row_ptr[i + 1]; ++k) {
        const Complex term = y_val[k] * xv[y_col[k]];
        sum += term;
        scale += std::fabs(term.real()) + std::fabs(term.imag());  // |term| within sqrt 2, no hypot
      }
      f[i] = sum;
      row_scale[i] = scale;
    }
    if (jacobian) std::copy(linear_values.begin(), linear_values.end(), values.begin());
    for (size_t c = 0; c < connections.size(); ++c) {
      const Connection& cn = connections[c];
      const Complex va = cn.a >= 0 ? xv[cn.a] * vb[cn.a] : Complex(0.0);
      const Complex vbv = cn.b >= 0 ? xv[cn.b] * vb[cn.b] : Complex(0.0);
      const LoadCurrent lc = CurrentOf(cn, va - vbv);
      const int ends[2] = {cn.a, cn.b};
      for (int r = 0; r < 2; ++r) {
        const int row = ends[r];
        if (row < 0) continue;
        const double sign_row = r == 0 ? 1.0 : -1.0;
        const double ib = sb / vb[row];
        f[row] += sign_row * lc.i / ib;
        if (!jacobian) continue;
        for (int q = 0; q < 2; ++q) {
          const int col = ends[q];
          if (col < 0) continue;
          const double k = sign_row * (q == 0 ? 1.0 : -1.0) * vb[col] / ib;
          AddBlock(connection_blocks[c][2 * r + q], k * lc.dre_dx, k * lc.dre_dy, k * lc.dim_dx,
                   k * lc.dim_dy);
        }
      }
    }
    return f;
  }

  // The no-load solution of the linear part: the first iterate.
  bool NoLoadStart(Eigen::VectorXcd& out) {
    std::copy(linear_values.begin(), linear_values.end(), values.begin());
    if (jacobian_lu->Factor(values.data()) != LuStatus::kOk) return false;
    std::vector<double> rhs(2 * n);
    for (int i = 0; i < n; ++i) {
      rhs[2 * i] = -fixed[i].real();
      rhs[2 * i + 1] = -fixed[i].imag();
    }
    if (jacobian_lu->Solve(rhs.data()) != LuStatus::kOk) return false;
    out.resize(n);
    for (int i = 0; i < n; ++i) out[i] = Complex(rhs[2 * i], rhs[2 * i + 1]);
    return out.allFinite();
  }

  PowerFlowStatus Newton(int* iterations, double* mismatch) {
    Eigen::VectorXcd& xv = iterate_;
    if (!(options.warm_start && have_solution)) {
      if (!NoLoadStart(xv)) return PowerFlowStatus::kSingular;
    } else {
      xv = x;
    }
    std::vector<double>& rhs = rhs_;
    rhs.resize(2 * static_cast<size_t>(n));
    for (int it = 0;; ++it) {
      const Eigen::VectorXcd& f = Evaluate(xv, true);
      if (!f.allFinite()) return PowerFlowStatus::kNonFinite;
      // Each node's mismatch relative to the currents meeting there: a
      // switch of 1e-7 ohm makes currents of 1e7 per unit cancel at its ends,
      // where the arithmetic's own error is 1e-9 per unit (a backward-error test).
      *mismatch = f.cwiseAbs().cwiseQuotient(row_scale).maxCoeff();
      *iterations = it;
      if (*mismatch <= options.tolerance_amps) {
        x = xv;
        have_solution = true;
        return PowerFlowStatus::kConverged;
      }
      if (*mismatch > 1e8 || xv.cwiseAbs().maxCoeff() > 10.0) return PowerFlowStatus::kDiverged;
      if (it >= options.max_iterations) return PowerFlowStatus::kMaxIterations;
      if (jacobian_lu->Factor(values.data()) != LuStatus::kOk) return PowerFlowStatus::kSingular;
      for (int i = 0; i < n; ++i) {
        rhs[2 * i] = -f[i].real();
        rhs[2 * i + 1] = -f[i].imag();
      }
      if (jacobian_lu->Solve(rhs.data()) != LuStatus::kOk) return PowerFlowStatus::kSingular;
      for (int i = 0; i < n; ++i) xv[i] += Complex(rhs[2 * i], rhs[2 * i + 1]);
    }
  }

  // Moves the out-of-band regulators' taps; true when one moved.
  bool Regulate() {
    bool moved = false;
    for (MpRegulator& r : net.regulators) {
      MpTransformer& t = net.transformers.at(r.transformer);
      MpWinding& w = t.windings[r.winding];
      // The controlled winding's voltage and current (phase 1 of the unit).
      const auto [plus, minus] = WindingNodes(t, w, 0);
      const auto volts = [&](int node) { return node >= 0 ? x[node] * vb[node] : Complex(0.0); };
      const Complex vw = volts(plus) - volts(minus);
      const MpWinding& other = t.windings[1 - r.winding];
      const auto [oplus, ominus] = WindingNodes(t, other, 0);
      const Complex vo = volts(oplus) - volts(ominus);
      // The unit's current out of the controlled winding into its bus.
      const Unit u = UnitOf(t);
      const Complex y1 = u.y1;
      const double ratio = u.ratio;
      const Complex v_1 = r.winding == 0 ? vw : vo, v_2 = r.winding == 0 ? vo : vw;
      const Complex i1 = y1 * (v_1 - ratio * v_2);
      const Complex i_out =
          r.winding == 0 ? -i1 : ratio * i1;  // out of the controlled winding's "+" terminal
      const Complex compensated = vw / r.ptratio - Complex(r.r, r.x) * (i_out / r.ctprim);
      const double v = std::abs(compensated);
      if (std::fabs(v - r.vreg) <= r.band / 2.0) continue;
      // OpenDSS's static control: the boost needed in per unit of the
      // winding's rating, rounded to whole steps; 70 % of them (at least one,
      // at most max_tap_change) are made before the next solve.
      const double winding_base = WindingVolts(t, w);
      const double pending = std::round((r.vreg - v) * r.ptratio / winding_base / r.tap_step);
      if (pending == 0.0) continue;
      const int taps = std::clamp(static_cast<int>(0.7 * std::fabs(pending)), 1, r.max_tap_change);
      const double tap = std::clamp(w.tap + (pending > 0 ? taps : -taps) * r.tap_step, r.min_tap, r.max_tap);
      if (tap == w.tap) continue;
      w.tap = tap;
      moved = true;
    }
    if (moved) {
      BuildLinear();
      LinearTables();
    }
    return moved;
  }

  void Fill(PowerFlowStatus status, int iterations, double mismatch) {
    MultiphaseResult& r = result;
    r.status = status;
    r.iterations = iterations;
    r.max_mismatch = mismatch;
    if (r.node_names.size() != static_cast<size_t>(n)) {  // once: they do not change between solves
      r.node_names.resize(n);
      for (int k = 0; k < n; ++k)
        r.node_names[k] = net.bus_names[node_of[k].first] + "." + std::to_string(node_of[k].second);
    }
    r.node_vm_pu.assign(n, 0.0);
    r.node_va_deg.assign(n, 0.0);
    r.taps.clear();
    for (const MpRegulator& g : net.regulators)
      r.taps.push_back(net.transformers[g.transformer].windings[g.winding].tap);
    if (status != PowerFlowStatus::kConverged) return;
    r.vmin_pu = HUGE_VAL;
    r.vmax_pu = -HUGE_VAL;
    for (int k = 0; k < n; ++k) {
      r.node_vm_pu[k] = std::abs(x[k]);
      r.node_va_deg[k] = std::arg(x[k]) * 180.0 / kPi;
      if (node_of[k].second <= 3) {  // phase conductors
        r.vmin_pu = std::min(r.vmin_pu, r.node_vm_pu[k]);
        r.vmax_pu = std::max(r.vmax_pu, r.node_vm_pu[k]);
      }
    }
    // The source's power at its terminal (after its own impedance, which
    // stands for the system upstream: its loss is not the feeder's).
    Complex source(0.0);
    for (int i = 0; i < 3; ++i) {
      Complex current(0.0);  // out of the internal node i into the network
      for (int j = 0; j < 3; ++j) {
        const int b = source_nodes[j];
        current += source_y(i, j) * (source_volts[j] - (b >= 0 ? x[b] * vb[b] : Complex(0.0)));
      }
      const int a = source_nodes[i];
      const Complex phase = (a >= 0 ? x[a] * vb[a] : Complex(0.0)) * std::conj(current);
      r.source_phase_kw[i] = phase.real() / 1e3;
      r.source_phase_kvar[i] = phase.imag() / 1e3;
      source += phase;
    }
    double loads = 0.0;
    for (const Connection& cn : connections) {
      const Complex u =
          (cn.a >= 0 ? x[cn.a] * vb[cn.a] : Complex(0.0)) - (cn.b >= 0 ? x[cn.b] * vb[cn.b] : Complex(0.0));
      double p, dp;
      Power(cn.p0, cn.alpha, cn, std::abs(u), &p, &dp);
      loads += p;
    }
    r.source_kw = source.real() / 1e3;
    r.source_kvar = source.imag() / 1e3;
    r.loss_kw = (source.real() - loads) / 1e3;
  }

  const MultiphaseResult& Solve() {
    int iterations = 0, controls = 0;
    double mismatch = 0.0;
    PowerFlowStatus status = Newton(&iterations, &mismatch);
    if (options.regulate) {
      while (status == PowerFlowStatus::kConverged && controls < options.max_control_iterations &&
             Regulate()) {
        ++controls;
        status = Newton(&iterations, &mismatch);
      }
    }
    if (status != PowerFlowStatus::kConverged) have_solution = false;
    Fill(status, iterations, mismatch);
    result.control_iterations = controls;
    return result;
  }
};

MultiphasePowerFlow::MultiphasePowerFlow(const MultiphaseNetwork& network,
                                         const MultiphasePowerFlowOptions& options)
    : impl_(std::make_unique<Impl>(network, options)) {}
MultiphasePowerFlow::~MultiphasePowerFlow() = default;
MultiphasePowerFlow::MultiphasePowerFlow(MultiphasePowerFlow&&) noexcept = default;
MultiphasePowerFlow& MultiphasePowerFlow::operator=(MultiphasePowerFlow&&) noexcept = default;

const MultiphaseResult& MultiphasePowerFlow::Solve() { return impl_->Solve(); }

void MultiphasePowerFlow::SetLoadMultipliers(const std::vector<double>& multipliers) {
  Impl& a = *impl_;
  if (multipliers.size() != a.net.loads.size()) {
    throw InputError("multiphase power flow: " + std::to_string(multipliers.size()) +
                     " load multipliers for " + std::to_string(a.net.loads.size()) + " loads");
  }
  for (const double m : multipliers) {
    if (!(m >= 0.0) || !std::isfinite(m))
      throw InputError("multiphase power flow: a load multiplier is " + std::to_string(m));
  }
  for (Connection& c : a.connections) {
    c.p0 = c.p_nominal * multipliers[c.load];
    c.q0 = c.q_nominal * multipliers[c.load];
  }
}
const std::vector<MultiphasePowerFlow::ConnectionInfo>& MultiphasePowerFlow::Connections() const {
  return impl_->connection_info;
}

void MultiphasePowerFlow::SetConnectionPowers(const double* kw, const double* kvar) {
  Impl& a = *impl_;
  const size_t count = a.connections.size();
  for (size_t c = 0; c < count; ++c) {
    if (!std::isfinite(kw[c]) || !std::isfinite(kvar[c]))
      throw InputError("multiphase power flow: a non-finite power for a connection of load " +
                       a.net.loads[static_cast<size_t>(a.connections[c].load)].name);
  }
  for (size_t c = 0; c < count; ++c) {
    a.connections[c].p0 = kw[c] * 1e3;
    a.connections[c].q0 = kvar[c] * 1e3;
  }
}

void MultiphasePowerFlow::DrawnPowers(double* kw, double* kvar) const {
  const Impl& a = *impl_;
  for (size_t c = 0; c < a.connections.size(); ++c) {
    const Connection& cn = a.connections[c];
    const Complex u = (cn.a >= 0 ? a.x[cn.a] * a.vb[cn.a] : Complex(0.0)) -
                      (cn.b >= 0 ? a.x[cn.b] * a.vb[cn.b] : Complex(0.0));
    double p, q, dp;
    Power(cn.p0, cn.alpha, cn, std::abs(u), &p, &dp);
    Power(cn.q0, cn.beta, cn, std::abs(u), &q, &dp);
    kw[c] = p / 1e3;
    kvar[c] = q / 1e3;
  }
}

int MultiphasePowerFlow::NodeBus(int k) const { return impl_->node_of.at(static_cast<size_t>(k)).first; }
int MultiphasePowerFlow::NodeConductor(int k) const {
  return impl_->node_of.at(static_cast<size_t>(k)).second;
}
std::string MultiphasePowerFlow::NodeName(int k) const {
  return impl_->net.bus_names[static_cast<size_t>(NodeBus(k))] + "." + std::to_string(NodeConductor(k));
}
const std::vector<int>& MultiphasePowerFlow::SourceNodes() const { return impl_->source_nodes; }

MultiphasePowerFlow::WarmStart MultiphasePowerFlow::GetWarmStart() const {
  WarmStart w;
  w.valid = impl_->have_solution;
  if (w.valid) w.x_pu = impl_->x;
  return w;
}

void MultiphasePowerFlow::SetWarmStart(const WarmStart& start) {
  Impl& a = *impl_;
  if (!start.valid) {
    a.have_solution = false;
    return;
  }
  if (start.x_pu.size() != a.n || !start.x_pu.allFinite())
    throw InputError("multiphase power flow: a warm start of " + std::to_string(start.x_pu.size()) +
                     " values for " + std::to_string(a.n) + " nodes");
  a.x = start.x_pu;
  a.have_solution = true;
}

std::vector<double> MultiphasePowerFlow::DrivingPointImpedance() {
  Impl& a = *impl_;
  std::copy(a.linear_values.begin(), a.linear_values.end(), a.values.begin());
  if (a.jacobian_lu->Factor(a.values.data()) != LuStatus::kOk)
    throw InputError("multiphase power flow: the linear part of '" + a.net.name + "' is singular");
  std::vector<double> out(static_cast<size_t>(a.n), 0.0);
  std::vector<double> rhs(2 * static_cast<size_t>(a.n));
  for (int k = 0; k < a.n; ++k) {
    double worst = 0.0;
    for (int part = 0; part < 2; ++part) {  // a real and an imaginary unit current
      std::fill(rhs.begin(), rhs.end(), 0.0);
      rhs[2 * k + part] = 1.0;
      if (a.jacobian_lu->Solve(rhs.data()) != LuStatus::kOk)
        throw InputError("multiphase power flow: the linear part of '" + a.net.name + "' is singular");
      worst = std::max(worst, std::hypot(rhs[2 * k], rhs[2 * k + 1]));
    }
    out[k] = worst;
  }
  return out;
}

MultiphaseEquations MultiphasePowerFlow::Equations(double tie_impedance_pu) {
  Impl& a = *impl_;
  MultiphaseEquations e;
  e.nodes = a.n;
  e.base_va = a.sb;
  e.base_volts = a.vb;
  std::vector<char> tie(a.net.lines.size(), 0);
  if (tie_impedance_pu > 0.0) {
    for (size_t k = 0; k < a.net.lines.size(); ++k) {
      const MpLine& l = a.net.lines[k];
      if (!l.in_service || l.y_shunt.cwiseAbs().maxCoeff() != 0.0) continue;
      const std::vector<int> from = a.Nodes(l.from, "line " + l.name), to = a.Nodes(l.to, "line " + l.name);
      if (std::find(from.begin(), from.end(), -1) != from.end() ||
          std::find(to.begin(), to.end(), -1) != to.end())
        continue;
      const double z_base = a.vb[from[0]] * a.vb[from[0]] / a.sb;
      if (!(l.z_ohm.cwiseAbs().maxCoeff() / z_base < tie_impedance_pu)) continue;
      tie[k] = 1;
      for (size_t p = 0; p < from.size(); ++p) {
        const Eigen::Index q = static_cast<Eigen::Index>(p);
        e.ties.push_back({from[p], to[p], l.z_ohm(q, q).real() / z_base, l.name});
      }
    }
  }
  for (const auto& [ij, v] : e.ties.empty() ? a.y_network : a.NetworkAdmittance(tie))
    e.y_network.push_back({ij.first, ij.second, v});
  for (int i = 0; i < 3; ++i) {
    const int r = a.source_nodes[static_cast<size_t>(i)];
    for (int j = 0; j < 3; ++j) {
      const int c = a.source_nodes[static_cast<size_t>(j)];
      if (r >= 0 && c >= 0) e.y_source.push_back({r, c, a.source_y(i, j) * a.vb[c] * a.vb[r] / a.sb});
    }
  }
  e.source_term = a.fixed;
  for (const Connection& cn : a.connections) {
    MultiphaseEquations::Connection c;
    c.a = cn.a;
    c.b = cn.b;
    c.load = cn.load;
    c.p0 = cn.p0 / a.sb;
    c.q0 = cn.q0 / a.sb;
    c.alpha = cn.alpha;
    c.beta = cn.beta;
    c.kappa = (a.vb[cn.a] / cn.u0) * (a.vb[cn.a] / cn.u0);
    e.connections.push_back(c);
  }
  return e;
}

int MultiphasePowerFlow::NodeCount() const { return impl_->n; }
const MultiphaseNetwork& MultiphasePowerFlow::network() const { return impl_->net; }
Eigen::VectorXcd MultiphasePowerFlow::NodeBaseVolts() const { return impl_->vb.cast<Complex>(); }

Eigen::VectorXd MultiphasePowerFlow::Mismatch(const Eigen::VectorXcd& v_volts) {
  Impl& a = *impl_;
  const Eigen::VectorXcd xv = v_volts.cwiseQuotient(a.vb.cast<Complex>());
  const Eigen::VectorXcd f = a.Evaluate(xv, false);
  Eigen::VectorXd out(2 * a.n);
  for (int i = 0; i < a.n; ++i) {
    out[2 * i] = f[i].real();
    out[2 * i + 1] = f[i].imag();
  }
  return out;
}

Eigen::MatrixXd MultiphasePowerFlow::DenseJacobian(const Eigen::VectorXcd& v_volts) {
  Impl& a = *impl_;
  const Eigen::VectorXcd xv = v_volts.cwiseQuotient(a.vb.cast<Complex>());
  a.Evaluate(xv, true);
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(2 * a.n, 2 * a.n);
  for (int col = 0; col < 2 * a.n; ++col) {
    for (int k = a.col_ptr[col]; k < a.col_ptr[col + 1]; ++k) jac(a.row_idx[k], col) = a.values[k];
  }
  return jac;
}

}  // namespace vvc::grid
