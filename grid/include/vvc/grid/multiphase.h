// An unbalanced (multiphase) distribution feeder in phase coordinates, and
// its power flow: Newton's method on the nodes' current balance with a sparse
// Jacobian solved by SuiteSparse KLU (the balanced solver's engine).
//
// Model (OpenDSS's, so that an OpenDSS script reads as its author meant it,
// grid/opendss.h):
//  - A bus has conductors 1, 2, 3 (phases a, b, c) and possibly others; its
//    conductor 0 is ground (0 V). A node is one (bus, conductor) that some
//    element connects to, other than ground.
//  - Lines: series impedance matrix Z (ohm) and shunt admittance matrix
//    Y_sh (siemens, total: half at each end), over the same number of
//    conductors at both ends.
//  - Transformers of two windings, one single-phase unit per phase: the
//    winding of phase p is wye (from conductor p to the neutral, ground
//    unless given) or delta (from conductor p to conductor p + 1), rated kV
//    line-to-line for a three-phase winding (line-to-neutral then for wye),
//    the winding's voltage for a single-phase one; series impedance
//    (%R1 + %R2) + j XHL percent on winding 1's rating per phase, on the
//    tapped voltages (OpenDSS's convention). No magnetising branch.
//  - Loads: a power s(u) = P0 (|u|/u0)^a + j Q0 (|u|/u0)^b drawn across each
//    connection (conductor to ground or neutral for wye, conductor pair for
//    delta), u0 the rated voltage of the connection: model 1 constant power
//    (a = b = 0), 2 constant impedance (2, 2), 5 constant current (1, 1),
//    4 CVR (cvr_watts, cvr_vars). Outside [vmin_pu, vmax_pu] x u0 the
//    connection draws a constant impedance matched at the limit (OpenDSS's
//    rule). Devices (IB-ERs, SVCs) are constant-power connections with
//    negative P and Q, never switched to impedance.
//  - Capacitors: constant susceptances (kvar at rated kV).
//  - The source: an ideal three-phase voltage (pu x kV_LL / sqrt 3 at
//    `angle_deg`, positive sequence) behind its impedance matrix, from the
//    sequence impedances (OpenDSS's Vsource).
// Units: volts, amperes, ohms, siemens, kW and kvar on the elements as in the
// script; results in per unit of each bus's base (kv_base_ll / sqrt 3) and
// degrees.
#pragma once

#include <Eigen/Dense>
#include <complex>
#include <memory>
#include <string>
#include <vector>

#include "vvc/grid/powerflow.h"

namespace vvc::grid {

using Complex = std::complex<double>;

// One end of an element: a bus and its conductors in the element's order
// (OpenDSS's bus1=671.1.3 is {671, {1, 3}}); conductor 0 is ground.
struct Terminal {
  int bus = 0;
  std::vector<int> conductors;
};

struct MpLine {
  std::string name;
  Terminal from, to;         // the same number of conductors
  Eigen::MatrixXcd z_ohm;    // series impedance
  Eigen::MatrixXcd y_shunt;  // total shunt admittance (siemens), half at each end
  bool in_service = true;
};

struct MpWinding {
  Terminal terminal;  // phases conductors (+ the neutral's, for wye, when given)
  bool delta = false;
  double kv = 12.47;  // rated: line-to-line for three phases, the winding's for one
  double kva = 1000.0;
  double r_percent = 0.2;
  double tap = 1.0;
};

struct MpTransformer {
  std::string name;
  int phases = 3;
  double xhl_percent = 7.0;
  // OpenDSS's anti-float: ppm x 1e-6 of a unit's VA as a reactance from
  // each winding terminal to ground (-j ppm 1e-6 S / V^2 / 2), so that a
  // delta winding with no other ground reference still has one.
  double ppm_antifloat = 1.0;
  MpWinding windings[2];
};

enum class MpLoadModel { kConstantPower = 1, kConstantImpedance = 2, kCvr = 4, kConstantCurrent = 5 };

struct MpLoad {
  std::string name;
  Terminal terminal;  // phases conductors (+ neutral for wye, when given)
  int phases = 1;
  bool delta = false;
  double kw = 0.0, kvar = 0.0;  // the whole load (split equally over its phases)
  double kv = 12.47;  // rated: line-to-line for three phases (or delta), line-to-neutral for one wye
  MpLoadModel model = MpLoadModel::kConstantPower;
  double vmin_pu = 0.95, vmax_pu = 1.05;
  double cvr_watts = 1.0, cvr_vars = 2.0;
  bool is_device = false;  // a controllable device: constant power always
};

struct MpCapacitor {
  std::string name;
  Terminal terminal;
  int phases = 3;
  bool delta = false;
  double kvar = 600.0;  // total
  double kv = 12.47;    // rated, as a load's
  bool in_service = true;
};

struct MpSource {
  Terminal terminal;  // three conductors
  double kv_ll = 115.0;
  double pu = 1.0;
  double angle_deg = 0.0;
  Eigen::Matrix3cd z_ohm = Eigen::Matrix3cd::Zero();
};

// A voltage regulator's control of one transformer winding's tap (OpenDSS's
// RegControl), used when the power flow is asked to regulate.
struct MpRegulator {
  std::string name;
  int transformer = 0;
  int winding = 1;      // 0-based: the controlled winding (OpenDSS winding=2)
  double vreg = 120.0;  // volts on the PT secondary
  double band = 3.0;    // volts
  double ptratio = 60.0;
  double ctprim = 300.0;    // amperes
  double r = 0.0, x = 0.0;  // line-drop compensation, volts
  double tap_step = 0.00625;
  int max_tap_change = 16;  // steps per control iteration
  double min_tap = 0.9, max_tap = 1.1;
};

struct MultiphaseNetwork {
  std::string name;
  double frequency_hz = 60.0;
  std::vector<std::string> bus_names;  // lower case
  std::vector<double> bus_kv_base;     // line-to-line kV base of each bus (0: none)
  MpSource source;
  std::vector<MpLine> lines;
  std::vector<MpTransformer> transformers;
  std::vector<MpLoad> loads;
  std::vector<MpCapacitor> capacitors;
  std::vector<MpRegulator> regulators;

  int BusCount() const { return static_cast<int>(bus_names.size()); }
  // Index of a bus by name (lower case); -1 if none.
  int FindBus(const std::string& name) const;
};

// Every bus reached from the source through lines and transformers gets a
// base: the source's kV, carried along lines and through each transformer's
// rated ratio, then the nearest of `voltage_bases` (kV line-to-line) when
// given (OpenDSS's CalcVoltageBases). Throws core::InputError for a bus the
// source does not reach.
void AssignVoltageBases(MultiphaseNetwork& network, const std::vector<double>& voltage_bases);

struct MultiphasePowerFlowOptions {
  // On the largest node current mismatch, per unit of the node's base
  // current and relative to 1 + the magnitudes of the currents that meet at
  // the node (sum_j |Y_ij V_j|: a backward-error test, so that a switch of
  // negligible impedance, whose huge currents cancel, converges). Where
  // those currents are large (switches, regulators) a relative 1e-8 still
  // let IEEE 123's solution depend on the warm start by up to 1.9e-5 MW of
  // loss and 9e-7 pu of voltage; 1e-10 leaves 1e-8 MW and 7e-10 pu, the
  // loss's rounding (2026-12-18: 20 actions, each solved again after another
  // one, the test AnActionsOutcomeDoesNotDependOnTheWarmStart; 9 % more
  // Newton iterations per environment step).
  double tolerance_amps = 1e-10;
  int max_iterations = 30;
  double base_mva = 1.0;  // the per-unit scaling of the Newton system
  bool warm_start = true;
  // Regulators: taps moved after each converged solve, OpenDSS's static
  // control (each out-of-band regulator moves the taps that bring its
  // compensated voltage back to vreg), up to max_control_iterations solves.
  bool regulate = false;
  int max_control_iterations = 10;
  void Validate() const;
};

struct MultiphaseResult {
  PowerFlowStatus status = PowerFlowStatus::kNonFinite;
  int iterations = 0;                   // Newton updates of the last solve
  int control_iterations = 0;           // solves the regulators needed
  double max_mismatch = 0.0;            // per unit of base current
  std::vector<std::string> node_names;  // "671.1": bus.conductor, lower case
  std::vector<double> node_vm_pu, node_va_deg;
  // The feeder's loss: the source's power at its terminal (after its own
  // impedance, the system upstream, as OpenDSS counts losses) minus what
  // the loads draw and the devices give.
  double loss_kw = 0.0;
  double source_kw = 0.0, source_kvar = 0.0;  // at the source's terminal
  // The source's power into the network through each of its three
  // conductors (phases a, b, c).
  double source_phase_kw[3] = {0.0, 0.0, 0.0}, source_phase_kvar[3] = {0.0, 0.0, 0.0};
  double vmin_pu = 0.0, vmax_pu = 0.0;  // over the nodes of buses with a base
  std::vector<double> taps;             // each regulator's tap after the solve
  bool converged() const { return status == PowerFlowStatus::kConverged; }
};

// The equations a MultiphasePowerFlow solves, for a model-based optimiser
// over them (the three-phase OPF, opf/multiphase_opf.h). Unknowns x: every
// node's voltage in per unit of its base (line-to-neutral volts
// base_volts[k]); currents in per unit of each node's base current
// base_va / base_volts[k]; powers in per unit of base_va. Node k's current
// balance:
//   sum_j (y_network + y_source)_kj x_j + source_term_k
//     + sum over connections c with a = k of i_c - sum over c with b = k of i_c = 0,
// i_c the current connection c draws from its node a to its node b (ground
// when b = -1; both ends are on one bus, so of one base). The connection
// draws s_c = (x_a - x_b) conj(i_c) = p0 (kappa |x_a - x_b|^2)^(alpha / 2)
// + j q0 (kappa |x_a - x_b|^2)^(beta / 2), kappa = (base_volts[a] / u0)^2:
// the load's law within its [vmin_pu, vmax_pu] (outside it the power flow
// switches the load to a constant impedance; the law here does not).
// y_network (lines, transformers at their present taps, capacitors) is
// symmetric; at a solution Re(x^H y_network x) is the feeder's loss
// (MultiphaseResult::loss_kw / base_va).
//
// Ties: asked with tie_impedance_pu > 0, every line without shunt admittance
// whose series impedance entries are all below tie_impedance_pu (per unit of
// its nodes' base, base_volts^2 / base_va) is left out of y_network and listed
// as ties instead: one per conductor, an ideal connection (x_a = x_b, any
// current). A switch (IEEE 13's 671-692 is 1e-7 ohm, 6e7 per unit of
// admittance) then adds no rows of terms 1e8 times their sum to an optimiser.
struct MultiphaseEquations {
  struct Entry {
    int row = 0, col = 0;
    Complex y;
  };
  struct Connection {
    int a = 0, b = -1;
    int load = 0;                    // index into the network's loads
    double p0 = 0.0, q0 = 0.0;       // per unit, at the rated voltage: the powers set for the next solve
    double alpha = 0.0, beta = 0.0;  // 0 for devices and constant-power loads
    double kappa = 1.0;
  };
  int nodes = 0;
  double base_va = 1e6;
  Eigen::VectorXd base_volts;
  std::vector<Entry> y_network;  // row-major, no duplicates
  std::vector<Entry> y_source;   // the source's admittance between its nodes
  Eigen::VectorXcd source_term;
  std::vector<Connection> connections;  // in the order of Connections()
  struct Tie {
    int a = 0, b = 0;  // the nodes it joins
    double r = 0.0;    // its conductor's own series resistance, per unit (its loss r |i|^2)
    std::string line;  // the line's name
  };
  std::vector<Tie> ties;
};

class MultiphasePowerFlow {
 public:
  // Throws core::InputError for an inconsistent network (terminal sizes,
  // unknown buses, non-finite impedances, a node that nothing connects to
  // the source).
  explicit MultiphasePowerFlow(const MultiphaseNetwork& network,
                               const MultiphasePowerFlowOptions& options = {});
  ~MultiphasePowerFlow();
  MultiphasePowerFlow(MultiphasePowerFlow&&) noexcept;
  MultiphasePowerFlow& operator=(MultiphasePowerFlow&&) noexcept;

  const MultiphaseResult& Solve();
  // Every load's kW and kvar times its multiplier (one per network load, in
  // order; devices included) for the next solves: a scenario's step. No
  // allocation. Throws core::InputError for a wrong count or a non-finite
  // or negative multiplier.
  void SetLoadMultipliers(const std::vector<double>& multipliers);

  // The loads' connections (one per phase of a wye load, one per conductor
  // pair of a delta one; devices included), in network load order: the
  // units a time series drives. SetConnectionPowers sets every connection's
  // kW and kvar at its rated voltage (negative: generation) for the next
  // solves, replacing what the loads and the multipliers said; no
  // allocation. Throws core::InputError for a non-finite value.
  struct ConnectionInfo {
    int load = 0;                 // index into network().loads
    int node = 0;                 // the node it draws from (its first end)
    int to_node = 0;              // its other end (-1: ground)
    double kw = 0.0, kvar = 0.0;  // nominal: the load's share
  };
  const std::vector<ConnectionInfo>& Connections() const;
  void SetConnectionPowers(const double* kw, const double* kvar);
  // What each connection draws at the last converged solution (kW, kvar;
  // a voltage-dependent load's power at its voltage). Not for a failed solve.
  void DrawnPowers(double* kw, double* kvar) const;

  // Nodes: the bus and conductor of node k (the order of node_names).
  int NodeBus(int k) const;
  int NodeConductor(int k) const;
  std::string NodeName(int k) const;  // "671.1"
  // The source's three nodes (phases a, b, c).
  const std::vector<int>& SourceNodes() const;
  // Each node's driving-point impedance |Z_kk| (per unit of its base) of the
  // linear part (lines, transformers, capacitors, the source): the voltage a
  // unit current injected there alone gives it. On IEEE 123, 1.7e-5 to 0.29
  // where the node has a ground path, 2e7 where only a transformer's anti-float
  // reactance grounds it (a section behind a delta-delta transformer, IEEE
  // 123's 610): its line-to-ground voltage is then all but undetermined.
  // Throws core::InputError when the linear part is singular.
  std::vector<double> DrivingPointImpedance();
  // The equations of the next solve (the connections' powers as last set);
  // with tie_impedance_pu > 0, near-zero-impedance lines as ties (see
  // MultiphaseEquations).
  MultiphaseEquations Equations(double tie_impedance_pu = 0.0);

  // The start of the next solve (with warm_start): the last converged
  // solution, per unit of each node's base. For clones and checkpoints.
  struct WarmStart {
    bool valid = false;
    Eigen::VectorXcd x_pu;
  };
  WarmStart GetWarmStart() const;
  // Throws core::InputError for a start of the wrong size.
  void SetWarmStart(const WarmStart& start);

  // For tests: the Newton system at node voltages `v` (volts, one per node):
  // the mismatch F (2 per node: real, imaginary current balance, per unit)
  // and its Jacobian dF/dx, x = (real, imaginary part of each node's voltage
  // in per unit), dense.
  int NodeCount() const;
  Eigen::VectorXd Mismatch(const Eigen::VectorXcd& v_volts);
  Eigen::MatrixXd DenseJacobian(const Eigen::VectorXcd& v_volts);
  Eigen::VectorXcd NodeBaseVolts() const;  // each node's base (line-to-neutral)
  const MultiphaseNetwork& network() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vvc::grid
