// The baselines beside any run: the paper's model-based MBO (the OPF's action
// on the accurate model) and WMBO (on the inaccurate reference model), and
// two local controllers that need no model, the IEEE 1547 volt-var curve and
// a linear droop (grid/local_control.h; their equilibrium actions), evaluated
// step by step on the scenario steps a run visits, so that every days.csv row
// and summary says how a policy compares with the two on the same states.
//
// A baseline's result at scenario step t depends on t only (its action is
// the cached OPF optimum of step t), so it is evaluated as Reset(t) and
// Evaluate(a(t)) on a private environment: the reward, loss and voltages of
// step t's loads with that action, every solve started flat, so that the
// result is a function of t alone (and a resumed run reports the same
// baselines bit for bit). An MBO or WMBO run gets the same numbers at step t
// to the power flow's tolerance (its warm start differs).
//
// Cost: two power flows per step and baseline (tens of microseconds on the
// built-in feeders). Thread-safety: one thread per BaselineEvaluator.
#pragma once

#include <memory>

#include "vvc/agents/residual_policy.h"
#include "vvc/grid/environment.h"
#include "vvc/opf/reference_cache.h"

namespace vvc::agents {

// The actions behind each baseline, for the prototype's scenario; any may be
// null (that baseline is not evaluated).
struct BaselineActions {
  const opf::ReferenceActions* mbo = nullptr;       // OPF, accurate model
  const opf::ReferenceActions* wmbo = nullptr;      // OPF, reference model
  const opf::ReferenceActions* volt_var = nullptr;  // the volt-var curve's equilibria
  const opf::ReferenceActions* droop = nullptr;     // the droop's equilibria
};

class BaselineEvaluator {
 public:
  // Throws core::InputError when the actions do not cover the prototype's
  // scenario or its devices.
  BaselineEvaluator(const grid::Environment& prototype, const opf::ReferenceActions& actions);

  // The baseline's step t: its action (clipped to the device bounds) on step
  // t's loads. Throws core::InputError for a step outside the scenario.
  grid::StepInfo At(int t);

 private:
  grid::Environment env_;
  ReferenceTable table_;
};

}  // namespace vvc::agents
