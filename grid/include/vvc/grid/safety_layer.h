// The safety layer: hard voltage limits for any controller. Given the
// operating point a decision is taken at (the loads and generation the action
// will meet), it maps a proposed set of device set-points to the nearest one
// whose voltages, by the exact power flow, lie in [v_min, v_max].
//
// How:
//  1. The proposal, clipped to the device bounds, is solved with the true
//     power flow. In band: returned as it is (status kSafe).
//  2. Otherwise the voltages are linearised at the last solved action a_l:
//     V(a) ~ V(a_l) + S (a - a_l), S = dV/dQ from the power flow's own
//     Jacobian (one sparse LU, one solve per device), and the QP
//         minimise  sum_d ((a_d - p_d) / h_d)^2,  h_d = (q_max_d - q_min_d) / 2
//         s.t.      v_min + margin <= V(a_l) + S (a - a_l) <= v_max - margin,
//                   q_min <= a <= q_max
//     is solved exactly (dense_qp.h; only the buses whose linearised voltage
//     can leave the band within the bounds get rows). The norm is the
//     Euclidean one in the learner's normalised action space ([-1, 1] per
//     device): a move is measured against each device's range, so a small SVC
//     is not moved as freely as a large IB-ER; for equal ranges it is the
//     Euclidean distance in MVAr.
//  3. The QP's answer is solved with the true power flow; out of band, the
//     voltages are linearised there and step 2 is repeated from the same
//     proposal, at most max_linearisations times in all.
//  4. When no action within the bounds holds the linearised band, the QP is
//     relaxed by a common slack t on every voltage row and minimises t first
//     (then, with weight 1e-8, the distance): the least-violating action,
//     status kInfeasible. When the linearisations are used up, the action with
//     the smallest true excursion seen is returned, status kUnresolved.
// The layer never throws on a numerical outcome and never loops: at most
// 1 + max_linearisations power flows (plus one at zero set-points when the
// proposal's own power flow fails).
//
// Thread-safety: one thread per SafetyLayer (it owns a power flow); give each
// environment its own. Cost: one power flow when the proposal is safe;
// otherwise per linearisation one Jacobian factorisation, one solve per
// device, a QP over the devices and one power flow. Allocates only then.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "vvc/grid/network.h"
#include "vvc/grid/powerflow.h"

namespace vvc::grid {

struct SafetyLayerOptions {
  double v_min_pu = 0.95;
  double v_max_pu = 1.05;
  // The linearised band is narrowed by this on both sides, so that the
  // linearisation's error rarely takes the true voltage out (pu).
  double margin_pu = 0.001;
  // A true voltage counts as in band when outside by at most this (pu):
  // EnvironmentOptions::violation_tolerance_pu, the band's own tolerance.
  double tolerance_pu = 1e-6;
  int max_linearisations = 4;
  PowerFlowOptions power_flow = DefaultPowerFlowOptions();

  static PowerFlowOptions DefaultPowerFlowOptions();  // 1e-8 pu, warm start, no branch flows
  // Throws core::InputError naming the bad field.
  void Validate() const;
};

enum class SafetyStatus {
  kSafe,             // the proposal (clipped) is in band: unchanged
  kCorrected,        // moved to the nearest action found in band
  kInfeasible,       // no action within the bounds holds the band: the least violating
  kUnresolved,       // linearisations used up: the least violating seen
  kPowerFlowFailed,  // no power flow converged at this operating point: the proposal (clipped)
};
const char* ToString(SafetyStatus status);

struct SafetyReport {
  SafetyStatus status = SafetyStatus::kPowerFlowFailed;
  int power_flows = 0;     // true power flows solved
  int linearisations = 0;  // QPs solved
  // |safe - clipped proposal|, Euclidean, MVAr.
  double correction_mvar = 0.0;
  // Of the returned action by the true power flow (when one converged):
  double violation_pu = 0.0;  // sum over buses of the out-of-band voltage (the reward's r_v)
  double excursion_pu = 0.0;  // the largest out-of-band voltage
  double vmin_pu = 0.0, vmax_pu = 0.0;
  // The proposal's own power flow (the first one solved):
  bool proposal_converged = false;
  double proposal_violation_pu = 0.0;

  bool in_band() const { return status == SafetyStatus::kSafe || status == SafetyStatus::kCorrected; }
};

class SafetyLayer {
 public:
  // The devices and their bounds are the network's. Throws core::InputError
  // for bad options or a network without devices.
  SafetyLayer(const Network& network, const SafetyLayerOptions& options = {});
  ~SafetyLayer();
  SafetyLayer(SafetyLayer&&) noexcept;
  SafetyLayer& operator=(SafetyLayer&&) noexcept;

  // The operating point as measured: each bus's net injection (MW, MVAr;
  // the slack's ignored, as are PV buses' Q) with the devices at
  // applied_mvar (device order). Throws core::InputError on sizes that do
  // not fit or non-finite values.
  void SetMeasuredOperatingPoint(const std::vector<double>& p_mw, const std::vector<double>& q_mvar,
                                 const std::vector<double>& applied_mvar);
  // The operating point as specified injections (pu, one per bus) without
  // the devices' reactive power (their Q columns at 0). Each Project's first
  // power flow starts from `start` (flat when not valid), so its answer
  // depends on its inputs only, not on earlier calls.
  void SetOperatingPoint(const Eigen::VectorXd& p_pu, const Eigen::VectorXd& q_pu_without_devices,
                         const PowerFlow::WarmStart& start = {});

  // Writes the safe set-points (ActionDim() values, MVAr) for the proposal.
  // Throws core::InputError on a non-finite proposal or before an operating
  // point was set; every numerical outcome is a status.
  SafetyReport Project(const double* proposed_mvar, double* safe_mvar);

  int ActionDim() const;
  const SafetyLayerOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vvc::grid
