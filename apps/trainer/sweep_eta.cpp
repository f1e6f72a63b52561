#include "sweep_eta.h"

#include <algorithm>
#include <map>

namespace vvc::apps {

double EstimateSecondsLeft(const std::vector<TrialProgress>& trials, double slots) {
  struct Rate {
    double seconds = 0, steps = 0;
  };
  std::map<std::string, Rate> rates;
  for (const TrialProgress& t : trials) {
    const double paid_steps = t.steps_done - std::max(t.free_steps, t.steps_before);
    if (t.seconds > 0 && paid_steps > 0) {
      rates[t.kind].seconds += t.seconds;
      rates[t.kind].steps += paid_steps;
    }
  }
  if (rates.empty()) return -1;
  double slowest = 0;
  for (const auto& [kind, r] : rates) slowest = std::max(slowest, r.seconds / r.steps);
  double total = 0, longest = 0;
  int trials_left = 0;
  for (const TrialProgress& t : trials) {
    const double steps_left = t.steps - std::max(t.steps_done, std::min(t.free_steps, t.steps));
    if (t.steps <= 0 || steps_left <= 0) continue;
    const auto it = rates.find(t.kind);
    const double seconds = steps_left * (it == rates.end() ? slowest : it->second.seconds / it->second.steps);
    total += seconds;
    longest = std::max(longest, seconds);
    ++trials_left;
  }
  if (trials_left == 0) return 0;
  return std::max(longest, total / std::clamp(slots, 1.0, static_cast<double>(trials_left)));
}

}  // namespace vvc::apps
