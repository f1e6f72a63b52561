// Solving the loss-minimising OPF (opf_problem.h: the balanced formulation of
// loss_min_opf.h or the three-phase one of multiphase_opf.h) with Ipopt.
//
// THREAD-SAFETY: Debian's Ipopt is built on the sequential MUMPS, whose
// global state is not thread-safe. Every Ipopt call of this library (solves,
// creation and destruction of Ipopt objects) therefore takes one process-wide
// mutex: solves from different threads are serialised, never concurrent. Use
// several processes for parallel solves (reference_solver.h starts worker
// programs; nothing here forks). An OpfSolver object itself is used by one
// thread at a time.
//
// Failure is a status (OpfSummary::status), not an exception: only bad input
// (invalid network or options) throws core::InputError.
#pragma once

#include <memory>
#include <string>

#include "vvc/grid/network.h"
#include "vvc/opf/loss_min_opf.h"
#include "vvc/opf/opf_problem.h"
#include "vvc/opf/options.h"

namespace vvc::opf {

// One solve from `start` (the formulation's cold StartingPoint() if null or of
// the wrong size); a warm attempt that does not end optimal is repeated as in
// OpfSolver. Ipopt's banner and log are
// silent unless options.print_level > 0.
OpfSummary SolveOpf(const grid::Network& network, const OpfOptions& options,
                    const OpfWarmStart* start = nullptr);

// Repeated solves of one feeder at successive time steps.
//
// Keeps the formulation and the Ipopt application of the last network
// structure: a network with the same structure only refreshes the fixed
// injections; another structure rebuilds both. With options.warm_start, each
// solve starts from the previous optimal primal-dual point (Ipopt's
// warm_start_init_point); a warm-started solve that does not end optimal
// (within 15 iterations: hot starts that have to crawl are cut) is repeated
// once from the previous primal point alone, and that result is returned
// (with the iterations and time of both attempts). After a non-optimal solve
// the next one starts cold.
class OpfSolver {
 public:
  explicit OpfSolver(const OpfOptions& options = {});
  ~OpfSolver();
  OpfSolver(OpfSolver&&) noexcept;
  OpfSolver& operator=(OpfSolver&&) noexcept;

  // The reference stays valid until the next Solve.
  const OpfSummary& Solve(const grid::Network& network);
  // The next Solve starts cold.
  void ResetWarmStart();
  const OpfOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// "ipopt 3.11.9 (MUMPS)": the solver of this build (a run's provenance).
std::string IpoptVersion();

// Runs Ipopt's derivative checker (derivative_test second-order) on the
// network's formulation (MakeOpfProblem) at its PerturbedPoint(12345) and
// returns the number of entries it flags ("Derivative checker detected N
// error(s)"; 0 for "No errors detected"). Returns -1 if the checker's
// verdict could not be found in Ipopt's output. `log` (optional) receives
// Ipopt's output.
int RunDerivativeCheck(const grid::Network& network, const OpfOptions& options, std::string* log = nullptr);

}  // namespace vvc::opf
