#include "vvc/grid/sparse_lu.h"

#include <klu.h>

#include <Eigen/Core>
#include <cmath>

namespace vvc::grid {

struct SparseLu::Impl {
  int n = 0;
  std::vector<int> col_ptr;
  std::vector<int> row_idx;
  klu_symbolic* symbolic = nullptr;
  klu_numeric* numeric = nullptr;
  klu_common common;
  double fresh_rcond = 0.0;  // of the last factorisation with fresh pivoting

  Impl() {
    klu_defaults(&common);
    // The Newton Jacobians of power flow are well scaled (per unit); KLU's row
    // scaling and BTF pre-ordering cost more than they return here.
    common.scale = -1;
    common.btf = 0;
  }
  ~Impl() {
    FreeNumeric();
    if (symbolic != nullptr) klu_free_symbolic(&symbolic, &common);
  }
  void FreeNumeric() {
    if (numeric != nullptr) klu_free_numeric(&numeric, &common);
    numeric = nullptr;
  }
};

SparseLu::SparseLu() : impl_(std::make_unique<Impl>()) {}
SparseLu::~SparseLu() = default;

bool SparseLu::analysed() const { return impl_->symbolic != nullptr; }

LuStatus SparseLu::Analyze(int n, const std::vector<int>& col_ptr, const std::vector<int>& row_idx) {
  Impl& m = *impl_;
  m.FreeNumeric();
  if (m.symbolic != nullptr) klu_free_symbolic(&m.symbolic, &m.common);
  m.n = n;
  m.col_ptr = col_ptr;
  m.row_idx = row_idx;
  m.symbolic = klu_analyze(m.n, m.col_ptr.data(), m.row_idx.data(), &m.common);
  return m.symbolic != nullptr ? LuStatus::kOk : LuStatus::kFailed;
}

LuStatus SparseLu::Factor(const double* values) {
  Impl& m = *impl_;
  if (m.symbolic == nullptr) return LuStatus::kFailed;
  // KLU's interface is not const-correct; it does not modify the values.
  double* ax = const_cast<double*>(values);
  if (m.numeric != nullptr) {
    const int ok = klu_refactor(m.col_ptr.data(), m.row_idx.data(), ax, m.symbolic, m.numeric, &m.common);
    if (ok && m.common.status == KLU_OK) {
      // Refactor reuses the old pivot order; accept it while it stays well
      // conditioned, or no worse than 1e-3 of what fresh pivoting gave (a
      // matrix whose own condition is poor: a floating delta winding tied to
      // ground only by its anti-float reactance), otherwise pivot afresh.
      klu_rcond(m.symbolic, m.numeric, &m.common);
      const double rcond = m.common.rcond;
      if (std::isfinite(rcond) && (rcond > 1e-12 || rcond > 1e-3 * m.fresh_rcond)) return LuStatus::kOk;
    }
    m.FreeNumeric();
  }
  m.numeric = klu_factor(m.col_ptr.data(), m.row_idx.data(), ax, m.symbolic, &m.common);
  if (m.numeric == nullptr) {
    return m.common.status == KLU_SINGULAR ? LuStatus::kSingular : LuStatus::kFailed;
  }
  klu_rcond(m.symbolic, m.numeric, &m.common);
  m.fresh_rcond = std::isfinite(m.common.rcond) ? m.common.rcond : 0.0;
  return LuStatus::kOk;
}

LuStatus SparseLu::Solve(double* rhs) {
  Impl& m = *impl_;
  if (m.numeric == nullptr) return LuStatus::kFailed;
  const int ok = klu_solve(m.symbolic, m.numeric, m.n, 1, rhs, &m.common);
  return ok ? LuStatus::kOk : LuStatus::kFailed;
}

LuStatus SparseLu::Solve(double* rhs, int count) {
  Impl& m = *impl_;
  if (m.numeric == nullptr || count < 0) return LuStatus::kFailed;
  if (count == 0) return LuStatus::kOk;
  const int ok = klu_solve(m.symbolic, m.numeric, m.n, count, rhs, &m.common);
  return ok ? LuStatus::kOk : LuStatus::kFailed;
}

std::string LinearAlgebraVersions() {
  return "klu " + std::to_string(KLU_MAIN_VERSION) + "." + std::to_string(KLU_SUB_VERSION) + "." +
         std::to_string(KLU_SUBSUB_VERSION) + ", eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." +
         std::to_string(EIGEN_MAJOR_VERSION) + "." + std::to_string(EIGEN_MINOR_VERSION);
}

}  // namespace vvc::grid
