// A small dense quadratic program with a diagonal Hessian, solved exactly by
// the dual active-set method of Goldfarb and Idnani ("A numerically stable
// dual method for solving strictly convex quadratic programs", Math.
// Programming 27, 1983; the method of quadprog):
//
//   minimise  1/2 sum_i h_i x_i^2 + sum_i g_i x_i
//   subject to  lower_i <= x_i <= upper_i            (the box; +-inf: none)
//               rows_j . x >= rhs_j                  (general inequalities)
//
// Why this method: the safety layer's projections have tens to hundreds of
// variables, up to thousands of inequalities of which few are active, and a
// start (the unconstrained minimiser, the proposed action) that is usually
// feasible or nearly. A dual method starts there, adds only the violated
// constraints, ends exactly at the optimum (no tolerance on the objective as
// in ADMM or interior points) and says when the constraints cannot be met
// together. Debian packages no QP solver but Ipopt, which is not thread-safe
// here (sequential MUMPS) while environments step on every core.
//
// Thread-safety: a free function on its arguments. Allocates.
#pragma once

#include <Eigen/Dense>

namespace vvc::grid {

struct DiagonalQp {
  Eigen::VectorXd hessian_diag;  // h, all > 0 and finite
  Eigen::VectorXd gradient;      // g
  Eigen::VectorXd lower, upper;  // the box, lower <= upper
  Eigen::MatrixXd rows;          // one inequality per row (columns: variables)
  Eigen::VectorXd rhs;           // one per row
};

enum class QpStatus {
  kOptimal,
  kInfeasible,      // no x meets every constraint (to the tolerance)
  kIterationLimit,  // numerical trouble: the iterate is returned, not optimal
};
const char* ToString(QpStatus status);

struct QpOptions {
  // A constraint counts as met when violated by at most this, relative to the
  // norm of its normal (the box: absolute).
  double feasibility_tolerance = 1e-10;
  int max_iterations = 0;  // 0: 10 x (variables + constraints)
};

struct QpResult {
  QpStatus status = QpStatus::kIterationLimit;
  Eigen::VectorXd x;
  // Lagrange multipliers (>= 0) of the general rows and of the box (lower:
  // positive, upper: negative), zero where inactive: with them
  // h .* x + g = rows^T row_multipliers + box_multipliers.
  Eigen::VectorXd row_multipliers, box_multipliers;
  int iterations = 0;  // constraints added or dropped
};

// Throws core::InputError when the sizes do not fit or h is not positive.
QpResult SolveDiagonalQp(const DiagonalQp& qp, const QpOptions& options = {});

}  // namespace vvc::grid
