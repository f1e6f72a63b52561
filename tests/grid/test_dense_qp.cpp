// The dense QP solver against the optimality conditions of a convex QP
// (KKT: feasible, multipliers >= 0, complementary, stationary), which are
// sufficient for the optimum, and against instances with no solution.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <limits>
#include <random>

#include "vvc/core/error.h"
#include "vvc/grid/dense_qp.h"

namespace vvc::grid {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double Objective(const DiagonalQp& qp, const Eigen::VectorXd& x) {
  return 0.5 * (qp.hessian_diag.array() * x.array().square()).sum() + qp.gradient.dot(x);
}

// The largest violation of any constraint of qp at x (0: feasible).
double Violation(const DiagonalQp& qp, const Eigen::VectorXd& x) {
  double worst = 0.0;
  for (int i = 0; i < x.size(); ++i) worst = std::max({worst, qp.lower[i] - x[i], x[i] - qp.upper[i]});
  for (int c = 0; c < qp.rows.rows(); ++c) worst = std::max(worst, qp.rhs[c] - qp.rows.row(c).dot(x));
  return worst;
}

void ExpectKkt(const DiagonalQp& qp, const QpResult& res, const std::string& what) {
  ASSERT_EQ(res.status, QpStatus::kOptimal) << what;
  const Eigen::VectorXd& x = res.x;
  EXPECT_LE(Violation(qp, x), 1e-9) << what;
  const Eigen::VectorXd grad = (qp.hessian_diag.array() * x.array()).matrix() + qp.gradient;
  Eigen::VectorXd combo = res.box_multipliers;
  if (qp.rows.rows() > 0) combo += qp.rows.transpose() * res.row_multipliers;
  EXPECT_LE((grad - combo).cwiseAbs().maxCoeff(), 1e-8) << what;
  for (int c = 0; c < qp.rows.rows(); ++c) {
    EXPECT_GE(res.row_multipliers[c], -1e-12) << what;
    EXPECT_LE(std::fabs(res.row_multipliers[c] * (qp.rows.row(c).dot(x) - qp.rhs[c])), 1e-8) << what;
  }
  for (int i = 0; i < x.size(); ++i) {
    const double m = res.box_multipliers[i];
    if (m > 0.0) {
      EXPECT_LE(m * (x[i] - qp.lower[i]), 1e-8) << what << " lower " << i;
    } else if (m < 0.0) {
      EXPECT_LE(-m * (qp.upper[i] - x[i]), 1e-8) << what << " upper " << i;
    }
  }
}

// A random QP whose constraints all hold at a random point (so it has an
// optimum), some of them tightly there.
DiagonalQp RandomFeasibleQp(std::mt19937& rng, int n, int k, Eigen::VectorXd* feasible) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.1, 10.0), coin(0.0, 1.0);
  DiagonalQp qp;
  qp.hessian_diag.resize(n);
  qp.gradient.resize(n);
  qp.lower.resize(n);
  qp.upper.resize(n);
  Eigen::VectorXd xf(n);
  for (int i = 0; i < n; ++i) {
    qp.hessian_diag[i] = pos(rng);
    qp.gradient[i] = 5.0 * u(rng);
    xf[i] = u(rng);
    qp.lower[i] = coin(rng) < 0.2 ? -kInf : xf[i] - (coin(rng) < 0.3 ? 0.0 : coin(rng));
    qp.upper[i] = coin(rng) < 0.2 ? kInf : xf[i] + (coin(rng) < 0.3 ? 0.0 : coin(rng));
  }
  qp.rows.resize(k, n);
  qp.rhs.resize(k);
  for (int c = 0; c < k; ++c) {
    for (int i = 0; i < n; ++i) qp.rows(c, i) = coin(rng) < 0.5 ? u(rng) : 0.0;
    qp.rhs[c] = qp.rows.row(c).dot(xf) - (coin(rng) < 0.3 ? 0.0 : coin(rng));
  }
  *feasible = xf;
  return qp;
}

TEST(DenseQp, RandomProblemsMeetTheOptimalityConditions) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 1 + trial % 12, k = (trial * 7) % 40;
    Eigen::VectorXd xf;
    const DiagonalQp qp = RandomFeasibleQp(rng, n, k, &xf);
    const QpResult res = SolveDiagonalQp(qp);
    ExpectKkt(qp, res, "trial " + std::to_string(trial));
    EXPECT_LE(Objective(qp, res.x), Objective(qp, xf) + 1e-9) << trial;
  }
}

// Two variables: the optimum is no worse than the best of a fine grid of
// feasible points, and within the grid's resolution of it.
TEST(DenseQp, TwoVariablesAgreeWithAGridSearch) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd xf;
    DiagonalQp qp = RandomFeasibleQp(rng, 2, 6, &xf);
    // A finite box for the grid; room around xf so that it holds grid points.
    for (int i = 0; i < 2; ++i) {
      qp.lower[i] = std::isfinite(qp.lower[i]) ? qp.lower[i] - 0.2 : xf[i] - 1.0;
      qp.upper[i] = std::isfinite(qp.upper[i]) ? qp.upper[i] + 0.2 : xf[i] + 1.0;
    }
    qp.rhs.array() -= 0.2;
    const QpResult res = SolveDiagonalQp(qp);
    ASSERT_EQ(res.status, QpStatus::kOptimal);
    double best = kInf;
    const int steps = 600;
    Eigen::VectorXd x(2);
    for (int a = 0; a <= steps; ++a) {
      for (int b = 0; b <= steps; ++b) {
        x[0] = qp.lower[0] + (qp.upper[0] - qp.lower[0]) * a / steps;
        x[1] = qp.lower[1] + (qp.upper[1] - qp.lower[1]) * b / steps;
        if (Violation(qp, x) <= 0.0) best = std::min(best, Objective(qp, x));
      }
    }
    const double f = Objective(qp, res.x);
    EXPECT_LE(f, best + 1e-9) << trial;
    ASSERT_TRUE(std::isfinite(best)) << trial;  // the grid holds feasible points
    EXPECT_GE(f, best - 0.05 * (1.0 + std::fabs(best))) << trial;
  }
}

TEST(DenseQp, AFeasibleUnconstrainedMinimumIsReturnedAsItIs) {
  DiagonalQp qp;
  qp.hessian_diag = Eigen::Vector2d(2.0, 4.0);
  qp.gradient = Eigen::Vector2d(-2.0, 4.0);  // minimum (1, -1)
  qp.lower = Eigen::Vector2d(-5.0, -5.0);
  qp.upper = Eigen::Vector2d(5.0, 5.0);
  qp.rows = Eigen::MatrixXd(1, 2);
  qp.rows << 1.0, 1.0;
  qp.rhs = Eigen::VectorXd::Constant(1, -10.0);
  const QpResult res = SolveDiagonalQp(qp);
  ASSERT_EQ(res.status, QpStatus::kOptimal);
  EXPECT_EQ(res.iterations, 0);
  EXPECT_DOUBLE_EQ(res.x[0], 1.0);
  EXPECT_DOUBLE_EQ(res.x[1], -1.0);
}

// Known optimum: the projection of (2, 2) onto x + y <= 1 is (0.5, 0.5), the
// multiplier 1.5 (h = 1); with the box x <= 0.2 it becomes (0.2, 0.8).
TEST(DenseQp, ProjectionsOntoAHalfPlaneHaveTheirClosedForm) {
  DiagonalQp qp;
  qp.hessian_diag = Eigen::Vector2d(1.0, 1.0);
  qp.gradient = Eigen::Vector2d(-2.0, -2.0);
  qp.lower = Eigen::Vector2d(-kInf, -kInf);
  qp.upper = Eigen::Vector2d(kInf, kInf);
  qp.rows = Eigen::MatrixXd(1, 2);
  qp.rows << -1.0, -1.0;
  qp.rhs = Eigen::VectorXd::Constant(1, -1.0);
  QpResult res = SolveDiagonalQp(qp);
  ASSERT_EQ(res.status, QpStatus::kOptimal);
  EXPECT_NEAR(res.x[0], 0.5, 1e-14);
  EXPECT_NEAR(res.x[1], 0.5, 1e-14);
  EXPECT_NEAR(res.row_multipliers[0], 1.5, 1e-14);
  qp.upper[0] = 0.2;
  res = SolveDiagonalQp(qp);
  ASSERT_EQ(res.status, QpStatus::kOptimal);
  EXPECT_NEAR(res.x[0], 0.2, 1e-14);
  EXPECT_NEAR(res.x[1], 0.8, 1e-14);
  ExpectKkt(qp, res, "box");
}

// Degenerate: the same constraint many times, and more constraints through
// the optimum than variables.
TEST(DenseQp, RepeatedAndDegenerateConstraintsAreHandled) {
  DiagonalQp qp;
  qp.hessian_diag = Eigen::Vector2d(1.0, 3.0);
  qp.gradient = Eigen::Vector2d(-4.0, -6.0);
  qp.lower = Eigen::Vector2d(-kInf, -kInf);
  qp.upper = Eigen::Vector2d(1.0, 1.0);  // the optimum is the corner (1, 1)
  qp.rows = Eigen::MatrixXd(5, 2);
  qp.rows << -1.0, -1.0, -1.0, -1.0, -2.0, -2.0, -1.0, 0.0, -3.0, -1.0;
  qp.rhs = Eigen::VectorXd(5);
  qp.rhs << -2.0, -2.0, -4.0, -1.0, -4.0;  // all tight at (1, 1)
  const QpResult res = SolveDiagonalQp(qp);
  ExpectKkt(qp, res, "degenerate");
  EXPECT_NEAR(res.x[0], 1.0, 1e-12);
  EXPECT_NEAR(res.x[1], 1.0, 1e-12);
}

TEST(DenseQp, ConstraintsThatCannotHoldTogetherAreInfeasible) {
  DiagonalQp qp;
  qp.hessian_diag = Eigen::Vector3d(1.0, 1.0, 1.0);
  qp.gradient = Eigen::Vector3d(0.0, 0.0, 0.0);
  qp.lower = Eigen::Vector3d(-1.0, -1.0, -1.0);
  qp.upper = Eigen::Vector3d(1.0, 1.0, 1.0);
  qp.rows = Eigen::MatrixXd(1, 3);
  qp.rows << 1.0, 1.0, 1.0;
  qp.rhs = Eigen::VectorXd::Constant(1, 3.5);  // the box allows a sum of 3 at most
  EXPECT_EQ(SolveDiagonalQp(qp).status, QpStatus::kInfeasible);
  qp.rhs[0] = 3.0;  // exactly the corner
  ExpectKkt(qp, SolveDiagonalQp(qp), "corner");
  // Two rows against each other, no box.
  qp.lower.setConstant(-kInf);
  qp.upper.setConstant(kInf);
  qp.rows = Eigen::MatrixXd(2, 3);
  qp.rows << 1.0, 2.0, 0.0, -1.0, -2.0, 0.0;
  qp.rhs = Eigen::Vector2d(1.0, 0.0);
  EXPECT_EQ(SolveDiagonalQp(qp).status, QpStatus::kInfeasible);
  // A zero row asking for something positive.
  qp.rows.setZero();
  qp.rhs = Eigen::Vector2d(-1.0, 1e-3);
  EXPECT_EQ(SolveDiagonalQp(qp).status, QpStatus::kInfeasible);
  // Random infeasible problems: a random feasible one plus a row and its
  // opposite, 0.1 apart the wrong way.
  std::mt19937 rng(5);
  for (int trial = 0; trial < 100; ++trial) {
    Eigen::VectorXd xf;
    DiagonalQp r = RandomFeasibleQp(rng, 1 + trial % 8, trial % 10, &xf);
    const Eigen::Index k = r.rows.rows(), n = r.rows.cols() > 0 ? r.rows.cols() : xf.size();
    r.rows.conservativeResize(k + 2, n);
    r.rhs.conservativeResize(k + 2);
    const Eigen::VectorXd normal = Eigen::VectorXd::LinSpaced(n, 1.0, 2.0);
    r.rows.row(k) = normal.transpose();
    r.rows.row(k + 1) = -normal.transpose();
    r.rhs[k] = normal.dot(xf) + 0.05;
    r.rhs[k + 1] = -normal.dot(xf) + 0.05;
    EXPECT_EQ(SolveDiagonalQp(r).status, QpStatus::kInfeasible) << trial;
  }
}

TEST(DenseQp, ProblemsThatDoNotFitAreInputErrors) {
  DiagonalQp qp;
  qp.hessian_diag = Eigen::Vector2d(1.0, 0.0);
  qp.gradient = Eigen::Vector2d(0.0, 0.0);
  qp.lower = Eigen::Vector2d(-1.0, -1.0);
  qp.upper = Eigen::Vector2d(1.0, 1.0);
  EXPECT_THROW(SolveDiagonalQp(qp), core::InputError);  // h = 0
  qp.hessian_diag[1] = 1.0;
  qp.upper[0] = -2.0;
  EXPECT_THROW(SolveDiagonalQp(qp), core::InputError);  // lower > upper
  qp.upper[0] = 1.0;
  qp.rows = Eigen::MatrixXd::Ones(1, 3);
  qp.rhs = Eigen::VectorXd::Zero(1);
  EXPECT_THROW(SolveDiagonalQp(qp), core::InputError);  // 3 columns for 2 variables
}

}  // namespace
}  // namespace vvc::grid
