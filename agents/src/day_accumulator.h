// Sums of one day's step records and update statistics: the one place a
// TrainingDay is made (training.cpp, evaluation.cpp). Private to agents.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "vvc/agents/baselines.h"
#include "vvc/agents/training.h"
#include "vvc/core/binary_record.h"

namespace vvc::agents::detail {

class DayAccumulator {
 public:
  // Which baselines the steps carry (TrainingStep::mbo / wmbo / volt_var /
  // droop: the BaselineActions given), whether the day records the cost (a
  // run with safety.mode projection or lagrangian) and the safety layer's
  // work (projection); the others stay NaN.
  DayAccumulator(const BaselineActions& baselines, bool has_cost, bool has_layer)
      : DayAccumulator(Has{baselines.mbo != nullptr, baselines.wmbo != nullptr, baselines.volt_var != nullptr,
                           baselines.droop != nullptr, has_cost, has_layer}) {}

  int steps() const { return steps_; }

  void Add(const TrainingStep& s, const std::vector<UpdateStats>& updates) {
    const grid::StepInfo &tr = s.train, &te = s.test;
    ++steps_;
    train_reward_ += tr.reward;
    test_reward_ += te.reward;
    loss_ += tr.loss_mw;
    test_loss_ += te.loss_mw;
    violated_ += tr.violated ? 1 : 0;
    test_violated_ += te.violated ? 1 : 0;
    pf_failures_ += tr.pf_ok() ? 0 : 1;
    vmin_ = std::min(vmin_, tr.vmin_pu);
    vmax_ = std::max(vmax_, tr.vmax_pu);
    test_vmin_ = std::min(test_vmin_, te.vmin_pu);
    test_vmax_ = std::max(test_vmax_, te.vmax_pu);
    mbo_.Add(s.mbo);
    wmbo_.Add(s.wmbo);
    volt_var_.Add(s.volt_var);
    droop_.Add(s.droop);
    if (has_.cost) {
      train_safety_.Add(tr);
      test_safety_.Add(te);
    }
    // A round's updates count once per step of the round, as the per-step
    // records show them (their mean is the same either way).
    for (const UpdateStats& u : updates) {
      if (std::isfinite(u.critic_loss)) critic_ += u.critic_loss, ++critic_n_;
      if (u.actor_updated && std::isfinite(u.actor_loss)) actor_ += u.actor_loss, ++actor_n_;
      if (std::isfinite(u.alpha)) alpha_ += u.alpha, ++alpha_n_;
    }
  }

  // The day so far, numbered `day`.
  TrainingDay Day(int day) const {
    TrainingDay d;
    d.day = day;
    d.steps = steps_;
    d.train_reward = train_reward_;
    d.test_reward = test_reward_;
    d.loss_mw = loss_;
    d.test_loss_mw = test_loss_;
    d.violation_rate = Rate(violated_);
    d.test_violation_rate = Rate(test_violated_);
    d.vmin = vmin_;
    d.vmax = vmax_;
    d.test_vmin = test_vmin_;
    d.test_vmax = test_vmax_;
    d.critic_loss = critic_n_ ? critic_ / critic_n_ : kNaN;
    d.actor_loss = actor_n_ ? actor_ / actor_n_ : kNaN;
    d.alpha = alpha_n_ ? alpha_ / alpha_n_ : kNaN;
    d.pf_failures = pf_failures_;
    // A baseline's day: its reward and loss sums and violation rate (NaN when not evaluated).
    auto baseline = [&](bool has, const Sums& x, double& reward, double& loss, double& rate) {
      if (!has) return;
      reward = x.reward;
      loss = x.loss;
      rate = Rate(x.violated);
    };
    baseline(has_.mbo, mbo_, d.mbo_reward, d.mbo_loss_mw, d.mbo_violation_rate);
    baseline(has_.wmbo, wmbo_, d.wmbo_reward, d.wmbo_loss_mw, d.wmbo_violation_rate);
    baseline(has_.volt_var, volt_var_, d.volt_var_reward, d.volt_var_loss_mw, d.volt_var_violation_rate);
    baseline(has_.droop, droop_, d.droop_reward, d.droop_loss_mw, d.droop_violation_rate);
    if (has_.cost) {
      d.cost = train_safety_.cost;
      d.test_cost = test_safety_.cost;
    }
    if (has_.layer) {
      d.corrected_rate = Rate(train_safety_.corrected);
      d.test_corrected_rate = Rate(test_safety_.corrected);
      d.correction_mvar = train_safety_.MeanCorrection();
      d.test_correction_mvar = test_safety_.MeanCorrection();
      d.unsafe_steps = train_safety_.unsafe;
      d.test_unsafe_steps = test_safety_.unsafe;
      d.safety_ms = steps_ ? 1e3 * train_safety_.seconds / steps_ : kNaN;
    }
    return d;
  }

  void Clear() { *this = DayAccumulator(has_); }

  void Save(core::RecordWriter& w) const {
    for (int v : {steps_, violated_, test_violated_, pf_failures_, critic_n_, actor_n_, alpha_n_,
                  mbo_.violated, wmbo_.violated})
      w.I64(v);
    for (double v : {train_reward_, test_reward_, loss_, test_loss_, vmin_, vmax_, test_vmin_, test_vmax_,
                     critic_, actor_, alpha_, mbo_.reward, mbo_.loss, wmbo_.reward, wmbo_.loss})
      w.F64(v);
    if (has_.cost) {  // only then: checkpoints of the paper's method are as before
      for (const SafetySums* x : {&train_safety_, &test_safety_}) {
        for (int v : {x->corrected, x->unsafe}) w.I64(v);
        for (double v : {x->cost, x->correction, x->seconds}) w.F64(v);
      }
    }
    for (const Sums* x : {&volt_var_, &droop_}) {  // since VVCTRAIN3 (training.cpp)
      w.I64(x->violated);
      for (double v : {x->reward, x->loss}) w.F64(v);
    }
  }
  // `local_sums`: the state holds the local baselines' sums (VVCTRAIN3).
  void Load(core::RecordReader& r, bool local_sums) {
    for (int* v : {&steps_, &violated_, &test_violated_, &pf_failures_, &critic_n_, &actor_n_, &alpha_n_,
                   &mbo_.violated, &wmbo_.violated})
      *v = static_cast<int>(r.I64());
    for (double* v :
         {&train_reward_, &test_reward_, &loss_, &test_loss_, &vmin_, &vmax_, &test_vmin_, &test_vmax_,
          &critic_, &actor_, &alpha_, &mbo_.reward, &mbo_.loss, &wmbo_.reward, &wmbo_.loss})
      *v = r.F64();
    if (has_.cost) {
      for (SafetySums* x : {&train_safety_, &test_safety_}) {
        for (int* v : {&x->corrected, &x->unsafe}) *v = static_cast<int>(r.I64());
        for (double* v : {&x->cost, &x->correction, &x->seconds}) *v = r.F64();
      }
    }
    if (!local_sums) return;
    for (Sums* x : {&volt_var_, &droop_}) {
      x->violated = static_cast<int>(r.I64());
      for (double* v : {&x->reward, &x->loss}) *v = r.F64();
    }
  }

 private:
  struct Sums {
    double reward = 0, loss = 0;
    int violated = 0;
    void Add(const grid::StepInfo& s) {
      reward += s.reward;
      loss += s.loss_mw;
      violated += s.violated ? 1 : 0;
    }
  };
  struct SafetySums {
    double cost = 0, correction = 0, seconds = 0;
    int corrected = 0, unsafe = 0;
    void Add(const grid::StepInfo& s) {
      cost += s.violation_pu;
      seconds += s.safety_seconds;
      if (s.safety_status != grid::SafetyStatus::kSafe) {
        corrected += s.correction_mvar > 0.0 ? 1 : 0;
        correction += s.correction_mvar;
        unsafe += s.safety_status == grid::SafetyStatus::kCorrected ? 0 : 1;
      }
    }
    double MeanCorrection() const { return corrected ? correction / corrected : 0.0; }
  };
  double Rate(int count) const { return steps_ ? static_cast<double>(count) / steps_ : 0.0; }

  struct Has {
    bool mbo, wmbo, volt_var, droop, cost, layer;
  };
  explicit DayAccumulator(const Has& has) : has_(has) {}

  Has has_;
  int steps_ = 0, violated_ = 0, test_violated_ = 0, pf_failures_ = 0;
  double train_reward_ = 0, test_reward_ = 0, loss_ = 0, test_loss_ = 0;
  double vmin_ = INFINITY, vmax_ = -INFINITY, test_vmin_ = INFINITY, test_vmax_ = -INFINITY;
  double critic_ = 0, actor_ = 0, alpha_ = 0;
  int critic_n_ = 0, actor_n_ = 0, alpha_n_ = 0;
  Sums mbo_, wmbo_, volt_var_, droop_;
  SafetySums train_safety_, test_safety_;
};

}  // namespace vvc::agents::detail
