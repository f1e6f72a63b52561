#include "vvc/grid/dense_qp.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "vvc/core/error.h"

namespace vvc::grid {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The constraints as one list: the general rows, then each finite lower
// bound (x_i >= lower_i), then each finite upper bound (-x_i >= -upper_i).
struct Constraints {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const DiagonalQp& qp;
  int rows = 0;
  RowMajor normals;           // the general rows, contiguous each
  Eigen::VectorXd row_norms;  // their lengths
  std::vector<int> var;       // box constraints: the variable
  std::vector<double> sgn;    // +1 lower, -1 upper

  explicit Constraints(const DiagonalQp& q)
      : qp(q), rows(static_cast<int>(q.rows.rows())), normals(q.rows), row_norms(normals.rowwise().norm()) {
    const int n = static_cast<int>(q.hessian_diag.size());
    for (int i = 0; i < n; ++i) {
      if (std::isfinite(q.lower[i])) var.push_back(i), sgn.push_back(1.0);
    }
    for (int i = 0; i < n; ++i) {
      if (std::isfinite(q.upper[i])) var.push_back(i), sgn.push_back(-1.0);
    }
  }
  int count() const { return rows + static_cast<int>(var.size()); }
  // s_c(x) = n_c . x - b_c, >= 0 when met.
  double Slack(int c, const Eigen::VectorXd& x) const {
    if (c < rows) return normals.row(c).dot(x) - qp.rhs[c];
    const int b = c - rows, i = var[b];
    return sgn[b] > 0 ? x[i] - qp.lower[i] : qp.upper[i] - x[i];
  }
  double NormalNorm(int c) const { return c < rows ? row_norms[c] : 1.0; }
  // d = J^T n_c.
  void Project(int c, const Eigen::MatrixXd& j, Eigen::VectorXd& d) const {
    if (c < rows) {
      d.noalias() = j.transpose() * normals.row(c).transpose();
    } else {
      const int b = c - rows;
      d = sgn[b] * j.row(var[b]).transpose();
    }
  }
  double Dot(int c, const Eigen::VectorXd& z) const {
    if (c < rows) return normals.row(c).dot(z);
    const int b = c - rows;
    return sgn[b] * z[var[b]];
  }
};

// Givens rotation (c, s) with c a + s b = r, -s a + c b = 0.
void Givens(double a, double b, double& c, double& s) {
  const double r = std::hypot(a, b);
  if (r == 0.0) {
    c = 1.0;
    s = 0.0;
  } else {
    c = a / r;
    s = b / r;
  }
}

void RotateColumns(Eigen::MatrixXd& j, int p, int q, double c, double s) {
  for (int i = 0; i < j.rows(); ++i) {
    const double a = j(i, p), b = j(i, q);
    j(i, p) = c * a + s * b;
    j(i, q) = -s * a + c * b;
  }
}

void Validate(const DiagonalQp& qp) {
  const Eigen::Index n = qp.hessian_diag.size();
  if (qp.gradient.size() != n || qp.lower.size() != n || qp.upper.size() != n) {
    throw core::InputError("quadratic program: " + std::to_string(n) +
                           " variables but the gradient or box has " + "another size");
  }
  if (qp.rows.rows() != qp.rhs.size() || (qp.rows.rows() > 0 && qp.rows.cols() != n)) {
    throw core::InputError(
        "quadratic program: the inequality rows do not fit the variables or right-hand sides");
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(qp.hessian_diag[i] > 0.0) || !std::isfinite(qp.hessian_diag[i])) {
      throw core::InputError("quadratic program: Hessian entry " + std::to_string(i) + " is not positive");
    }
    if (!std::isfinite(qp.gradient[i]) || !(qp.lower[i] <= qp.upper[i])) {
      throw core::InputError("quadratic program: variable " + std::to_string(i) +
                             " has a non-finite gradient or lower > upper");
    }
  }
  if (!qp.rows.allFinite() || !qp.rhs.allFinite()) {
    throw core::InputError("quadratic program: non-finite inequality");
  }
}

}  // namespace

const char* ToString(QpStatus status) {
  switch (status) {
    case QpStatus::kOptimal:
      return "optimal";
    case QpStatus::kInfeasible:
      return "infeasible";
    case QpStatus::kIterationLimit:
      return "iteration limit";
  }
  return "?";
}

// The invariant of the method: with the q active constraints' normals N
// (columns, in active order), J^T N = [R; 0] with R upper triangular q x q,
// and J J^T = H^-1. The first q columns of J span H^-1 N, the others the
// directions that keep every active constraint as it is.
QpResult SolveDiagonalQp(const DiagonalQp& qp, const QpOptions& options) {
  Validate(qp);
  const int n = static_cast<int>(qp.hessian_diag.size());
  const Constraints cons(qp);
  const int total = cons.count();
  const int max_iterations = options.max_iterations > 0 ? options.max_iterations : 10 * (n + total) + 10;

  QpResult out;
  out.x = -(qp.gradient.array() / qp.hessian_diag.array()).matrix();
  Eigen::MatrixXd j = qp.hessian_diag.cwiseSqrt().cwiseInverse().asDiagonal();
  Eigen::MatrixXd r = Eigen::MatrixXd::Zero(n, n);
  std::vector<int> active;  // constraint of each active position
  std::vector<double> u;    // multiplier of each active position
  std::vector<char> is_active(total, 0);
  Eigen::VectorXd d(n), z(n), step_dual(n), row_slack(cons.rows), reflector(n), jv(n);

  // Removes the constraint at active position l, restoring R's triangle.
  auto drop = [&](int l) {
    const int q = static_cast<int>(active.size());
    for (int c = l; c + 1 < q; ++c) r.col(c) = r.col(c + 1);
    r.col(q - 1).setZero();
    for (int c = l; c + 1 < q; ++c) {
      double cs, sn;
      Givens(r(c, c), r(c + 1, c), cs, sn);
      for (int k = c; k + 1 < q; ++k) {
        const double a = r(c, k), b = r(c + 1, k);
        r(c, k) = cs * a + sn * b;
        r(c + 1, k) = -sn * a + cs * b;
      }
      r(c + 1, c) = 0.0;
      RotateColumns(j, c, c + 1, cs, sn);
    }
    is_active[active[l]] = 0;
    active.erase(active.begin() + l);
    u.erase(u.begin() + l);
  };

  int iterations = 0;
  while (true) {
    // The most violated constraint, relative to its normal's length (the
    // general rows' slacks in one product).
    if (cons.rows > 0) row_slack.noalias() = cons.normals * out.x - qp.rhs;
    int p = -1;
    double worst = 0.0;
    for (int c = 0; c < total; ++c) {
      if (is_active[c]) continue;
      const double norm = cons.NormalNorm(c);
      const double slack = c < cons.rows ? row_slack[c] : cons.Slack(c, out.x);
      if (norm == 0.0) {
        if (slack < -options.feasibility_tolerance) {
          out.status = QpStatus::kInfeasible;  // 0 >= b > 0
          break;
        }
        continue;
      }
      const double s = slack / norm;
      if (s < -options.feasibility_tolerance && s < worst) {
        worst = s;
        p = c;
      }
    }
    if (out.status == QpStatus::kInfeasible) break;
    if (p < 0) {
      out.status = QpStatus::kOptimal;
      break;
    }
    double u_p = 0.0;  // the multiplier of p as it enters
    // Steps towards meeting p, dropping the constraints whose multiplier
    // would turn negative, until p is met (and joins) or nothing can.
    bool added = false;
    while (!added) {
      if (++iterations > max_iterations) {
        out.status = QpStatus::kIterationLimit;
        break;
      }
      const int q = static_cast<int>(active.size());
      cons.Project(p, j, d);
      z.noalias() = j.rightCols(n - q) * d.tail(n - q);
      if (q > 0) {
        step_dual.head(q) = r.topLeftCorner(q, q).triangularView<Eigen::Upper>().solve(d.head(q));
      }
      // Partial step: the first active multiplier to reach zero.
      double t1 = kInf;
      int l = -1;
      for (int k = 0; k < q; ++k) {
        if (step_dual[k] > 0.0 && u[k] / step_dual[k] < t1) {
          t1 = u[k] / step_dual[k];
          l = k;
        }
      }
      // Full step: p met.
      const double zn = cons.Dot(p, z);
      const double scale = cons.NormalNorm(p);
      double t2 = kInf;
      if (zn > 1e-14 * scale * scale) t2 = -cons.Slack(p, out.x) / zn;
      if (t1 == kInf && t2 == kInf) {
        out.status = QpStatus::kInfeasible;
        break;
      }
      const double t = std::min(t1, t2);
      for (int k = 0; k < q; ++k) u[k] -= t * step_dual[k];
      u_p += t;
      if (t2 != kInf) out.x += t * z;
      if (t == t2) {
        // p joins: one Householder reflection of J's last n - q columns maps
        // d's tail onto its first entry (one rank-1 update: the Givens
        // rotations of the textbook do the same in n - q passes over J);
        // R gains the column d[0..q].
        const int tail = n - q;
        if (tail > 1) {
          const double norm = d.tail(tail).norm();
          const double head = d[q] >= 0.0 ? -norm : norm;  // the reflected first entry, no cancellation
          reflector.head(tail) = d.tail(tail);
          reflector[0] -= head;
          const double vv = reflector.head(tail).squaredNorm();
          if (vv > 0.0) {
            auto jt = j.rightCols(tail);
            jv.noalias() = jt * reflector.head(tail);
            jt.noalias() -= (2.0 / vv) * jv * reflector.head(tail).transpose();
          }
          d.tail(tail).setZero();
          d[q] = head;
        }
        r.col(q).head(q + 1) = d.head(q + 1);
        active.push_back(p);
        u.push_back(u_p);
        is_active[p] = 1;
        added = true;
      } else {
        drop(l);
      }
    }
    if (!added) break;
  }
  out.iterations = iterations;
  out.row_multipliers = Eigen::VectorXd::Zero(cons.rows);
  out.box_multipliers = Eigen::VectorXd::Zero(n);
  for (size_t k = 0; k < active.size(); ++k) {
    const int c = active[k];
    if (c < cons.rows) {
      out.row_multipliers[c] = u[k];
    } else {
      out.box_multipliers[cons.var[c - cons.rows]] += cons.sgn[c - cons.rows] * u[k];
    }
  }
  return out;
}

}  // namespace vvc::grid
