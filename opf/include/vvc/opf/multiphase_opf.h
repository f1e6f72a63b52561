// The loss-minimising AC OPF of a three-phase feeder (the Network view of
// grid/three_phase.h) in phase coordinates, as a plain nonlinear program
// (opf_problem.h). It knows nothing of Ipopt; ipopt_solver.h hands it to Ipopt.
//
// Formulation, on the equations of the feeder's own multiphase power flow
// (grid::MultiphaseEquations: voltages per unit of each node's base,
// currents per unit of its base current, powers per unit of base_va):
//   variables  x = [e_k, f_k        every node k: Re, Im of its voltage,
//                   ir_c, ii_c      every connection c of a load or device
//                                   (grid::MultiphasePowerFlow::Connections):
//                                   the current it draws from its node a to b,
//                   tr_t, ti_t      every tie t (a switch: a line below 1e-5
//                                   per unit, grid::MultiphaseEquations): the
//                                   current it carries from a to b,
//                   q_d             every device, MVAr (the action),
//                   vm_i            every position i of the view (its phase
//                                   nodes): the magnitude of its node,
//                   soft mode only: s_over_i, s_under_i]
//   minimise   f = base_mw * (Re(x^H Y_network x) + sum_t r_t |t_t|^2)
//                  [+ cv * sum_i (s_over_i + s_under_i)]
//   subject to every node's current balance (linear, 2 rows a node):
//                (Y_network + Y_source) x + source_term + sum_c (+-) i_c + sum_t (+-) t_t = 0
//              every tie's ends at one voltage (linear, 2 rows a tie): x_a = x_b
//              every connection's power (2 rows a connection):
//                (x_a - x_b) conj(i_c) = s_c, with s_c a load's law
//                p0 m (kappa |u|^2)^(alpha/2) + j q0 m (kappa |u|^2)^(beta/2)
//                at the step's multiplier m, or a device's -share (p_d + j q_d)
//              vm_i^2 = e_k^2 + f_k^2 for the node k of position i (1 row each)
//              hard: vmin <= vm_i <= vmax (bounds);
//              soft: vm_i - s_over_i <= vmax, vm_i + s_under_i >= vmin, s >= 0,
//                    vm_i in [kSoftVmMinPu, kSoftVmMaxPu]
//              q_min_d <= q_d <= q_max_d
// At a feasible point the elements' loss Re(x^H Y_network x) plus the
// switches' (each conductor's own resistance; a switch's mutual terms are
// 0 when its r0 = r1, as OpenDSS's) is the feeder's loss as the environment
// counts it (to the switches' voltage drop, 1e-8 pu, which the ties leave out) (the source's power at
// its terminal minus what the loads draw and the devices give;
// MultiphaseResult::loss_kw), so the soft optimum maximises the
// environment's reward -loss - cv * violation.
//
// Why rectangular coordinates with the connection currents as variables:
// the current balance is linear (a constant Jacobian), a delta connection is
// the same pair of bilinear rows as a wye one, no trigonometry, and the
// objective is a constant quadratic; the magnitudes as variables make the
// limits bounds and the soft violation linear, as in the balanced formulation.
//
// What is fixed: the regulators' taps (at the view's; grid/three_phase.h),
// capacitors, the source's voltage behind its impedance. A load follows its
// model's law at every voltage; the power flow switches a load to a constant
// impedance outside its own [vmin_pu, vmax_pu] (OpenDSS's rule, 0.95-1.05 by
// default), so outside that band the OPF's load differs from the simulated
// one (never inside it, where the optimum of a feasible hard-mode problem is).
//
// Floating nodes: a node whose only ground path is a transformer's
// anti-float reactance (a section behind a delta-delta transformer, IEEE
// 123's 610; driving-point impedance above 1e3 per unit) has a
// line-to-ground voltage its equations determine only to ~1e-2 pu at
// Ipopt's tolerance (the anti-float's 2.5e-8 per unit of admittance is all
// that holds the common mode). Its position's limits are left out of the
// problem (vm free, no slack cost) and out of ViolationPu; the environment
// still measures it, by the power flow's own solution.
//
// A step's values (UpdateInjections, from grid::ApplyScenarioStep on the
// view): each position's load multiplier is its pd_mw over the view's
// nominal pd_mw (qd_mvar where the nominal pd is 0), applied to every load
// connection that draws from that node, as the environment applies the
// scenario's multiplier; a connection from a neutral keeps its nominal
// power; device d gives its p_mw (IB-ERs) and q_d, shared equally over its
// connections. The cold start is the multiphase power flow at the devices'
// set-points (clamped into their bounds).
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "vvc/grid/multiphase.h"
#include "vvc/grid/network.h"
#include "vvc/opf/opf_problem.h"
#include "vvc/opf/options.h"

namespace vvc::opf {

class MultiphaseOpf final : public OpfProblem {
 public:
  // Throws core::InputError for a network that is not a three-phase view,
  // a view whose devices do not match its feeder, a position whose loads'
  // nominal P and Q both sum to 0 while some of them draw power (its
  // multiplier could not be read back), or invalid options.
  MultiphaseOpf(const grid::Network& network, const OpfOptions& options);
  ~MultiphaseOpf() override;

  const OpfOptions& options() const override { return options_; }
  // The same feeder object (Network::three_phase), positions and devices
  // (kind, position, bounds).
  bool SameStructure(const grid::Network& network) const override;
  void UpdateInjections(const grid::Network& network) override;
  const grid::Network& network() const { return network_; }
  const grid::MultiphaseEquations& equations() const { return eq_; }

  // ---- layout ----
  int NumNodes() const { return nodes_; }
  int NumConnections() const { return conns_; }
  int NumPositions() const { return positions_; }
  int VoltageIndex(int node) const { return 2 * node; }  // e; f at + 1
  int NumTies() const { return ties_; }
  int CurrentIndex(int connection) const { return 2 * nodes_ + 2 * connection; }  // ir; ii at + 1
  int TieIndex(int tie) const { return tie_index0_ + 2 * tie; }                   // tr; ti at + 1
  int DeviceQIndex(int device) const { return q_index0_ + device; }
  int MagnitudeIndex(int position) const { return vm_index0_ + position; }
  int OverIndex(int position) const { return soft() ? slack_index0_ + 2 * position : -1; }
  int UnderIndex(int position) const { return soft() ? slack_index0_ + 2 * position + 1 : -1; }
  int BalanceRow(int node) const { return 2 * node; }  // real part; imaginary at + 1
  int ConnectionRow(int connection) const { return 2 * nodes_ + 2 * connection; }  // P; Q at + 1
  int TieRow(int tie) const { return tie_row0_ + 2 * tie; }  // real part; imaginary at + 1
  int MagnitudeRow(int position) const { return mag_row0_ + position; }
  // The power-flow node of a position.
  int PositionNode(int position) const { return position_node_[position]; }
  // A floating position (see above): no limits.
  bool IsFloating(int position) const { return floating_[position] != 0; }

  int NumVariables() const override { return num_vars_; }
  int NumConstraints() const override { return num_cons_; }
  int NumJacobianNonzeros() const override { return static_cast<int>(jac_row_.size()); }
  int NumHessianNonzeros() const override { return static_cast<int>(hess_row_.size()); }
  // The current balance, tie and soft limit rows.
  bool IsLinearConstraint(int row) const override {
    return row < 2 * nodes_ || (row >= tie_row0_ && row < mag_row0_) || row >= soft_row0_;
  }

  const std::vector<double>& VariableLower() const override { return x_lower_; }
  const std::vector<double>& VariableUpper() const override { return x_upper_; }
  const std::vector<double>& ConstraintLower() const override { return g_lower_; }
  const std::vector<double>& ConstraintUpper() const override { return g_upper_; }
  // The power flow at the step's set-points, solved when first asked for
  // after UpdateInjections (warm-started solves never ask).
  std::vector<double> StartingPoint() const override { return Start(); }
  // The cold start with every voltage moved by up to 0.02 pu in each part,
  // every current by up to 5 %, magnitudes in 1 +- 0.04 and set-points
  // anywhere within their bounds.
  std::vector<double> PerturbedPoint(std::uint64_t seed) const override;

  double Objective(const double* x) const override;
  void Gradient(const double* x, double* grad) const override;
  void Constraints(const double* x, double* g) const override;
  const std::vector<int>& JacobianRows() const override { return jac_row_; }
  const std::vector<int>& JacobianCols() const override { return jac_col_; }
  void JacobianValues(const double* x, double* values) const override;
  const std::vector<int>& HessianRows() const override { return hess_row_; }
  const std::vector<int>& HessianCols() const override { return hess_col_; }
  void HessianValues(const double* x, double obj_factor, const double* lambda, double* values) const override;

  // ---- interpretation of a point ----
  // The objective's loss part, MW: the feeder's loss at a feasible point.
  double LossMw(const double* x) const;
  // sum over positions but floating ones of max(|V| - vmax, 0) + max(vmin - |V|, 0), pu (|V| from e, f).
  double ViolationPu(const double* x) const;
  // The source's power into the feeder at its terminal, MW and MVAr.
  void SourcePower(const double* x, double* p_mw, double* q_mvar) const;
  // vm_pu / va_rad per position, q per device, the source's power as the
  // slack's; objective, loss and violation.
  void Describe(const double* x, OpfSummary& summary) const override;

 private:
  struct Link {  // a connection of the equations, with its step values
    int a = 0, b = -1;
    int device = -1;            // -1: a load
    int position = -1;          // of node a (-1: a neutral)
    double share = 1.0;         // a device's share of its P and Q
    double p0 = 0.0, q0 = 0.0;  // nominal, per unit (loads)
    double p = 0.0, q = 0.0;    // this step's, per unit at the rated voltage
    double alpha = 0.0, beta = 0.0, kappa = 1.0;
    int jac[12] = {};  // P row: e_a f_a e_b f_b ir ii; Q row: the same (b's -1 when grounded)
    int jac_q = -1;    // Q row, q_d
    // Hessian slots: (e_a, ir), (f_a, ii), (e_b, ir), (f_b, ii), (f_a, ir), (e_a, ii), (f_b, ir), (e_b, ii);
    int hess_cross[8] = {};
    // the u-block for voltage-dependent loads: (s, t) over {e_a, f_a, e_b, f_b}, lower triangle (10 slots)
    int hess_u[4][4] = {};
  };
  struct Term {  // an entry of the objective's x^T M x (scaled)
    int r = 0, c = 0;
    double v = 0.0;
  };

  bool soft() const { return options_.mode == VoltageMode::kSoft; }
  void Build();
  void StepValues(const grid::Network& network);
  // The cold start for the current step values, computed once per step.
  const std::vector<double>& Start() const;
  void ComputeStart() const;
  // P (or Q) of a load's law at w = |u|^2 and its first and second derivatives in w.
  static void Law(double s0, double exponent, double kappa, double w, double* s, double* ds, double* dds);
  // A connection at x: u = x_a - x_b, w = |u|^2, its law's P and Q with
  // their first and second derivatives in w.
  struct ConnectionAt {
    double ur = 0.0, ui = 0.0, w = 0.0;
    double p = 0.0, dp = 0.0, ddp = 0.0, q = 0.0, dq = 0.0, ddq = 0.0;
  };
  ConnectionAt At(const Link& l, const double* x) const;

  grid::Network network_;
  OpfOptions options_;
  std::unique_ptr<grid::MultiphasePowerFlow> pf_;  // the cold start's (Start() const uses it)
  grid::MultiphaseEquations eq_;
  int nodes_ = 0, conns_ = 0, ties_ = 0, devices_ = 0, positions_ = 0;
  int tie_index0_ = 0, q_index0_ = 0, vm_index0_ = 0, slack_index0_ = 0;
  int tie_row0_ = 0, mag_row0_ = 0, soft_row0_ = 0;
  int num_vars_ = 0, num_cons_ = 0;
  double base_mw_ = 1.0;
  double q_scale_ = 1.0;  // per unit of base_va per MVAr
  std::vector<int> position_node_;
  std::vector<int> node_position_;               // -1: not a position
  std::vector<char> floating_;                   // per position
  std::vector<double> nominal_pd_, nominal_qd_;  // per position, MW / MVAr (the view's)
  std::vector<int> device_kind_iber_;
  std::vector<Link> links_;
  std::vector<Term> objective_;
  std::vector<double> x_lower_, x_upper_, g_lower_, g_upper_;
  std::vector<int> jac_row_, jac_col_;
  std::vector<double> jac_const_;
  std::vector<int> mag_jac_;  // 3 per position: e, f, vm
  std::vector<int> hess_row_, hess_col_;
  std::vector<double> hess_objective_;  // the objective's constant Hessian (obj_factor 1)
  std::vector<int> mag_hess_;           // 3 per position: (e, e), (f, f), (vm, vm)
  // Computed lazily by Start(): a formulation belongs to one solver (one
  // thread), as Ipopt's MUMPS allows one solve at a time.
  mutable std::vector<double> start_;
  mutable bool start_stale_ = true;
};

}  // namespace vvc::opf
