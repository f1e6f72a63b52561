#include "vvc/agents/evaluation.h"

#include <optional>
#include <string>

#include "baseline_set.h"
#include "day_accumulator.h"
#include "vvc/core/error.h"

namespace vvc::agents {

std::vector<TrainingDay> EvaluateDays(const grid::Environment& prototype, const PolicyFunction& policy,
                                      const EvaluationOptions& options) {
  grid::DayRange days = options.days;
  const int scenario_days = prototype.scenario().NumDays();
  if (days.num_days == 0) days = grid::DayRange{0, scenario_days};
  if (days.first_day < 0 || days.num_days < 1 || days.first_day + days.num_days > scenario_days) {
    throw core::InputError("evaluation days [" + std::to_string(days.first_day) + ", " +
                           std::to_string(days.first_day + days.num_days) +
                           ") are not within the scenario's " + std::to_string(scenario_days) + " days");
  }
  if (!policy) throw core::InputError("evaluation: no policy");
  grid::Environment env = prototype.Clone();
  detail::Baselines baselines(env, options.baselines);
  detail::DayAccumulator day(options.baselines, /*has_cost=*/env.options().safety_projection,
                             /*has_layer=*/env.options().safety_projection);
  std::vector<double> q(env.ActionDim());
  std::vector<TrainingDay> rows;
  for (int d = days.first_day; d < days.first_day + days.num_days; ++d) {
    env.Reset(d * grid::kStepsPerDay);
    for (int k = 0; k < grid::kStepsPerDay; ++k) {
      TrainingStep s;
      s.step = env.step();
      policy(env, q.data());
      s.train = s.test = env.Step(q.data());
      baselines.Fill(s);
      day.Add(s, {});
    }
    rows.push_back(day.Day(static_cast<int>(rows.size())));
    day.Clear();
  }
  return rows;
}

}  // namespace vvc::agents
