// Time series that drive a feeder: per-unit profiles and the scenarios built
// from them (see scenario.h for the Scenario contract).
//
// A Profiles value holds, per 15-minute step, a load multiplier (of each
// bus's nominal P and Q) and an IB-ER generation in per unit of the IB-ER's
// p_max_mw, either one column shared by all buses / IB-ERs or one column per
// bus / IB-ER. BuildScenario repeats the profiles over whole days and applies
// the paper's noise: every step is multiplied by an independent U(low, high)
// draw (default U(0.8, 1.2), "20 % uniform noise") per bus load and per IB-ER.
//
// Built-in daily shapes (no files needed): a five-harmonic Fourier series
// fitted to a typical measured day (the authors' public 96-step day):
//   load: mean 0.565, minimum 0.24 at about 02:30, morning peak 0.93 at about
//         10:45, a midday dip to 0.53, evening peak 0.86 at about 16:45;
//   generation: mean 0.44, minimum 0.05 at about 02:15 (not zero at night, as
//         the authors' profile), peak 0.95 at about 14:30.
// Optional day-to-day variation (off by default): a seasonal load level
// 1 + A cos(2 pi (day - peak_day) / 365) and a per-day "cloudiness" factor
// 1 - c u_day on generation, u_day ~ U(0, 1).
//
// Noise determinism: one Rng(seed) (core/rng.h); for each step t in order,
// one draw per bus (bus order), then one per IB-ER (device order); the
// cloudiness draws, one per day, come from Rng(seed, /*stream=*/1).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vvc/grid/network.h"
#include "vvc/grid/npy.h"
#include "vvc/grid/scenario.h"

namespace vvc::grid {

struct Profiles {
  int num_steps = 0;
  int load_columns = 1;      // 1 (all buses) or one per bus
  int gen_columns = 1;       // 1 (all IB-ERs) or one per IB-ER
  std::vector<double> load;  // [t * load_columns + c], multiplier of nominal load, >= 0
  std::vector<double> gen;   // [t * gen_columns + c], per unit of p_max_mw (finite; may be
                             // slightly negative, as the authors' gen96 at 01:30)
};

// The built-in daily shapes, 96 values each (see above).
std::vector<double> BuiltinDailyLoadShape();
std::vector<double> BuiltinDailyGenerationShape();
// One day of the built-in shapes, one column each.
Profiles BuiltinProfiles();

// Profiles from arrays of shape (T,) or (T, 1) or (T, columns): loads with 1
// or network.BusCount() columns, generation with 1 or the number of IB-ERs.
// T must be the same for both and a whole number of 96-step days. Throws
// core::InputError naming `load_source` / `gen_source` and the problem (wrong
// shape, negative load with its index).
Profiles ProfilesFromArrays(const NpyArray& load, const std::string& load_source, const NpyArray& gen,
                            const std::string& gen_source, const Network& network);
// Reads two .npy files (see npy.h for the accepted formats).
Profiles ReadProfilesNpy(const std::string& load_path, const std::string& gen_path, const Network& network);

// Reads a CSV file with a header row; `load_columns` names 1 or BusCount()
// columns and `gen_columns` 1 or one per IB-ER (e.g. {"load96"} and {"gen96"}
// for a file like the authors' profile96_one_day.csv). Other columns are
// ignored. Errors name the file, line and column.
Profiles ReadProfilesCsv(const std::string& path, const std::vector<std::string>& load_columns,
                         const std::vector<std::string>& gen_columns, const Network& network);

struct ScenarioOptions {
  // Days of the scenario; the profiles are repeated cyclically (a one-day
  // profile becomes the same day every day). 0: the profiles' own length.
  int num_days = 0;
  double noise_low = 0.8;   // multiplicative U(noise_low, noise_high) noise;
  double noise_high = 1.2;  // low = high = 1 gives the profiles unchanged
  std::uint64_t seed = 0;
  // Only days [0, noisy_days) get noise (the authors: 370); -1 for all days.
  int noisy_days = -1;
  double seasonal_load_amplitude = 0.0;  // A, in [0, 1)
  int seasonal_peak_day = 15;            // day of the year of the highest load
  double cloudiness = 0.0;               // c, in [0, 1]
  // Every load multiplier and every IB-ER active power times these (after
  // the noise): another load level, or more PV than the network was built
  // for (IB-ER powers may then exceed p_max_mw; the reactive limits stay).
  // A distribution shift for evaluation (docs/EXPERIMENT_AXES.md). In (0, 10].
  double load_scale = 1.0;
  double pv_scale = 1.0;

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// The scenario of `network` (whose IB-ERs give p_max_mw) driven by `profiles`.
Scenario BuildScenario(const Network& network, const Profiles& profiles, const ScenarioOptions& options);
// BuildScenario with BuiltinProfiles(); num_days = 0 means 401 days here.
Scenario BuiltinScenario(const Network& network, const ScenarioOptions& options);

// Whole days [first_day, first_day + num_days) of a scenario.
struct DayRange {
  int first_day = 0;
  int num_days = 0;
  int FirstStep() const { return first_day * kStepsPerDay; }
  int EndStep() const { return (first_day + num_days) * kStepsPerDay; }
};
struct DaySplit {
  DayRange train;
  DayRange test;
};
// Training days [0, train_days) and test days [train_days, NumDays()).
// Throws core::InputError if train_days is not in [1, NumDays()].
DaySplit SplitDays(const Scenario& scenario, int train_days = 300);

// The largest load multiplier a scenario may hold, and the largest IB-ER
// power as a multiple of its capacity (a sanity bound: 1e300 is a typo).
inline constexpr double kMaxProfileMultiplier = 100.0;

// Throws core::InputError if `scenario` does not fit `network` (columns) or
// holds a non-finite value, a negative load multiplier or IB-ER power, or one
// above kMaxProfileMultiplier (x the capacity); `source` names it.
void ValidateScenario(const Scenario& scenario, const Network& network, const std::string& source);

}  // namespace vvc::grid
