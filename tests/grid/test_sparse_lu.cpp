#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "vvc/grid/sparse_lu.h"

namespace vvc::grid {
namespace {

// A random sparse, diagonally dominant-ish (but unsymmetric) matrix in CSC.
struct Csc {
  int n;
  std::vector<int> col, row;
  std::vector<double> val;
  Eigen::MatrixXd Dense() const {
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
    for (int c = 0; c < n; ++c)
      for (int p = col[c]; p < col[c + 1]; ++p) a(row[p], c) = val[p];
    return a;
  }
};

Csc RandomMatrix(int n, double density, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), coin(0.0, 1.0);
  Csc m{n, {0}, {}, {}};
  for (int c = 0; c < n; ++c) {
    for (int r = 0; r < n; ++r) {
      if (r == c || coin(rng) < density) {
        m.row.push_back(r);
        m.val.push_back(r == c ? 4.0 + u(rng) : u(rng));
      }
    }
    m.col.push_back(static_cast<int>(m.row.size()));
  }
  return m;
}

TEST(SparseLu, MatchesDenseSolveAcrossRefactorisations) {
  std::mt19937 rng(3);
  Csc m = RandomMatrix(60, 0.08, rng);
  SparseLu lu;
  ASSERT_EQ(lu.Analyze(m.n, m.col, m.row), LuStatus::kOk);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    for (double& v : m.val) v *= 1.0 + 0.3 * u(rng);  // new values, same pattern
    ASSERT_EQ(lu.Factor(m.val.data()), LuStatus::kOk);
    Eigen::VectorXd b = Eigen::VectorXd::Random(m.n);
    const Eigen::VectorXd dense = m.Dense().fullPivLu().solve(b);
    Eigen::VectorXd x = b;
    ASSERT_EQ(lu.Solve(x.data()), LuStatus::kOk);
    EXPECT_LT((x - dense).cwiseAbs().maxCoeff(), 1e-10) << "trial " << trial;
  }
}

TEST(SparseLu, SingularMatrixIsAStatus) {
  // 2x2 with a zero column.
  SparseLu lu;
  std::vector<int> col{0, 2, 4}, row{0, 1, 0, 1};
  ASSERT_EQ(lu.Analyze(2, col, row), LuStatus::kOk);
  std::vector<double> val{1.0, 2.0, 2.0, 4.0};  // rank 1
  EXPECT_EQ(lu.Factor(val.data()), LuStatus::kSingular);
}

}  // namespace
}  // namespace vvc::grid
