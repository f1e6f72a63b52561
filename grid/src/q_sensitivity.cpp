#include "q_sensitivity.h"

namespace vvc::grid::detail {

UnknownIndex IndexUnknowns(const Network& net) {
  UnknownIndex index;
  const int n = net.BusCount();
  index.ang_pos.assign(n, -1);
  index.mag_pos.assign(n, -1);
  int k = 0;
  for (int i = 0; i < n; ++i) {
    if (net.buses[i].type == BusType::kPV || net.buses[i].type == BusType::kPQ) index.ang_pos[i] = k++;
  }
  for (int i = 0; i < n; ++i) {
    if (net.buses[i].type == BusType::kPQ) index.mag_pos[i] = k++;
  }
  index.count = k;
  return index;
}

bool SolveQSensitivity(PowerFlow& pf, SparseLu& lu, const UnknownIndex& index, const Eigen::VectorXd& vm_pu,
                       const Eigen::VectorXd& va_rad, Eigen::MatrixXd& dx_dq) {
  const Network& net = pf.network();
  if (index.count != pf.UnknownCount()) return false;
  const PowerFlow::SparseMatrix jac = pf.SparseJacobian(vm_pu, va_rad);
  if (!lu.analysed() && lu.Analyze(jac.n, jac.col_ptr, jac.row_idx) != LuStatus::kOk) return false;
  if (lu.Factor(jac.values.data()) != LuStatus::kOk) return false;
  dx_dq.setZero(index.count, net.DeviceCount());
  for (int d = 0; d < net.DeviceCount(); ++d) {
    const int row = index.mag_pos[net.devices[d].bus];
    if (row >= 0) dx_dq(row, d) = 1.0;  // a device at the slack or a PV bus moves nothing
  }
  if (lu.Solve(dx_dq.data(), net.DeviceCount()) != LuStatus::kOk) return false;
  return dx_dq.allFinite();
}

}  // namespace vvc::grid::detail
