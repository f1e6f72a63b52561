// What the Ipopt adapter (ipopt_solver.h) needs of an OPF formulation: a
// plain nonlinear program (Ipopt's hs071 model) with exact first and second
// derivatives and their sparsity, and what its points mean. Two formulations
// implement it: the balanced feeder's (loss_min_opf.h, polar coordinates)
// and the three-phase feeder's (multiphase_opf.h, rectangular phase
// coordinates); MakeOpfProblem picks the one a network needs.
//
// Thread-safety: const methods may be called concurrently; UpdateInjections
// must not run concurrently with anything else on the same object.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "vvc/grid/network.h"
#include "vvc/opf/options.h"

namespace vvc::opf {

class OpfProblem {
 public:
  // Infinite bounds are +-kInfinity (Ipopt's default nlp_upper_bound_inf is 1e19).
  static constexpr double kInfinity = 1e20;

  virtual ~OpfProblem() = default;

  virtual const OpfOptions& options() const = 0;
  // True when `network` differs from the built one only in what a scenario
  // step changes (loads, device active power and set-points, generator outputs).
  virtual bool SameStructure(const grid::Network& network) const = 0;
  // Takes those values of `network`, which must have the same structure
  // (checked: core::InputError otherwise).
  virtual void UpdateInjections(const grid::Network& network) = 0;

  virtual int NumVariables() const = 0;
  virtual int NumConstraints() const = 0;
  virtual int NumJacobianNonzeros() const = 0;
  virtual int NumHessianNonzeros() const = 0;
  // True for a constraint row that is linear in x (Ipopt's linearity hint).
  virtual bool IsLinearConstraint(int row) const = 0;

  virtual const std::vector<double>& VariableLower() const = 0;
  virtual const std::vector<double>& VariableUpper() const = 0;
  virtual const std::vector<double>& ConstraintLower() const = 0;
  virtual const std::vector<double>& ConstraintUpper() const = 0;
  // A cold starting point.
  virtual std::vector<double> StartingPoint() const = 0;
  // A point near the cold start, moved by amounts drawn from `seed`, inside
  // the bounds: where the derivative checker looks (RunDerivativeCheck).
  virtual std::vector<double> PerturbedPoint(std::uint64_t seed) const = 0;

  // Functions and derivatives; x has NumVariables() entries.
  virtual double Objective(const double* x) const = 0;
  virtual void Gradient(const double* x, double* grad) const = 0;
  virtual void Constraints(const double* x, double* g) const = 0;
  // Jacobian in triplet form: (JacobianRows()[e], JacobianCols()[e]) holds values[e].
  virtual const std::vector<int>& JacobianRows() const = 0;
  virtual const std::vector<int>& JacobianCols() const = 0;
  virtual void JacobianValues(const double* x, double* values) const = 0;
  // Hessian of the Lagrangian obj_factor * f + sum_j lambda_j g_j, lower
  // triangle (row >= col) in triplet form without duplicates.
  virtual const std::vector<int>& HessianRows() const = 0;
  virtual const std::vector<int>& HessianCols() const = 0;
  virtual void HessianValues(const double* x, double obj_factor, const double* lambda,
                             double* values) const = 0;

  // Fills the physical fields of a summary from x (not status, timing or point).
  virtual void Describe(const double* x, OpfSummary& summary) const = 0;
};

// The formulation `network` needs: MultiphaseOpf for a three-phase view
// (Network::IsThreePhase), LossMinOpf otherwise. Throws core::InputError
// for an invalid network or options.
std::unique_ptr<OpfProblem> MakeOpfProblem(const grid::Network& network, const OpfOptions& options);

}  // namespace vvc::opf
