// Pre-action -> action mappings of the paper, in plain doubles (no LibTorch):
// the one definition of them in the code base (the environment takes
// set-points in MVAr; the residual policy, the trainer and the exported
// policy map through this class).
//
//  - kLinear (paper eq. linear_map): a = k a_p + b, k = (a_max - a_min)/2,
//    b = (a_max + a_min)/2. Used by SAC and TD3.
//  - kResidual (WM-SAC, eqs. clip_action_space and map_clip_action_space):
//    delta = lambda delta_o, delta_o = (a_max - a_min)/2,
//      delta_lo = -delta - min(a_m - delta - a_min, 0)
//      delta_hi =  delta - max(a_m + delta - a_max, 0)
//      a_r = k a_rp + b, k = (delta_hi - delta_lo)/2, b = (delta_hi + delta_lo)/2
//      a = a_m + a_r, which lies in [a_min, a_max] for a_m in [a_min, a_max].
//    lambda = 0 gives a = a_m (the reference OPF).
//  - kResidualWide (WM-SAC-W, the paper's ablation): the residual space is
//    [a_min - a_m, a_max - a_m] (no reduction). With the same k, b this is
//    algebraically the linear map of a_rp: the applied action does not depend
//    on a_m (what the paper's ablation shows: the gain comes only from the
//    smaller action space).
//
// Contracts: pre-actions are expected in [-1, 1] (tanh output; |a_p| = 1 can
// occur through float rounding) and are clamped to it; the reference action
// a_m is clamped to [a_min, a_max] first (an OPF solution may overshoot its
// bounds by the solver's tolerance); the returned action is clamped to
// [a_min, a_max] to absorb rounding (the formulas already guarantee the box up
// to rounding). A component with a_min == a_max (a device without reactive
// range) always maps to a_min, and its LinearPreAction is 0. NaN inputs propagate to the output (the learner
// reports non-finite networks as a status before they act). Units are those of a_min/a_max (MVAr for this
// project). Thread-safety: an ActionMap is immutable after construction; any number of threads may call its
// const methods.
#pragma once

#include <string>
#include <vector>

namespace vvc::agents {

enum class ActionMapKind { kLinear, kResidual, kResidualWide };
const char* ToString(ActionMapKind kind);
// Parses "linear", "residual" or "residual_wide"; throws core::InputError otherwise.
ActionMapKind ParseActionMapKind(const std::string& name);

struct ActionMapOptions {
  ActionMapKind kind = ActionMapKind::kLinear;
  // Residual-space scale of kResidual, delta = lambda * (a_max - a_min)/2; in [0, 1].
  double lambda = 1.0;

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// Residual bounds [lo, hi] of one action component (paper eq. clip_action_space
// for kResidual; [a_min - a_m, a_max - a_m] for kResidualWide).
struct ResidualInterval {
  double lo = 0.0;
  double hi = 0.0;
};
ResidualInterval DynamicResidualBounds(double a_m, double a_min, double a_max, double lambda);
ResidualInterval WideResidualBounds(double a_m, double a_min, double a_max);

// k * p + b with k = (hi - lo)/2, b = (hi + lo)/2: maps [-1, 1] onto [lo, hi].
double MapToInterval(double p, double lo, double hi);

class ActionMap {
 public:
  // a_min and a_max: one entry per action component, finite, a_min <= a_max.
  // Throws core::InputError naming the component otherwise.
  ActionMap(std::vector<double> a_min, std::vector<double> a_max, ActionMapOptions options);

  int dim() const { return static_cast<int>(a_min_.size()); }
  const std::vector<double>& a_min() const { return a_min_; }
  const std::vector<double>& a_max() const { return a_max_; }
  const ActionMapOptions& options() const { return options_; }
  // True for the residual kinds, whose Map needs the reference action a_m.
  bool NeedsReference() const { return options_.kind != ActionMapKind::kLinear; }

  // One action: pre_action and action have dim() entries; reference (a_m) too
  // when NeedsReference(), else it is ignored and may be null.
  void Map(const double* pre_action, const double* reference, double* action) const;
  // The pre-action that the LINEAR map takes to `action` (clamped to the box
  // first): (a - b) / k, 0 where k = 0. How a model-based action (MBO, WMBO)
  // is stored as a pre-action.
  void LinearPreAction(const double* action, double* pre_action) const;
  // n actions, row-major [n][dim()] arrays.
  void MapBatch(int n, const double* pre_actions, const double* references, double* actions) const;

 private:
  std::vector<double> a_min_, a_max_;
  ActionMapOptions options_;
};

}  // namespace vvc::agents
