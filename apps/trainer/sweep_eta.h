// The sweep's estimate of the time left, from the speed of the trials so far.
#pragma once

#include <string>
#include <vector>

namespace vvc::apps {

struct TrialProgress {
  std::string kind;       // the algorithm: trials of one algorithm run at one speed
  double steps = 0;       // training steps of the whole trial (0: unknown, not estimated)
  double steps_done = 0;  // steps finished (all of them for a trial that is done)
  double seconds = -1;    // wall time steps_done took, or -1 when not known (a resumed attempt)
  double free_steps = 0;  // the first steps, taken as costing nothing (a learner's random-action steps)
  // Steps done before `seconds` started (a resumed attempt's checkpoint): not in its time.
  double steps_before = 0;
};

// Seconds until every trial has run its steps: each algorithm's seconds per
// step beyond the free ones (over the trials with a known time, once they are
// past their free steps) times the steps left beyond them, spread over
// `slots` parallel trials, and never less than the longest single trial left.
// An algorithm without a measured trial is taken as slow as the slowest one
// measured. Negative when nothing has been measured yet.
double EstimateSecondsLeft(const std::vector<TrialProgress>& trials, double slots);

}  // namespace vvc::apps
