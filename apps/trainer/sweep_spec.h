// The sweep spec: a base trainer config, overrides for every trial and axes
// whose product is the list of trials. Format (docs/SWEEPS.md):
//
//   base: wm_sac_ieee33.yaml          # relative to the spec file
//   set:                              # applied to every trial (nested or dotted keys)
//     scenario.train_days: 20
//     agent: {hidden: [64, 64]}
//   algorithm: [wm_sac]               # -> algorithm.name
//   feeder: [ieee33]                  # -> network.feeder
//   lambda: [0.0, 0.5, 1.0]           # -> algorithm.lambda
//   seed: [0, 1]                      # -> run.seed
//   axes:                             # any other config key
//     agent.batch_size: [64, 128]
//   extra:                            # more trials: each entry is a product of its own
//     - {algorithm: [mbo, sac], seed: [0, 1]}
//
// Trials are ordered with the first axis outermost (algorithm, feeder, lambda,
// seed, then `axes` in file order), the `extra` entries' trials after them; a
// trial's name joins its axis labels with '-', e.g.
// wm_sac-ieee33-lambda0.3-seed0, and does not depend on the other trials, so
// names stay stable when an axis gains values. A value that is a list (for a
// list-valued key) is written as a list of lists: agent.hidden: [[64, 64]].
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "config.h"

namespace vvc::apps {

// A config key and its value as YAML text, passed to the trainer as --set key=value.
using Override = std::pair<std::string, std::string>;

struct SweepAxis {
  std::string key;                  // config key, e.g. "algorithm.lambda"
  std::string column;               // index.csv column: lambda, seed, algorithm, feeder, or the key
  std::vector<std::string> values;  // YAML text of each value (as written in the spec)
  std::vector<std::string> labels;  // the value's part of trial names (file-name safe)
};

struct SweepSpec {
  std::string source;       // the spec file, as given
  std::string base_config;  // absolute path of the base trainer config
  std::vector<Override> set;
  std::vector<SweepAxis> axes;                // the main product
  std::vector<std::vector<SweepAxis>> extra;  // one product per `extra` entry
  // index.csv columns after run_dir: every swept key once, by first appearance.
  std::vector<std::string> columns;
  std::vector<std::string> column_keys;  // their config keys
  std::string base_algorithm;            // algorithm.name of the base config after `set` ("wm_sac" if absent)
};

struct Trial {
  int index = 0;
  std::string name;
  std::vector<std::string> column_values;  // one per spec column, "" where not swept
  std::vector<Override> overrides;         // `set`, then this trial's axis values
};

// Reads and checks the spec; throws core::InputError naming the file and key.
SweepSpec LoadSweepSpec(const std::string& path);
// Parses spec text; `source` names it in messages and relative paths resolve
// against `base_dir`.
SweepSpec ParseSweepSpec(const std::string& text, const std::string& source, const std::string& base_dir);

// The product of the axes (one trial when there are none), then the `extra`
// products. Throws core::InputError when two trials would get the same name.
std::vector<Trial> ExpandTrials(const SweepSpec& spec);

// What a trial's trainer is given onto the base config: the driver's
// defaults first (run.name = the trial's name, agent.threads 1,
// algorithm.cache_dir = `cache_dir`, the sweep's shared cache), so that the
// spec's `set` and axes can override them, then the trial's overrides.
std::vector<Override> TrialOverrides(const Trial& trial, const std::string& cache_dir);
// The trial's configuration: the base config with TrialOverrides. Throws
// core::InputError as the trainer would.
TrainerConfig TrialConfig(const SweepSpec& spec, const Trial& trial, const std::string& cache_dir);
// The reference-action caches the trial reads, as text (their directory and
// exact keys, experiment::PlanCaches): trials with equal groups read the
// same cache files, so one warm-up builds them; "" when it reads none.
std::string CacheGroup(const TrainerConfig& config);

// Value of `key` among `overrides` (the last one wins), or nullptr.
const std::string* FindOverride(const std::vector<Override>& overrides, const std::string& key);

}  // namespace vvc::apps
