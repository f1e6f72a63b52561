// A small sparse LU interface over SuiteSparse KLU: analyze once per pattern,
// factor once, then refactor with new values in the same pattern, and solve.
//
// Thread-safety: an instance is used by one thread at a time; distinct
// instances are independent.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace vvc::grid {

enum class LuStatus { kOk, kSingular, kFailed };

class SparseLu {
 public:
  SparseLu();
  ~SparseLu();
  SparseLu(const SparseLu&) = delete;
  SparseLu& operator=(const SparseLu&) = delete;

  // Symbolic analysis of an n x n CSC pattern (col_ptr has n + 1 entries).
  // The arrays are copied.
  LuStatus Analyze(int n, const std::vector<int>& col_ptr, const std::vector<int>& row_idx);
  // Numeric factorisation of values in the analysed pattern. Uses KLU's
  // refactor (same pivot order, no allocation) once a factorisation exists;
  // falls back to a full factor when the refactor's pivots become poor.
  LuStatus Factor(const double* values);
  // Solves A x = b in place (b has n entries).
  LuStatus Solve(double* rhs);
  // Solves A X = B in place for `count` right-hand sides, the columns of B
  // (n x count, column-major): one pass of KLU over the factors per four.
  LuStatus Solve(double* rhs, int count);

  bool analysed() const;

 private:
  struct Impl;  // KLU's objects
  std::unique_ptr<Impl> impl_;
};

// "klu 1.3.9, eigen 3.4.0": the sparse and dense linear algebra libraries
// this build uses (a run's provenance).
std::string LinearAlgebraVersions();

}  // namespace vvc::grid
