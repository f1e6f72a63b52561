#include "vvc/opf/multiphase_opf.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <string>

#include "vvc/core/error.h"
#include "vvc/grid/three_phase.h"
#include "vvc/opf/loss_min_opf.h"

namespace vvc::opf {
namespace {

using core::InputError;
using grid::Complex;

// Slots of a sparse pattern: (row, col) -> index, in first-seen order.
class Pattern {
 public:
  int At(int r, int c) {
    const auto [it, inserted] = index_.try_emplace({r, c}, static_cast<int>(rows_.size()));
    if (inserted) {
      rows_.push_back(r);
      cols_.push_back(c);
    }
    return it->second;
  }
  // Lower triangle: (max, min).
  int Lower(int r, int c) { return At(std::max(r, c), std::min(r, c)); }
  std::vector<int>& rows() { return rows_; }
  std::vector<int>& cols() { return cols_; }

 private:
  std::map<std::pair<int, int>, int> index_;
  std::vector<int> rows_, cols_;
};

constexpr double kPi = 3.14159265358979323846;
// Lines of lower series impedance (per unit, every entry) are ties
// (grid::MultiphaseEquations): switches, 1e-7 to 1e-3 ohm, are 1e-8 to 2e-4
// per unit on a 4.16 kV feeder; the shortest real line of the IEEE feeders
// is 1e-3.
constexpr double kTieImpedancePu = 1e-5;
// Nodes of higher driving-point impedance (per unit) are floating
// (grid::MultiphasePowerFlow::DrivingPointImpedance). Measured on IEEE 123:
// 1.7e-5 to 0.29 where a ground path exists, 2e7 behind its delta-delta
// transformer (610.1-3).
constexpr double kFloatingPu = 1e3;

double Clamp(double v, double lo, double hi) { return std::min(std::max(v, lo), hi); }

}  // namespace

MultiphaseOpf::MultiphaseOpf(const grid::Network& network, const OpfOptions& options)
    : network_(network), options_(options) {
  options_.Validate();
  if (!network_.IsThreePhase()) {
    throw InputError("three-phase OPF: network '" + network_.name +
                     "' is not a three-phase feeder's view (grid/three_phase.h)");
  }
  Build();
  UpdateInjections(network_);
}

MultiphaseOpf::~MultiphaseOpf() = default;

void MultiphaseOpf::Law(double s0, double exponent, double kappa, double w, double* s, double* ds,
                        double* dds) {
  if (exponent == 0.0) {
    *s = s0;
    *ds = *dds = 0.0;
    return;
  }
  const double h = exponent / 2.0;
  const double ww = std::max(w, 1e-12);
  *s = s0 * std::pow(kappa * ww, h);
  *ds = h * *s / ww;
  *dds = h == 1.0 ? 0.0 : h * (h - 1.0) * *s / (ww * ww);
}

void MultiphaseOpf::Build() {
  const grid::ThreePhaseFeeder& feeder = *network_.three_phase;
  pf_ = std::make_unique<grid::MultiphasePowerFlow>(feeder.network, feeder.power_flow);
  eq_ = pf_->Equations(kTieImpedancePu);
  nodes_ = eq_.nodes;
  conns_ = static_cast<int>(eq_.connections.size());
  ties_ = static_cast<int>(eq_.ties.size());
  devices_ = network_.DeviceCount();
  positions_ = network_.BusCount();
  base_mw_ = eq_.base_va / 1e6;
  q_scale_ = 1e6 / eq_.base_va;
  const std::string what = "three-phase OPF on '" + network_.name + "'";
  if (static_cast<int>(feeder.position_node.size()) != positions_)
    throw InputError(what + ": the view has " + std::to_string(positions_) + " buses, its feeder " +
                     std::to_string(feeder.position_node.size()) + " positions");
  const int feeder_devices = static_cast<int>(feeder.network.loads.size()) - feeder.first_device_load;
  if (feeder_devices != devices_)
    throw InputError(what + ": the view has " + std::to_string(devices_) + " devices, its feeder " +
                     std::to_string(feeder_devices));
  position_node_ = feeder.position_node;
  {
    const std::vector<double> z = pf_->DrivingPointImpedance();
    floating_.assign(static_cast<size_t>(positions_), 0);
    for (int i = 0; i < positions_; ++i)
      floating_[i] = z[static_cast<size_t>(position_node_[i])] > kFloatingPu;
  }
  node_position_.assign(static_cast<size_t>(nodes_), -1);
  for (int i = 0; i < positions_; ++i) node_position_[static_cast<size_t>(position_node_[i])] = i;
  device_kind_iber_.clear();
  for (const grid::Device& d : network_.devices) {
    device_kind_iber_.push_back(d.kind == grid::DeviceKind::kIber ? 1 : 0);
    if (!(d.q_min_mvar <= d.q_max_mvar))
      throw InputError(what + ": a device's q_min_mvar is above its q_max_mvar");
  }

  // Connections: loads (nominal powers) and devices (their shares).
  links_.assign(static_cast<size_t>(conns_), Link{});
  std::vector<int> device_connections(static_cast<size_t>(devices_), 0);
  nominal_pd_.assign(static_cast<size_t>(positions_), 0.0);
  nominal_qd_.assign(static_cast<size_t>(positions_), 0.0);
  std::vector<char> draws(static_cast<size_t>(positions_), 0);
  for (int c = 0; c < conns_; ++c) {
    const grid::MultiphaseEquations::Connection& e = eq_.connections[c];
    Link& l = links_[c];
    l.a = e.a;
    l.b = e.b;
    l.position = node_position_[static_cast<size_t>(e.a)];
    l.device = e.load >= feeder.first_device_load ? e.load - feeder.first_device_load : -1;
    l.kappa = e.kappa;
    if (l.device >= 0) {
      ++device_connections[static_cast<size_t>(l.device)];
      continue;
    }
    l.p0 = e.p0;
    l.q0 = e.q0;
    l.alpha = e.alpha;
    l.beta = e.beta;
    if (l.position >= 0) {
      nominal_pd_[l.position] += e.p0 * base_mw_;
      nominal_qd_[l.position] += e.q0 * base_mw_;
      if (e.p0 != 0.0 || e.q0 != 0.0) draws[l.position] = 1;
    }
  }
  for (int i = 0; i < positions_; ++i) {
    if (draws[i] && nominal_pd_[i] == 0.0 && nominal_qd_[i] == 0.0)
      throw InputError(what + ": the loads at " + feeder.position_names[i] +
                       " sum to 0 kW and 0 kvar, so a step's multiplier there cannot be read back");
  }
  for (Link& l : links_) {
    if (l.device >= 0) l.share = 1.0 / device_connections[static_cast<size_t>(l.device)];
  }

  // Layout.
  tie_index0_ = 2 * nodes_ + 2 * conns_;
  q_index0_ = tie_index0_ + 2 * ties_;
  vm_index0_ = q_index0_ + devices_;
  slack_index0_ = vm_index0_ + positions_;
  num_vars_ = slack_index0_ + (soft() ? 2 * positions_ : 0);
  tie_row0_ = 2 * nodes_ + 2 * conns_;
  mag_row0_ = tie_row0_ + 2 * ties_;
  soft_row0_ = mag_row0_ + positions_;
  num_cons_ = soft_row0_ + (soft() ? 2 * positions_ : 0);

  x_lower_.assign(num_vars_, -kInfinity);
  x_upper_.assign(num_vars_, kInfinity);
  for (int d = 0; d < devices_; ++d) {
    x_lower_[DeviceQIndex(d)] = network_.devices[d].q_min_mvar;
    x_upper_[DeviceQIndex(d)] = network_.devices[d].q_max_mvar;
  }
  for (int i = 0; i < positions_; ++i) {
    x_lower_[MagnitudeIndex(i)] = floating_[i] ? 0.0 : soft() ? kSoftVmMinPu : options_.vmin_pu;
    x_upper_[MagnitudeIndex(i)] = floating_[i] ? kInfinity : soft() ? kSoftVmMaxPu : options_.vmax_pu;
    if (soft()) {
      x_lower_[OverIndex(i)] = 0.0;
      x_lower_[UnderIndex(i)] = 0.0;
    }
  }
  g_lower_.assign(num_cons_, 0.0);
  g_upper_.assign(num_cons_, 0.0);
  for (int k = 0; k < nodes_; ++k) {
    g_lower_[BalanceRow(k)] = g_upper_[BalanceRow(k)] = -eq_.source_term[k].real();
    g_lower_[BalanceRow(k) + 1] = g_upper_[BalanceRow(k) + 1] = -eq_.source_term[k].imag();
  }
  if (soft()) {
    for (int i = 0; i < positions_; ++i) {
      const int over = soft_row0_ + 2 * i, under = over + 1;
      g_lower_[over] = -kInfinity;
      g_upper_[over] = floating_[i] ? kInfinity : options_.vmax_pu;
      g_lower_[under] = floating_[i] ? -kInfinity : options_.vmin_pu;
      g_upper_[under] = kInfinity;
    }
  }

  // Jacobian: the constant current balance, then each connection's rows.
  Pattern jac;
  std::vector<double> constant;
  const auto add_const = [&](int r, int c, double v) {
    const int s = jac.At(r, c);
    if (s >= static_cast<int>(constant.size())) constant.resize(static_cast<size_t>(s) + 1, 0.0);
    constant[s] += v;
  };
  for (const std::vector<grid::MultiphaseEquations::Entry>* part : {&eq_.y_network, &eq_.y_source}) {
    for (const grid::MultiphaseEquations::Entry& y : *part) {
      const double g = y.y.real(), b = y.y.imag();
      const int r = BalanceRow(y.row), e = VoltageIndex(y.col);
      add_const(r, e, g);
      add_const(r, e + 1, -b);
      add_const(r + 1, e, b);
      add_const(r + 1, e + 1, g);
    }
  }
  for (int c = 0; c < conns_; ++c) {
    const Link& l = links_[c];
    add_const(BalanceRow(l.a), CurrentIndex(c), 1.0);
    add_const(BalanceRow(l.a) + 1, CurrentIndex(c) + 1, 1.0);
    if (l.b >= 0) {
      add_const(BalanceRow(l.b), CurrentIndex(c), -1.0);
      add_const(BalanceRow(l.b) + 1, CurrentIndex(c) + 1, -1.0);
    }
  }
  for (int t = 0; t < ties_; ++t) {
    const grid::MultiphaseEquations::Tie& tie = eq_.ties[t];
    for (int part = 0; part < 2; ++part) {
      add_const(BalanceRow(tie.a) + part, TieIndex(t) + part, 1.0);
      add_const(BalanceRow(tie.b) + part, TieIndex(t) + part, -1.0);
      add_const(TieRow(t) + part, VoltageIndex(tie.a) + part, 1.0);
      add_const(TieRow(t) + part, VoltageIndex(tie.b) + part, -1.0);
    }
  }
  for (int c = 0; c < conns_; ++c) {
    Link& l = links_[c];
    const int cols[6] = {VoltageIndex(l.a),
                         VoltageIndex(l.a) + 1,
                         l.b >= 0 ? VoltageIndex(l.b) : -1,
                         l.b >= 0 ? VoltageIndex(l.b) + 1 : -1,
                         CurrentIndex(c),
                         CurrentIndex(c) + 1};
    for (int row = 0; row < 2; ++row) {
      for (int k = 0; k < 6; ++k)
        l.jac[6 * row + k] = cols[k] >= 0 ? jac.At(ConnectionRow(c) + row, cols[k]) : -1;
    }
    if (l.device >= 0) {
      l.jac_q = jac.At(ConnectionRow(c) + 1, DeviceQIndex(l.device));
      add_const(ConnectionRow(c) + 1, DeviceQIndex(l.device), l.share * q_scale_);
    }
  }
  mag_jac_.clear();
  for (int i = 0; i < positions_; ++i) {
    const int e = VoltageIndex(position_node_[i]);
    mag_jac_.push_back(jac.At(MagnitudeRow(i), e));
    mag_jac_.push_back(jac.At(MagnitudeRow(i), e + 1));
    mag_jac_.push_back(jac.At(MagnitudeRow(i), MagnitudeIndex(i)));
  }
  if (soft()) {
    for (int i = 0; i < positions_; ++i) {
      const int over = soft_row0_ + 2 * i, under = over + 1;
      add_const(over, MagnitudeIndex(i), 1.0);
      add_const(over, OverIndex(i), -1.0);
      add_const(under, MagnitudeIndex(i), 1.0);
      add_const(under, UnderIndex(i), 1.0);
    }
  }
  jac_row_ = jac.rows();
  jac_col_ = jac.cols();
  constant.resize(jac_row_.size(), 0.0);
  jac_const_ = constant;

  // Hessian: the objective's constant x^T M x (M's entries from Y_network:
  // Re(x^H Y_network x), the elements' loss, which at a feasible point is the
  // source's power at its terminal minus what the connections draw), each
  // connection's bilinear and load-law terms, the magnitude rows. (The
  // source-minus-drawn form itself would put the source's admittance, 6e4
  // per unit, into the gradient; this one's entries are the elements'
  // currents, and with switches as ties no term is far above the loss.)
  Pattern hess;
  std::vector<double> objective_hessian;
  objective_.clear();
  const auto add_term = [&](int r, int c, double v) {
    objective_.push_back({r, c, v});
    const int s = hess.Lower(r, c);
    if (s >= static_cast<int>(objective_hessian.size()))
      objective_hessian.resize(static_cast<size_t>(s) + 1, 0.0);
    objective_hessian[s] += r == c ? 2.0 * v : v;  // H = M + M^T
  };
  for (int t = 0; t < ties_; ++t) {  // a switch's own loss, r |t|^2
    add_term(TieIndex(t), TieIndex(t), eq_.ties[t].r * base_mw_);
    add_term(TieIndex(t) + 1, TieIndex(t) + 1, eq_.ties[t].r * base_mw_);
  }
  for (const grid::MultiphaseEquations::Entry& y : eq_.y_network) {
    const double g = y.y.real() * base_mw_, b = y.y.imag() * base_mw_;
    const int ek = VoltageIndex(y.row), ej = VoltageIndex(y.col);
    // Re(conj(x_k) y x_j) = g (e_k e_j + f_k f_j) + b (f_k e_j - e_k f_j)
    if (g != 0.0) {
      add_term(ek, ej, g);
      add_term(ek + 1, ej + 1, g);
    }
    if (b != 0.0) {
      add_term(ek + 1, ej, b);
      add_term(ek, ej + 1, -b);
    }
  }
  for (int c = 0; c < conns_; ++c) {
    Link& l = links_[c];
    const int ea = VoltageIndex(l.a), eb = l.b >= 0 ? VoltageIndex(l.b) : -1;
    const int ir = CurrentIndex(c), ii = ir + 1;
    const int pairs[8][2] = {{ea, ir},     {ea + 1, ii}, {eb, ir},     {eb + 1, ii},
                             {ea + 1, ir}, {ea, ii},     {eb + 1, ir}, {eb, ii}};
    for (int k = 0; k < 8; ++k)
      l.hess_cross[k] = eb < 0 && k % 4 >= 2 ? -1 : hess.Lower(pairs[k][0], pairs[k][1]);
    const int u[4] = {ea, ea + 1, eb, eb >= 0 ? eb + 1 : -1};
    for (int s = 0; s < 4; ++s) {
      for (int t = 0; t < 4; ++t) l.hess_u[s][t] = -1;
    }
    if (l.alpha == 0.0 && l.beta == 0.0) continue;
    for (int s = 0; s < 4; ++s) {
      for (int t = 0; t <= s; ++t) {
        if (u[s] < 0 || u[t] < 0) continue;
        l.hess_u[s][t] = l.hess_u[t][s] = hess.Lower(u[s], u[t]);
      }
    }
  }
  mag_hess_.clear();
  for (int i = 0; i < positions_; ++i) {
    const int e = VoltageIndex(position_node_[i]);
    mag_hess_.push_back(hess.Lower(e, e));
    mag_hess_.push_back(hess.Lower(e + 1, e + 1));
    mag_hess_.push_back(hess.Lower(MagnitudeIndex(i), MagnitudeIndex(i)));
  }
  hess_row_ = hess.rows();
  hess_col_ = hess.cols();
  objective_hessian.resize(hess_row_.size(), 0.0);
  hess_objective_ = objective_hessian;
}

MultiphaseOpf::ConnectionAt MultiphaseOpf::At(const Link& l, const double* x) const {
  ConnectionAt at;
  at.ur = x[VoltageIndex(l.a)];
  at.ui = x[VoltageIndex(l.a) + 1];
  if (l.b >= 0) {
    at.ur -= x[VoltageIndex(l.b)];
    at.ui -= x[VoltageIndex(l.b) + 1];
  }
  at.w = at.ur * at.ur + at.ui * at.ui;
  Law(l.p, l.alpha, l.kappa, at.w, &at.p, &at.dp, &at.ddp);
  Law(l.q, l.beta, l.kappa, at.w, &at.q, &at.dq, &at.ddq);
  return at;
}

bool MultiphaseOpf::SameStructure(const grid::Network& net) const {
  if (net.three_phase != network_.three_phase || net.BusCount() != positions_ ||
      net.DeviceCount() != devices_)
    return false;
  for (int d = 0; d < devices_; ++d) {
    const grid::Device &a = net.devices[d], &b = network_.devices[d];
    if (a.kind != b.kind || a.bus != b.bus || a.q_min_mvar != b.q_min_mvar || a.q_max_mvar != b.q_max_mvar)
      return false;
  }
  return true;
}

void MultiphaseOpf::UpdateInjections(const grid::Network& net) {
  if (!SameStructure(net)) {
    throw InputError("three-phase OPF: network '" + net.name +
                     "' does not have the structure the formulation was built for ('" + network_.name + "')");
  }
  grid::CopyOperatingPoint(net, network_);
  StepValues(network_);
  start_stale_ = true;
}

const std::vector<double>& MultiphaseOpf::Start() const {
  if (start_stale_) {
    ComputeStart();
    start_stale_ = false;
  }
  return start_;
}

void MultiphaseOpf::StepValues(const grid::Network& net) {
  std::vector<double> multiplier(static_cast<size_t>(positions_), 1.0);
  for (int i = 0; i < positions_; ++i) {
    if (nominal_pd_[i] != 0.0) {
      multiplier[i] = net.buses[i].pd_mw / nominal_pd_[i];
    } else if (nominal_qd_[i] != 0.0) {
      multiplier[i] = net.buses[i].qd_mvar / nominal_qd_[i];
    }
    if (!std::isfinite(multiplier[i]) || multiplier[i] < 0.0)
      throw InputError("three-phase OPF on '" + network_.name + "': a load multiplier of " +
                       std::to_string(multiplier[i]) + " at position " + std::to_string(i));
  }
  for (Link& l : links_) {
    if (l.device >= 0) {
      const grid::Device& d = net.devices[l.device];
      l.p = device_kind_iber_[l.device] ? -l.share * d.p_mw * q_scale_ : 0.0;
      l.q = 0.0;  // the device's Q is the variable q_d
      continue;
    }
    const double m = l.position >= 0 ? multiplier[l.position] : 1.0;
    l.p = l.p0 * m;
    l.q = l.q0 * m;
  }
}

void MultiphaseOpf::ComputeStart() const {
  // The power flow at the set-points (clamped), else with the devices at 0
  // MVAr, else with no load at all (linear: always solvable).
  std::vector<double> kw(static_cast<size_t>(conns_)), kvar(static_cast<size_t>(conns_));
  std::vector<double> q(static_cast<size_t>(devices_));
  for (int d = 0; d < devices_; ++d)
    q[d] = Clamp(network_.devices[d].q_mvar, x_lower_[DeviceQIndex(d)], x_upper_[DeviceQIndex(d)]);
  const grid::MultiphaseResult* result = nullptr;
  for (int attempt = 0; attempt < 3; ++attempt) {
    if (attempt > 0) {
      for (int d = 0; d < devices_; ++d)
        q[d] = Clamp(0.0, x_lower_[DeviceQIndex(d)], x_upper_[DeviceQIndex(d)]);
    }
    const double scale = attempt == 2 ? 0.0 : 1.0;
    for (int c = 0; c < conns_; ++c) {
      const Link& l = links_[c];
      kw[c] = scale * l.p * eq_.base_va / 1e3;
      kvar[c] = l.device >= 0 ? -scale * l.share * q[l.device] * 1e3 : scale * l.q * eq_.base_va / 1e3;
    }
    pf_->SetWarmStart({});
    pf_->SetConnectionPowers(kw.data(), kvar.data());
    result = &pf_->Solve();
    if (result->converged()) break;
  }
  start_.assign(static_cast<size_t>(num_vars_), 0.0);
  if (result->converged()) {
    for (int k = 0; k < nodes_; ++k) {
      const Complex v = std::polar(result->node_vm_pu[k], result->node_va_deg[k] * kPi / 180.0);
      start_[VoltageIndex(k)] = v.real();
      start_[VoltageIndex(k) + 1] = v.imag();
    }
  } else {
    for (int k = 0; k < nodes_; ++k) start_[VoltageIndex(k)] = 1.0;
  }
  for (int d = 0; d < devices_; ++d) start_[DeviceQIndex(d)] = q[d];
  for (int c = 0; c < conns_; ++c) {
    const Link& l = links_[c];
    const Complex xa(start_[VoltageIndex(l.a)], start_[VoltageIndex(l.a) + 1]);
    const Complex xb =
        l.b >= 0 ? Complex(start_[VoltageIndex(l.b)], start_[VoltageIndex(l.b) + 1]) : Complex(0.0);
    const Complex u = xa - xb;
    const double w = std::norm(u);
    double p, q_law, dummy1, dummy2;
    Law(l.p, l.alpha, l.kappa, w, &p, &dummy1, &dummy2);
    Law(l.q, l.beta, l.kappa, w, &q_law, &dummy1, &dummy2);
    if (l.device >= 0) q_law = -l.share * q[l.device] * q_scale_;
    const Complex i = w > 0.0 ? std::conj(Complex(p, q_law) / u) : Complex(0.0);
    start_[CurrentIndex(c)] = i.real();
    start_[CurrentIndex(c) + 1] = i.imag();
  }
  for (int i = 0; i < positions_; ++i) {
    const int e = VoltageIndex(position_node_[i]);
    const double vm = std::hypot(start_[e], start_[e + 1]);
    start_[MagnitudeIndex(i)] = Clamp(vm, x_lower_[MagnitudeIndex(i)], x_upper_[MagnitudeIndex(i)]);
    if (soft()) {
      start_[OverIndex(i)] = std::max(vm - options_.vmax_pu, 0.0);
      start_[UnderIndex(i)] = std::max(options_.vmin_pu - vm, 0.0);
    }
  }
}

std::vector<double> MultiphaseOpf::PerturbedPoint(std::uint64_t seed) const {
  std::vector<double> x = Start();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 2 * nodes_; ++k) x[k] += 0.02 * u(rng);
  for (int c = 0; c < 2 * conns_; ++c) x[CurrentIndex(0) + c] *= 1.0 + 0.05 * u(rng);
  for (int d = 0; d < devices_; ++d) {
    const double lo = x_lower_[DeviceQIndex(d)], hi = x_upper_[DeviceQIndex(d)];
    x[DeviceQIndex(d)] = lo + (hi - lo) * 0.5 * (1.0 + u(rng));
  }
  for (int i = 0; i < positions_; ++i) {
    x[MagnitudeIndex(i)] = 1.0 + 0.04 * u(rng);
    if (soft()) {
      x[OverIndex(i)] = 0.01 * (1.0 + u(rng));
      x[UnderIndex(i)] = 0.01 * (1.0 + u(rng));
    }
  }
  return x;
}

double MultiphaseOpf::LossMw(const double* x) const {
  double f = 0.0;
  for (const Term& t : objective_) f += t.v * x[t.r] * x[t.c];
  return f;
}

double MultiphaseOpf::Objective(const double* x) const {
  double f = LossMw(x);
  if (soft()) {
    double s = 0.0;
    for (int i = 0; i < positions_; ++i) s += x[OverIndex(i)] + x[UnderIndex(i)];
    f += options_.cv * s;
  }
  return f;
}

void MultiphaseOpf::Gradient(const double* x, double* grad) const {
  std::fill(grad, grad + num_vars_, 0.0);
  for (const Term& t : objective_) {
    grad[t.r] += t.v * x[t.c];
    grad[t.c] += t.v * x[t.r];
  }
  if (soft()) {
    for (int i = 0; i < positions_; ++i) {
      grad[OverIndex(i)] = options_.cv;
      grad[UnderIndex(i)] = options_.cv;
    }
  }
}

void MultiphaseOpf::Constraints(const double* x, double* g) const {
  std::fill(g, g + num_cons_, 0.0);
  for (const std::vector<grid::MultiphaseEquations::Entry>* part : {&eq_.y_network, &eq_.y_source}) {
    for (const grid::MultiphaseEquations::Entry& y : *part) {
      const double e = x[VoltageIndex(y.col)], f = x[VoltageIndex(y.col) + 1];
      g[BalanceRow(y.row)] += y.y.real() * e - y.y.imag() * f;
      g[BalanceRow(y.row) + 1] += y.y.imag() * e + y.y.real() * f;
    }
  }
  for (int c = 0; c < conns_; ++c) {
    const Link& l = links_[c];
    const double ir = x[CurrentIndex(c)], ii = x[CurrentIndex(c) + 1];
    g[BalanceRow(l.a)] += ir;
    g[BalanceRow(l.a) + 1] += ii;
    if (l.b >= 0) {
      g[BalanceRow(l.b)] -= ir;
      g[BalanceRow(l.b) + 1] -= ii;
    }
    const ConnectionAt at = At(l, x);
    const double ur = at.ur, ui = at.ui, p = at.p;
    double q = at.q;
    if (l.device >= 0) q = -l.share * q_scale_ * x[DeviceQIndex(l.device)];
    g[ConnectionRow(c)] = ur * ir + ui * ii - p;
    g[ConnectionRow(c) + 1] = ui * ir - ur * ii - q;
  }
  for (int t = 0; t < ties_; ++t) {
    const grid::MultiphaseEquations::Tie& tie = eq_.ties[t];
    for (int part = 0; part < 2; ++part) {
      g[BalanceRow(tie.a) + part] += x[TieIndex(t) + part];
      g[BalanceRow(tie.b) + part] -= x[TieIndex(t) + part];
      g[TieRow(t) + part] = x[VoltageIndex(tie.a) + part] - x[VoltageIndex(tie.b) + part];
    }
  }
  for (int i = 0; i < positions_; ++i) {
    const int e = VoltageIndex(position_node_[i]);
    const double vm = x[MagnitudeIndex(i)];
    g[MagnitudeRow(i)] = x[e] * x[e] + x[e + 1] * x[e + 1] - vm * vm;
    if (soft()) {
      g[soft_row0_ + 2 * i] = vm - x[OverIndex(i)];
      g[soft_row0_ + 2 * i + 1] = vm + x[UnderIndex(i)];
    }
  }
}

void MultiphaseOpf::JacobianValues(const double* x, double* values) const {
  std::copy(jac_const_.begin(), jac_const_.end(), values);
  for (int c = 0; c < conns_; ++c) {
    const Link& l = links_[c];
    const double ir = x[CurrentIndex(c)], ii = x[CurrentIndex(c) + 1];
    const ConnectionAt at = At(l, x);
    const double ur = at.ur, ui = at.ui, dp = at.dp, dq = at.dq;
    // d/d(ur, ui, ir, ii) of the P row and the Q row.
    const double p_row[4] = {ir - 2.0 * dp * ur, ii - 2.0 * dp * ui, ur, ui};
    const double q_row[4] = {-ii - 2.0 * dq * ur, ir - 2.0 * dq * ui, ui, -ur};
    for (int row = 0; row < 2; ++row) {
      const double* d = row == 0 ? p_row : q_row;
      const int* slots = &l.jac[6 * row];
      values[slots[0]] = d[0];
      values[slots[1]] = d[1];
      if (slots[2] >= 0) {
        values[slots[2]] = -d[0];
        values[slots[3]] = -d[1];
      }
      values[slots[4]] = d[2];
      values[slots[5]] = d[3];
    }
  }
  for (int i = 0; i < positions_; ++i) {
    const int e = VoltageIndex(position_node_[i]);
    values[mag_jac_[3 * i]] = 2.0 * x[e];
    values[mag_jac_[3 * i + 1]] = 2.0 * x[e + 1];
    values[mag_jac_[3 * i + 2]] = -2.0 * x[MagnitudeIndex(i)];
  }
}

void MultiphaseOpf::HessianValues(const double* x, double obj_factor, const double* lambda,
                                  double* values) const {
  for (size_t s = 0; s < hess_objective_.size(); ++s) values[s] = obj_factor * hess_objective_[s];
  for (int c = 0; c < conns_; ++c) {
    const Link& l = links_[c];
    const double lp = lambda[ConnectionRow(c)], lq = lambda[ConnectionRow(c) + 1];
    // Bilinear terms: P row ur ir + ui ii, Q row ui ir - ur ii, with u = x_a - x_b.
    const double cross[8] = {lp, lp, -lp, -lp, lq, -lq, -lq, lq};
    for (int k = 0; k < 8; ++k) {
      if (l.hess_cross[k] >= 0) values[l.hess_cross[k]] += cross[k];
    }
    if (l.alpha == 0.0 && l.beta == 0.0) continue;
    const ConnectionAt at = At(l, x);
    const double ur = at.ur, ui = at.ui, dp = at.dp, ddp = at.ddp, dq = at.dq, ddq = at.ddq;
    // -lp p(w) - lq q(w): second derivatives in (ur, ui).
    const double d1 = lp * dp + lq * dq, d2 = lp * ddp + lq * ddq;
    const double h[2][2] = {{-(4.0 * d2 * ur * ur + 2.0 * d1), -4.0 * d2 * ur * ui},
                            {-4.0 * d2 * ur * ui, -(4.0 * d2 * ui * ui + 2.0 * d1)}};
    // (e_a, f_a, e_b, f_b) = (+ur, +ui, -ur, -ui) directions.
    for (int s = 0; s < 4; ++s) {
      for (int t = 0; t <= s; ++t) {
        if (l.hess_u[s][t] < 0) continue;
        const double sign = ((s < 2) == (t < 2)) ? 1.0 : -1.0;
        values[l.hess_u[s][t]] += sign * h[s % 2][t % 2];
      }
    }
  }
  for (int i = 0; i < positions_; ++i) {
    const double lm = lambda[MagnitudeRow(i)];
    values[mag_hess_[3 * i]] += 2.0 * lm;
    values[mag_hess_[3 * i + 1]] += 2.0 * lm;
    values[mag_hess_[3 * i + 2]] -= 2.0 * lm;
  }
}

double MultiphaseOpf::ViolationPu(const double* x) const {
  double v = 0.0;
  for (int i = 0; i < positions_; ++i) {
    if (floating_[i]) continue;
    const int e = VoltageIndex(position_node_[i]);
    const double vm = std::hypot(x[e], x[e + 1]);
    v += std::max(vm - options_.vmax_pu, 0.0) + std::max(options_.vmin_pu - vm, 0.0);
  }
  return v;
}

void MultiphaseOpf::SourcePower(const double* x, double* p_mw, double* q_mvar) const {
  // The current into the feeder at a source node: -(Y_source x + source_term).
  std::vector<Complex> into(static_cast<size_t>(nodes_), Complex(0.0));
  std::vector<char> source(static_cast<size_t>(nodes_), 0);
  for (const grid::MultiphaseEquations::Entry& y : eq_.y_source) {
    into[y.row] -= y.y * Complex(x[VoltageIndex(y.col)], x[VoltageIndex(y.col) + 1]);
    source[y.row] = 1;
  }
  Complex s(0.0);
  for (int k = 0; k < nodes_; ++k) {
    if (!source[k]) continue;
    into[k] -= eq_.source_term[k];
    s += Complex(x[VoltageIndex(k)], x[VoltageIndex(k) + 1]) * std::conj(into[k]);
  }
  *p_mw = s.real() * base_mw_;
  *q_mvar = s.imag() * base_mw_;
}

void MultiphaseOpf::Describe(const double* x, OpfSummary& out) const {
  out.objective = Objective(x);
  out.loss_mw = LossMw(x);
  out.violation_pu = ViolationPu(x);
  out.vm_pu.resize(positions_);
  out.va_rad.resize(positions_);
  for (int i = 0; i < positions_; ++i) {
    const int e = VoltageIndex(position_node_[i]);
    out.vm_pu[i] = std::hypot(x[e], x[e + 1]);
    out.va_rad[i] = std::atan2(x[e + 1], x[e]);
  }
  out.vmin_pu = positions_ > 0 ? out.vm_pu.minCoeff() : 0.0;
  out.vmax_pu = positions_ > 0 ? out.vm_pu.maxCoeff() : 0.0;
  out.q_mvar.assign(x + q_index0_, x + q_index0_ + devices_);
  SourcePower(x, &out.slack_p_mw, &out.slack_q_mvar);
}

}  // namespace vvc::opf
