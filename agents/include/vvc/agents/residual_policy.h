// The action side of the paper's methods: a learner's pre-action turned into
// device set-points, with the reference OPF's action a_m where the method
// uses one (section IV of the paper). The environment knows nothing of this;
// the rollout pool steps with the set-points this component composes.
//
//  - ReferenceTable: a_m for every step of a scenario, from the opf
//    library's reference-action cache, clipped to the device bounds (an OPF
//    optimum may overshoot a bound by the solver's tolerance). Steps whose
//    OPF was not optimal hold opf's fallback (the last solved step's action
//    before them, or 0 clamped into the bounds: opf/reference_cache.h, the one
//    place that rule lives) and are flagged, so that runs can count them.
//  - ResidualPolicy: one ActionMap (action_map.h: linear for SAC/TD3, the
//    dynamic residual map for WM-SAC, the wide one for WM-SAC-W) and, for the
//    methods that use one, the table. Compose maps a batch of pre-actions of
//    states at scenario steps t_i onto set-points; ReferenceActions gives the
//    model-based methods' (MBO, WMBO) action, a_m itself.
//
// Thread-safety: both are immutable after construction; any number of
// threads may call their const methods.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "vvc/agents/action_map.h"
#include "vvc/opf/reference_cache.h"

namespace vvc::agents {

class ReferenceTable {
 public:
  // Rows [num_steps][a_min.size()] in MVAr; solved[t] = false marks a step
  // whose OPF failed (its row holds the fallback). Throws core::InputError
  // on sizes that disagree or a non-finite value.
  ReferenceTable(std::vector<double> q_mvar, std::vector<bool> solved, const std::vector<double>& a_min,
                 const std::vector<double>& a_max);
  // From the opf library's result: solved = (status == kOptimal).
  static ReferenceTable FromOpf(const opf::ReferenceActions& actions, const std::vector<double>& a_min,
                                const std::vector<double>& a_max);

  int num_steps() const { return num_steps_; }
  int dim() const { return dim_; }
  // a_m of scenario step t (dim() values, MVAr); throws core::InputError for
  // a step outside the table.
  const double* Row(int t) const;
  bool Fallback(int t) const;  // step t's OPF failed; its row is the fallback
  int fallback_steps() const { return fallback_steps_; }

 private:
  int num_steps_ = 0, dim_ = 0;
  std::vector<double> q_mvar_;
  std::vector<std::uint8_t> fallback_;
  int fallback_steps_ = 0;
};

class ResidualPolicy {
 public:
  // `reference` is required when map.NeedsReference() and for
  // ReferenceActions; it must have the map's dimension. Throws
  // core::InputError otherwise.
  ResidualPolicy(ActionMap map, std::shared_ptr<const ReferenceTable> reference);

  const ActionMap& map() const { return map_; }
  const ReferenceTable* reference() const { return reference_.get(); }
  bool Fallback(int t) const { return reference_ && reference_->Fallback(t); }

  // n rows: pre-actions [n][dim] of states at scenario steps steps[i] ->
  // set-points [n][dim], MVAr (map.Map with a_m = Row(steps[i])).
  void Compose(int n, const int* steps, const double* pre_actions, double* mvar) const;
  // The model-based action of n states: mvar = a_m of steps[i], and the
  // pre-action stored for it (map.LinearPreAction).
  void ReferenceActions(int n, const int* steps, double* pre_actions, double* mvar) const;

 private:
  ActionMap map_;
  std::shared_ptr<const ReferenceTable> reference_;
};

}  // namespace vvc::agents
