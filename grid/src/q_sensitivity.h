// The sensitivity of the power flow's Newton unknowns to each device's
// reactive injection at a solution: dx/dq = J^-1 e_(Q row of the device's
// bus), one sparse LU of the Jacobian (KLU, as Newton's) and one solve per
// device, O(nonzeros) each. Private to the grid library: the environment's
// warm-start predictor and the safety layer's voltage sensitivity.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "vvc/grid/network.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/sparse_lu.h"

namespace vvc::grid::detail {

// Where each bus's angle and magnitude sit among the Newton unknowns, as
// PowerFlow documents them: angles of PV and PQ buses, then magnitudes of
// PQ buses, each in bus order; -1 where a bus has none.
struct UnknownIndex {
  std::vector<int> ang_pos, mag_pos;
  int count = 0;
};
UnknownIndex IndexUnknowns(const Network& net);

// Fills dx_dq (unknowns x devices, per unit of injected Q) at the solution
// (vm, va) of `pf`'s network. `lu` keeps its analysis between calls on the
// same network. False when the Jacobian is singular or a result is not
// finite.
bool SolveQSensitivity(PowerFlow& pf, SparseLu& lu, const UnknownIndex& index, const Eigen::VectorXd& vm_pu,
                       const Eigen::VectorXd& va_rad, Eigen::MatrixXd& dx_dq);

}  // namespace vvc::grid::detail
