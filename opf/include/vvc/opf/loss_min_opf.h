// The loss-minimising AC optimal power flow of a distribution feeder, as a
// plain nonlinear program (Ipopt's hs071 model, opf_problem.h): variables and
// their bounds, objective, constraints, exact first and second derivatives
// and their sparsity. It knows nothing of Ipopt; ipopt_solver.h hands it to Ipopt.
//
// Formulation (all powers in per unit on base_mva, angles in radians):
//   variables  x = [va (non-slack buses), vm (non-slack buses),
//                   q (one per device), pg, qg (slack generation),
//                   soft mode only: s_over, s_under (one each per non-slack bus)]
//   minimise   f(x) = base_mva * (pg + sum_i p_fixed_i)  [+ cv * sum(s_over + s_under)]
//   subject to P_i(V) - p_fixed_i - [i slack] pg = 0                     (every bus)
//              Q_i(V) - q_fixed_i - sum_{d at i} q_d - [i slack] qg = 0   (every bus)
//              hard: vmin <= vm_i <= vmax (bounds);
//              soft: vm_i - s_over_i <= vmax, vm_i + s_under_i >= vmin, s >= 0
//              q_min_d <= q_d <= q_max_d
// with P_i + jQ_i = V_i conj(sum_k Y_ik V_k) from grid::BuildAdmittance and
// p_fixed, q_fixed the net fixed injections (minus loads, plus device active
// power and non-slack generators). At a feasible point f equals sum_i P_i(V),
// the total active loss in MW (series loss plus any shunt conductance, the
// paper's r_p = -sum_i P_i), which is MATPOWER's "minimise the slack injection".
//
// Why polar coordinates: the voltage limits, the quantity the problem is about,
// are plain bounds on vm (rectangular coordinates would need the nonlinear
// constraints e^2 + f^2 in [vmin^2, vmax^2]); the slack's fixed magnitude and
// angle simply drop out of the variables; the angles of a radial feeder are
// small, so the trigonometric terms are well conditioned; and MATPOWER, whose
// optima are the tests' oracle, uses the same form.
//
// Buses: the slack keeps its set-point (Bus::vm_pu, Bus::va_deg); PV buses are
// treated as PQ buses whose generators inject their fixed pg/qg (voltage
// set-points of PV buses are not enforced); isolated buses are rejected.
// In soft mode vm is only bounded to [kSoftVmMinPu, kSoftVmMaxPu].
//
// Thread-safety: const methods may be called concurrently; UpdateInjections
// must not run concurrently with anything else on the same object.
#pragma once

#include <Eigen/Sparse>
#include <complex>
#include <vector>

#include "vvc/grid/network.h"
#include "vvc/opf/opf_problem.h"
#include "vvc/opf/options.h"

namespace vvc::opf {

inline constexpr double kSoftVmMinPu = 0.5;
inline constexpr double kSoftVmMaxPu = 1.5;

class LossMinOpf final : public OpfProblem {
 public:
  // Throws core::InputError if the network is invalid (grid::ValidateNetwork)
  // or the options are (OpfOptions::Validate).
  LossMinOpf(const grid::Network& network, const OpfOptions& options);

  // Takes the loads, device active powers and generator injections of
  // `network`, which must have the same structure (buses, branches, devices)
  // as the one this object was built from (checked: InputError otherwise).
  void UpdateInjections(const grid::Network& network) override;
  // True when `network` differs from the built one only in loads, device
  // active/reactive set-points and generator outputs.
  bool SameStructure(const grid::Network& network) const override;

  const OpfOptions& options() const override { return options_; }
  const grid::Network& network() const { return network_; }

  // ---- dimensions and layout ----
  int NumVariables() const override { return num_vars_; }
  int NumConstraints() const override { return num_cons_; }
  int NumJacobianNonzeros() const override { return static_cast<int>(jac_row_.size()); }
  int NumHessianNonzeros() const override { return static_cast<int>(hess_row_.size()); }
  // The balance rows are nonlinear, the soft-mode limit rows linear.
  bool IsLinearConstraint(int row) const override { return row >= 2 * n_; }
  // Index into x, or -1 when the bus has no such variable (slack, isolated).
  int VaIndex(int bus) const { return va_index_[bus]; }
  int VmIndex(int bus) const { return vm_index_[bus]; }
  int DeviceQIndex(int device) const { return q_index0_ + device; }
  int SlackPIndex() const { return pg_index_; }
  int SlackQIndex() const { return pg_index_ + 1; }
  // Soft mode only (-1 otherwise or for buses without a vm variable).
  int OverIndex(int bus) const { return over_index_[bus]; }
  int UnderIndex(int bus) const { return under_index_[bus]; }
  // Constraint rows: P balance of bus i is row i, Q balance row n + i.
  int PRow(int bus) const { return bus; }
  int QRow(int bus) const { return n_ + bus; }

  // ---- bounds and start ----
  const std::vector<double>& VariableLower() const override { return x_lower_; }
  const std::vector<double>& VariableUpper() const override { return x_upper_; }
  const std::vector<double>& ConstraintLower() const override { return g_lower_; }
  const std::vector<double>& ConstraintUpper() const override { return g_upper_; }
  // A cold starting point: flat voltages (clamped into the bounds), device Q
  // at the network's set-points (clamped), slack covering the fixed balance.
  std::vector<double> StartingPoint() const override;
  // The cold start with each angle moved by up to 0.05 rad and each magnitude
  // set in 1 +- 0.04 (away from the flat profile, where every sine vanishes).
  std::vector<double> PerturbedPoint(std::uint64_t seed) const override;

  // ---- functions and derivatives (x has NumVariables() entries) ----
  double Objective(const double* x) const override;
  void Gradient(const double* x, double* grad) const override;  // NumVariables() entries
  void Constraints(const double* x, double* g) const override;  // NumConstraints() entries
  // Jacobian in triplet form: (JacobianRows()[e], JacobianCols()[e]) holds values[e].
  const std::vector<int>& JacobianRows() const override { return jac_row_; }
  const std::vector<int>& JacobianCols() const override { return jac_col_; }
  void JacobianValues(const double* x, double* values) const override;
  // Hessian of the Lagrangian obj_factor * f + sum_j lambda_j g_j, lower
  // triangle (row >= col) in triplet form without duplicates.
  const std::vector<int>& HessianRows() const override { return hess_row_; }
  const std::vector<int>& HessianCols() const override { return hess_col_; }
  void HessianValues(const double* x, double obj_factor, const double* lambda, double* values) const override;

  // ---- interpretation of a point ----
  // Voltages of every bus (fixed buses at their set-points).
  void Voltages(const double* x, Eigen::VectorXd& vm_pu, Eigen::VectorXd& va_rad) const;
  std::vector<double> DeviceQMvar(const double* x) const;
  // Total series loss in MW at the voltages of x (sum of the calculated bus
  // injections minus shunt conductance consumption, as grid::PowerFlow).
  double LossMw(const double* x) const;
  // sum over all buses of max(vm - vmax, 0) + max(vmin - vm, 0), pu.
  double ViolationPu(const double* x) const;
  // Fills the physical fields of a summary from x (not status, timing or point).
  void Describe(const double* x, OpfSummary& summary) const override;

 private:
  struct YEntry {
    int i = 0, k = 0;  // row bus i, column bus k of Ybus
    double g = 0.0, b = 0.0;
    // Jacobian positions of d/d(va_k), d/d(vm_k) in rows P_i and Q_i (-1 if fixed).
    int jp_va = -1, jp_vm = -1, jq_va = -1, jq_vm = -1;
    // Hessian positions (off-diagonal entries only): (va_i,va_i), (va_k,va_k),
    // (va_i,va_k), (va_i,vm_i), (va_i,vm_k), (va_k,vm_i), (va_k,vm_k), (vm_i,vm_k);
    // diagonal entries: (vm_i,vm_i) in h[0].
    int h[8] = {-1, -1, -1, -1, -1, -1, -1, -1};
  };

  void Build();
  void FillInjections(const grid::Network& network);
  // vm, va of every bus from x.
  void BusVoltages(const double* x, double* vm, double* va) const;

  grid::Network network_;
  OpfOptions options_;
  int n_ = 0, slack_ = 0, num_devices_ = 0;
  int num_vars_ = 0, num_cons_ = 0;
  int q_index0_ = 0, pg_index_ = 0;
  double base_mva_ = 1.0;
  std::vector<int> va_index_, vm_index_, over_index_, under_index_;
  std::vector<int> diag_entry_;  // index into y_ of Ybus entry (i, i)
  std::vector<double> vm_fixed_, va_fixed_;
  std::vector<double> p_fixed_, q_fixed_;
  double p_fixed_sum_ = 0.0;
  std::vector<YEntry> y_;
  std::vector<double> x_lower_, x_upper_, g_lower_, g_upper_;
  std::vector<int> jac_row_, jac_col_;
  std::vector<double> jac_const_;  // values of the constant (linear) entries
  std::vector<int> hess_row_, hess_col_;
};

}  // namespace vvc::opf
