// Local Volt-Var controllers: each device sets its reactive power from the
// voltage magnitude at its own bus, with no network model and no
// communication — what many operators have instead of an OPF. Two laws:
//
//  kVoltVar  the IEEE 1547-2018 volt-var curve (clause 5.3.3): piecewise
//            linear through (V1, Q1) .. (V4, Q4), constant beyond; the
//            defaults are its Category B defaults at V_ref = 1 pu
//            (Table 8): (0.92, +0.44), (0.98, 0), (1.02, 0), (1.08, -0.44).
//  kDroop    a linear droop q = gain (v_ref - v), clipped to [-1, 1].
//
// Both give q in per unit of the device's reactive rating: q_max_mvar for
// injection (q > 0, raising the voltage), -q_min_mvar for absorption; the
// result lies in [q_min_mvar, q_max_mvar] (an SVC with q_min 0 never
// absorbs). 1547 rates Q in per unit of the nameplate apparent power; vvc's
// devices have box reactive limits (grid/network.h), so their limits are
// the rating here.
//
// A step of vvc is 15 minutes; a device's response settles in seconds
// (1547's open-loop response time is 5 s by default for Category B). So a
// step's action is the law's equilibrium on the true power flow,
// q* = f(v(q*)), solved by Newton's method on h(q) = q - f(v(q)) with the
// exact voltage sensitivity dv/dq (the power flow's Jacobian, one KLU
// factorisation per iteration), halving a step that does not reduce |h|.
// The equilibrium is unique where dv/dq is positive definite, as on a radial
// feeder (docs/EXPERIMENT_AXES.md), since f does not increase with v.
//
// On a three-phase feeder (Network::IsThreePhase, grid/three_phase.h) a
// device's voltage is the mean of its conductors' phase-to-ground magnitudes
// (pu; for a per-phase device, its phase's), and v(q) is the environment's
// multiphase power flow with the feeder's fixed taps. There dv/dq comes from
// finite differences (a power flow per device), kept from step to step
// while a full Newton step still cuts the residual tenfold and taken afresh
// otherwise; options.power_flow does not apply (the feeder keeps its own).
// Only SolveLocalControl solves three-phase feeders.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "vvc/grid/network.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/scenario.h"

namespace vvc::grid {

enum class LocalControlKind { kVoltVar, kDroop };
const char* ToString(LocalControlKind kind);  // "volt_var", "droop"

struct LocalControlOptions {
  LocalControlKind kind = LocalControlKind::kVoltVar;
  // Volt-var: voltages (pu, V1 < V2 <= V3 < V4) and q (pu of the rating,
  // non-increasing, in [-1, 1]).
  std::array<double, 4> volt_var_v_pu = {0.92, 0.98, 1.02, 1.08};
  std::array<double, 4> volt_var_q_pu = {0.44, 0.0, 0.0, -0.44};
  // Droop: q = droop_gain (droop_v_ref_pu - v), pu of the rating per pu of
  // voltage (> 0): 20 gives the full rating 0.05 pu away from v_ref.
  double droop_v_ref_pu = 1.0;
  double droop_gain = 20.0;
  // The equilibrium: largest |q - f(v(q))| (MVAr) and Newton iterations.
  double tolerance_mvar = 1e-6;
  int max_iterations = 50;
  PowerFlowOptions power_flow;

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// The law's q (MVAr) of `device` at voltage v_pu, and its slope dq/dv
// (MVAr per pu, <= 0) in *slope when given.
double LocalControlTarget(const LocalControlOptions& options, const Device& device, double v_pu,
                          double* slope = nullptr);

enum class LocalControlStatus { kConverged, kNotConverged, kPowerFlowFailed };
const char* ToString(LocalControlStatus status);

struct LocalControlResult {
  LocalControlStatus status = LocalControlStatus::kNotConverged;
  std::vector<double> q_mvar;  // per device: the equilibrium (or the last iterate)
  std::vector<double> v_pu;    // per device: its bus voltage there
  int iterations = 0;          // Newton steps
  int power_flows = 0;
  double residual_mvar = 0.0;  // max |q - f(v(q))| at q_mvar
  bool converged() const { return status == LocalControlStatus::kConverged; }
};

// Equilibria of one network's operating points (its loads and devices' p
// change, its topology and devices do not). Each Solve starts from the last
// converged one. Thread-safety: one thread per LocalController.
class LocalController {
 public:
  // Throws core::InputError for invalid options or network (a three-phase
  // one included: SolveLocalControl solves those).
  LocalController(const Network& network, const LocalControlOptions& options);
  ~LocalController();
  LocalController(LocalController&&) noexcept;
  LocalController& operator=(LocalController&&) noexcept;

  // The equilibrium at `step`'s loads and device active powers (a copy of
  // the network with grid::ApplyScenarioStep's changes; its devices' q are
  // ignored; its branch statuses must be the controller's: InputError
  // otherwise). Never throws for numerical trouble: see the status.
  const LocalControlResult& Solve(const Network& step);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The law's equilibrium at every step of `scenario` (grid::ApplyScenarioStep),
// in step order, each from the one before, on a balanced or a three-phase
// feeder. Bit-identical for equal inputs.
struct LocalControlActions {
  int num_steps = 0, num_devices = 0;
  std::vector<double> q_mvar;              // [t * num_devices + d]
  std::vector<LocalControlStatus> status;  // per step
  int failed_steps = 0;                    // steps not converged
  int power_flows = 0;
};
LocalControlActions SolveLocalControl(const Network& network, const Scenario& scenario,
                                      const LocalControlOptions& options);

}  // namespace vvc::grid
