// Options and results of the loss-minimising AC OPF (shared by the
// formulation, the Ipopt solver and the reference-action cache).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

namespace vvc::opf {

// How the voltage limits [vmin_pu, vmax_pu] of the non-slack buses enter.
//  kHard: as bounds on the voltage magnitudes (the authors' pandapower OPF,
//         MATPOWER's runopf); a point may be infeasible.
//  kSoft: violations are allowed through non-negative slack variables that
//         cost `cv` MW per pu, so the optimum maximises the environment's
//         reward r = -loss_mw - cv * sum(violation_pu); always has a solution.
enum class VoltageMode { kHard, kSoft };
const char* ToString(VoltageMode mode);
// "hard" or "soft"; throws core::InputError naming `what` for anything else.
VoltageMode ParseVoltageMode(const std::string& text, const std::string& what);

struct OpfOptions {
  VoltageMode mode = VoltageMode::kSoft;  // soft is the default for reference actions
  double cv = 50.0;                       // soft mode: MW of objective per pu of violation
  double vmin_pu = 0.95;                  // limits of every bus but the slack
  double vmax_pu = 1.05;
  double tolerance = 1e-8;  // Ipopt's `tol` (scaled KKT error)
  int max_iterations = 200;
  bool warm_start = true;  // OpfSolver: start from the previous optimum of the same structure
  int print_level = 0;     // Ipopt's print_level (0: silent, 5: Ipopt's default log)

  // Throws core::InputError naming the bad field and value.
  void Validate() const;
};

enum class OpfStatus {
  kOptimal,     // Ipopt converged (to the tolerance or to its "acceptable" level)
  kInfeasible,  // Ipopt converged to a point of local infeasibility (hard mode)
  kFailed,      // iteration limit, restoration failure, numerical trouble, ...
};
const char* ToString(OpfStatus status);

// Primal-dual point of a solve, in the formulation's variable and constraint
// order (LossMinOpf); used to warm-start the next solve of the same structure.
struct OpfWarmStart {
  std::vector<double> x;        // primal variables
  std::vector<double> z_lower;  // bound multipliers
  std::vector<double> z_upper;
  std::vector<double> lambda;  // constraint multipliers
  bool empty() const { return x.empty(); }
};

struct OpfSummary {
  OpfStatus status = OpfStatus::kFailed;
  std::string message;        // Ipopt's return status, e.g. "Solve_Succeeded"
  double objective = 0.0;     // MW: loss (+ cv * violation slacks in soft mode)
  double loss_mw = 0.0;       // total series loss at the returned voltages (as grid::PowerFlow)
  double violation_pu = 0.0;  // sum over buses of max(vm - vmax, 0) + max(vmin - vm, 0)
  double vmin_pu = 0.0, vmax_pu = 0.0;
  int iterations = 0;
  double solve_seconds = 0.0;                   // wall time inside Ipopt (lock wait excluded)
  bool warm_started = false;                    // the returned solve started from a previous optimum
  Eigen::VectorXd vm_pu;                        // per bus
  Eigen::VectorXd va_rad;                       // per bus
  std::vector<double> q_mvar;                   // per device, in Network::devices order (IB-ERs, then SVCs)
  double slack_p_mw = 0.0, slack_q_mvar = 0.0;  // slack bus generation
  OpfWarmStart point;                           // the returned primal-dual point

  bool optimal() const { return status == OpfStatus::kOptimal; }
  // reward r = -loss_mw - cv * violation_pu (the environment's reward).
  double Reward(double cv) const { return -loss_mw - cv * violation_pu; }
};

}  // namespace vvc::opf
