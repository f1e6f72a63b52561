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
};

// Seconds until every trial has run its steps: each algorithm's seconds per
// step (over the trials with a known time) times the steps left, spread over
// `slots` parallel trials, and never less than the longest single trial left.
// An algorithm without a measured trial is taken as slow as the slowest one
// measured. Negative when nothing has been measured yet.
double EstimateSecondsLeft(const std::vector<TrialProgress>& trials, double slots);

}  // namespace vvc::apps
