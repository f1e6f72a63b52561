// AC power flow: Newton-Raphson in polar form with a sparse Jacobian solved by
// SuiteSparse KLU.
//
// The Jacobian's sparsity pattern and KLU's symbolic analysis are built once
// per network (topology); each iteration only refills the values in the fixed
// pattern and refactors. Each Solve warm-starts from the previous converged
// solution (unless disabled); after a failed solve the next one starts flat.
//
// A diverging case is a status, never an exception or an abort.
// Thread-safety: a PowerFlow is used by one thread at a time; give each thread
// its own instance (construction is cheap: microseconds for these feeders).
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "vvc/grid/admittance.h"
#include "vvc/grid/network.h"

namespace vvc::grid {

enum class PowerFlowStatus {
  kConverged,
  kMaxIterations,  // mismatch still above tolerance after max_iterations
  kSingular,       // the Jacobian became singular
  kNonFinite,      // NaN or Inf in the iterate (or in the inputs)
  kDiverged,       // mismatch or voltages left any plausible range
};
const char* ToString(PowerFlowStatus status);

struct PowerFlowOptions {
  double tolerance_pu = 1e-10;  // on the largest P/Q mismatch, per unit
  int max_iterations = 20;
  bool warm_start = true;
  bool compute_branch_flows = true;
  // Iteration stops as kDiverged when the mismatch exceeds this (pu) or a
  // voltage magnitude leaves (0, divergence_vm_pu).
  double divergence_mismatch_pu = 1e8;
  double divergence_vm_pu = 10.0;

  // Throws core::InputError naming the bad field.
  void Validate() const;

  // The options of a run's repeated solves (the environment's, the safety
  // layer's): tolerance 1e-8 pu, warm start, no branch flows.
  static PowerFlowOptions Stepping();
};

struct BranchFlow {
  double p_from_mw = 0.0, q_from_mvar = 0.0;
  double p_to_mw = 0.0, q_to_mvar = 0.0;
  double loss_mw = 0.0;
};

struct PowerFlowResult {
  PowerFlowStatus status = PowerFlowStatus::kNonFinite;
  int iterations = 0;            // Newton updates performed
  double max_mismatch_pu = 0.0;  // at the returned iterate
  Eigen::VectorXd vm_pu;         // per bus
  Eigen::VectorXd va_rad;        // per bus
  Eigen::VectorXd p_mw;          // calculated net injection per bus (slack included)
  Eigen::VectorXd q_mvar;
  double loss_mw = 0.0;  // total branch (series) loss
  double vmin_pu = 0.0, vmax_pu = 0.0;
  std::vector<BranchFlow> branch_flows;  // per network branch; zero when open

  bool converged() const { return status == PowerFlowStatus::kConverged; }
};

// Specified net injections per bus in per unit (generation minus load):
// loads, non-slack in-service generators and the network's devices
// (Device::p_mw, Device::q_mvar).
struct BusInjections {
  Eigen::VectorXd p_pu;
  Eigen::VectorXd q_pu;
};
BusInjections SpecifiedInjections(const Network& network);

class PowerFlow {
 public:
  explicit PowerFlow(const Network& network, const PowerFlowOptions& options = {});
  ~PowerFlow();
  PowerFlow(PowerFlow&&) noexcept;
  PowerFlow& operator=(PowerFlow&&) noexcept;

  // Solves with the network's own injections.
  const PowerFlowResult& Solve();
  // Solves with the given specified injections (pu, one per bus; the slack's
  // and the PV buses' Q entries are ignored). The reference stays valid until
  // the next Solve.
  const PowerFlowResult& Solve(const Eigen::VectorXd& p_spec_pu, const Eigen::VectorXd& q_spec_pu);

  // The next Solve starts from a flat profile.
  void ResetToFlatStart();

  // The point the next Solve starts from (for checkpoints): the last
  // converged voltages, or valid = false when the next Solve starts flat.
  struct WarmStart {
    bool valid = false;
    Eigen::VectorXd vm_pu, va_rad;
  };
  WarmStart GetWarmStart() const;
  // Throws core::InputError if the vectors do not have one entry per bus.
  void SetWarmStart(const WarmStart& start);

  // For tests and diagnostics: the mismatch F(x) = S_calc - S_spec restricted
  // to the Newton rows ([P at PV and PQ buses; Q at PQ buses]) and its
  // Jacobian dF/dx, x = [angles of PV and PQ buses; magnitudes of PQ buses],
  // evaluated at the given voltages.
  Eigen::VectorXd Mismatch(const Eigen::VectorXd& vm_pu, const Eigen::VectorXd& va_rad,
                           const Eigen::VectorXd& p_spec_pu, const Eigen::VectorXd& q_spec_pu);
  Eigen::MatrixXd DenseJacobian(const Eigen::VectorXd& vm_pu, const Eigen::VectorXd& va_rad);
  // The same Jacobian in compressed sparse columns (the pattern Newton uses).
  struct SparseMatrix {
    int n = 0;                          // UnknownCount() rows and columns
    std::vector<int> col_ptr, row_idx;  // CSC: n + 1 column starts, a row per entry
    std::vector<double> values;
  };
  SparseMatrix SparseJacobian(const Eigen::VectorXd& vm_pu, const Eigen::VectorXd& va_rad);
  int UnknownCount() const;

  const Network& network() const;
  const Admittance& admittance() const;
  const PowerFlowOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vvc::grid
