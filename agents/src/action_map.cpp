#include "vvc/agents/action_map.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "vvc/core/error.h"

namespace vvc::agents {

const char* ToString(ActionMapKind kind) {
  switch (kind) {
    case ActionMapKind::kLinear:
      return "linear";
    case ActionMapKind::kResidual:
      return "residual";
    case ActionMapKind::kResidualWide:
      return "residual_wide";
  }
  return "?";
}

ActionMapKind ParseActionMapKind(const std::string& name) {
  if (name == "linear") return ActionMapKind::kLinear;
  if (name == "residual") return ActionMapKind::kResidual;
  if (name == "residual_wide") return ActionMapKind::kResidualWide;
  throw core::InputError("action map kind '" + name + "' is not one of linear, residual, residual_wide");
}

void ActionMapOptions::Validate() const {
  if (!(lambda >= 0.0 && lambda <= 1.0)) {
    throw core::InputError("action map lambda must be in [0, 1], got " + std::to_string(lambda));
  }
}

ResidualInterval DynamicResidualBounds(double a_m, double a_min, double a_max, double lambda) {
  const double delta = lambda * (a_max - a_min) / 2.0;
  ResidualInterval r;
  r.lo = -delta - std::min(a_m - delta - a_min, 0.0);
  r.hi = delta - std::max(a_m + delta - a_max, 0.0);
  return r;
}

ResidualInterval WideResidualBounds(double a_m, double a_min, double a_max) {
  return ResidualInterval{a_min - a_m, a_max - a_m};
}

double MapToInterval(double p, double lo, double hi) {
  const double k = (hi - lo) / 2.0;
  const double b = (hi + lo) / 2.0;
  return k * p + b;
}

ActionMap::ActionMap(std::vector<double> a_min, std::vector<double> a_max, ActionMapOptions options)
    : a_min_(std::move(a_min)), a_max_(std::move(a_max)), options_(options) {
  options_.Validate();
  if (a_min_.empty()) throw core::InputError("action map: no action components (a_min is empty)");
  if (a_min_.size() != a_max_.size()) {
    throw core::InputError("action map: a_min has " + std::to_string(a_min_.size()) +
                           " components but a_max has " + std::to_string(a_max_.size()));
  }
  for (size_t i = 0; i < a_min_.size(); ++i) {
    if (!std::isfinite(a_min_[i]) || !std::isfinite(a_max_[i]) || !(a_min_[i] <= a_max_[i])) {
      throw core::InputError("action map: component " + std::to_string(i) +
                             " needs finite a_min <= a_max, got [" + std::to_string(a_min_[i]) + ", " +
                             std::to_string(a_max_[i]) + "]");
    }
  }
}

void ActionMap::Map(const double* pre_action, const double* reference, double* action) const {
  if (NeedsReference() && reference == nullptr) {
    throw core::InputError(std::string("action map '") + ToString(options_.kind) +
                           "' needs the reference action a_m, got none");
  }
  const int n = dim();
  for (int i = 0; i < n; ++i) {
    const double lo = a_min_[i], hi = a_max_[i];
    const double p = std::clamp(pre_action[i], -1.0, 1.0);
    double a = 0.0;
    if (options_.kind == ActionMapKind::kLinear) {
      a = MapToInterval(p, lo, hi);
    } else {
      const double a_m = std::clamp(reference[i], lo, hi);
      const ResidualInterval r = options_.kind == ActionMapKind::kResidual
                                     ? DynamicResidualBounds(a_m, lo, hi, options_.lambda)
                                     : WideResidualBounds(a_m, lo, hi);
      a = a_m + MapToInterval(p, r.lo, r.hi);
    }
    action[i] = std::clamp(a, lo, hi);
  }
}

void ActionMap::LinearPreAction(const double* action, double* pre_action) const {
  for (int i = 0; i < dim(); ++i) {
    const double lo = a_min_[i], hi = a_max_[i];
    const double k = (hi - lo) / 2.0, b = (hi + lo) / 2.0;
    pre_action[i] = k > 0.0 ? std::clamp((std::clamp(action[i], lo, hi) - b) / k, -1.0, 1.0) : 0.0;
  }
}

void ActionMap::MapBatch(int n, const double* pre_actions, const double* references, double* actions) const {
  if (NeedsReference() && references == nullptr) {
    throw core::InputError(std::string("action map '") + ToString(options_.kind) +
                           "' needs the reference actions a_m, got none");
  }
  const int d = dim();
  for (int j = 0; j < n; ++j) {
    Map(pre_actions + static_cast<size_t>(j) * d,
        references ? references + static_cast<size_t>(j) * d : nullptr, actions + static_cast<size_t>(j) * d);
  }
}

}  // namespace vvc::agents
