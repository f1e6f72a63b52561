#include "vvc/agents/residual_policy.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "vvc/core/error.h"

namespace vvc::agents {

ReferenceTable::ReferenceTable(std::vector<double> q_mvar, std::vector<bool> solved,
                               const std::vector<double>& a_min, const std::vector<double>& a_max)
    : num_steps_(static_cast<int>(solved.size())),
      dim_(static_cast<int>(a_min.size())),
      q_mvar_(std::move(q_mvar)) {
  if (a_max.size() != a_min.size() || dim_ == 0 ||
      q_mvar_.size() != static_cast<size_t>(num_steps_) * static_cast<size_t>(dim_)) {
    throw core::InputError("reference actions: a table of " + std::to_string(q_mvar_.size()) +
                           " values for " + std::to_string(num_steps_) + " steps does not fit " +
                           std::to_string(a_min.size()) + " devices");
  }
  fallback_.assign(num_steps_, 0);
  for (int t = 0; t < num_steps_; ++t) {
    double* row = &q_mvar_[static_cast<size_t>(t) * dim_];
    for (int d = 0; d < dim_; ++d) {
      if (!std::isfinite(row[d])) {
        throw core::InputError("reference actions: non-finite value at step " + std::to_string(t) +
                               ", device " + std::to_string(d));
      }
      row[d] = std::clamp(row[d], a_min[d], a_max[d]);
    }
    if (!solved[t]) {
      fallback_[t] = 1;
      ++fallback_steps_;
    }
  }
}

ReferenceTable ReferenceTable::FromOpf(const opf::ReferenceActions& actions, const std::vector<double>& a_min,
                                       const std::vector<double>& a_max) {
  if (actions.num_devices != static_cast<int>(a_min.size()) ||
      actions.status.size() != static_cast<size_t>(actions.num_steps)) {
    throw core::InputError("reference actions: " + std::to_string(actions.num_steps) + " steps x " +
                           std::to_string(actions.num_devices) + " devices do not fit " +
                           std::to_string(a_min.size()) + " devices");
  }
  std::vector<bool> solved(actions.num_steps);
  for (int t = 0; t < actions.num_steps; ++t) solved[t] = actions.status[t] == opf::OpfStatus::kOptimal;
  return ReferenceTable(actions.q_mvar, std::move(solved), a_min, a_max);
}

const double* ReferenceTable::Row(int t) const {
  if (t < 0 || t >= num_steps_) {
    throw core::InputError("reference action: step " + std::to_string(t) + " is outside the table's " +
                           std::to_string(num_steps_) + " steps");
  }
  return &q_mvar_[static_cast<size_t>(t) * dim_];
}

bool ReferenceTable::Fallback(int t) const { return t >= 0 && t < num_steps_ && fallback_[t] != 0; }

ResidualPolicy::ResidualPolicy(ActionMap map, std::shared_ptr<const ReferenceTable> reference)
    : map_(std::move(map)), reference_(std::move(reference)) {
  if (map_.NeedsReference() && !reference_) {
    throw core::InputError(std::string("the ") + ToString(map_.options().kind) +
                           " action map needs reference actions, got none");
  }
  if (reference_ && reference_->dim() != map_.dim()) {
    throw core::InputError("reference actions have " + std::to_string(reference_->dim()) +
                           " devices, the action map " + std::to_string(map_.dim()));
  }
}

void ResidualPolicy::Compose(int n, const int* steps, const double* pre_actions, double* mvar) const {
  const int d = map_.dim();
  for (int i = 0; i < n; ++i) {
    const double* a_m = map_.NeedsReference() ? reference_->Row(steps[i]) : nullptr;
    map_.Map(pre_actions + static_cast<size_t>(i) * d, a_m, mvar + static_cast<size_t>(i) * d);
  }
}

void ResidualPolicy::ReferenceActions(int n, const int* steps, double* pre_actions, double* mvar) const {
  if (!reference_) throw core::InputError("model-based actions need reference actions, got none");
  const int d = map_.dim();
  for (int i = 0; i < n; ++i) {
    const double* a_m = reference_->Row(steps[i]);
    std::copy(a_m, a_m + d, mvar + static_cast<size_t>(i) * d);
    map_.LinearPreAction(a_m, pre_actions + static_cast<size_t>(i) * d);
  }
}

}  // namespace vvc::agents
