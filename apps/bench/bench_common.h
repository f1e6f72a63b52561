// Shared helpers of the bench subcommands.
#pragma once

#include <algorithm>
#include <chrono>
#include <functional>
#include <vector>

namespace vvc::bench {

// Runs `body` `warmup` times, then `repetitions` times timing each call, and
// returns the median duration in microseconds.
inline double MedianMicros(const std::function<void()>& body, int warmup, int repetitions) {
  for (int i = 0; i < warmup; ++i) body();
  std::vector<double> samples(repetitions);
  for (int i = 0; i < repetitions; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    body();
    const auto t1 = std::chrono::steady_clock::now();
    samples[i] = std::chrono::duration<double, std::micro>(t1 - t0).count();
  }
  std::nth_element(samples.begin(), samples.begin() + repetitions / 2, samples.end());
  return samples[repetitions / 2];
}

}  // namespace vvc::bench
