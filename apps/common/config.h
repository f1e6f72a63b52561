// The configuration every door reads: YAML (a file, --set overrides, or a
// Python dict given as a YAML node) -> TrainerConfig, the experiment's
// options (experiment/options.h) and the run directory's (run.name and the
// checkpoint, export and logging keys), and back (ToYaml: config.yaml).
//
// The schema (ConfigSchema()) lists every key once: how it is read (type) and
// written back, and the options field it sets; the loader (LoadTrainerConfig)
// and the writer (ToYaml) both iterate it, and configs/README.md documents
// the same keys (a test compares the three). Unknown keys, removed keys and
// wrong types are core::InputError naming the file, the key and what is
// allowed. Every rule about values (ranges, keys that go together) is
// ExperimentOptions::Validate()'s or a library Options' Validate(): the
// loader runs them and names the key their message is about.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vvc/experiment/options.h"
#include "vvc/experiment/session.h"
#include "yaml_reader.h"

namespace vvc::apps {

// The built-in feeders network.feeder accepts (experiment::FeederNames).
const std::vector<std::string>& FeederNames();

struct TrainerConfig {
  std::string source;              // the YAML file (or "<dict>")
  experiment::SessionOptions run;  // run.name, checkpoint_every_days, export_policy, log_every_steps
  experiment::ExperimentOptions experiment;  // every other key (run.seed, max_steps, baselines included)
};

struct ConfigKey {
  std::string key;  // dotted: "agent.batch_size"
  // Reads the key (its default: the field's current value) and checks its
  // type and range; errors name the reader's file and the key.
  std::function<void(YamlReader&, TrainerConfig&)> read;
  // The value as YAML text that `read` gives back unchanged.
  std::function<std::string(const TrainerConfig&)> write;
  // For a key read into a library's Options: that field's name as the
  // library's Validate() messages spell it ("cv", "actor_lr"), which is how a
  // library's complaint is traced back to the key. Empty for the others
  // (ExperimentOptions::Validate names them by their keys).
  std::string library_field;
};
// safety.mode of a configuration ("none", "projection", "lagrangian"): the
// key's value, from the two options fields it sets.
std::string SafetyModeName(const TrainerConfig& config);

// Every key, grouped by section, in the order ToYaml writes them.
const std::vector<ConfigKey>& ConfigSchema();

// Keys of earlier versions that are errors now, saying why they went.
struct RemovedConfigKey {
  std::string key;
  std::string why;
};
const std::vector<RemovedConfigKey>& RemovedConfigKeys();

// Reads every key of the schema, rejects removed and unknown keys, calls
// `complete` (when given: what no YAML holds, a caller's network or
// profiles), then ExperimentOptions::Validate() (its message given the file
// and the key).
TrainerConfig LoadTrainerConfig(YamlReader& reader,
                                const std::function<void(TrainerConfig&)>& complete = nullptr);
// The resolved configuration (every key of the schema, defaults included) as
// YAML; loading it again gives the same TrainerConfig.
std::string ToYaml(const TrainerConfig& config);

// A configuration file with "key=value" overrides (values parsed as YAML).
TrainerConfig LoadConfigFile(const std::string& path, const std::vector<std::string>& overrides = {});
// The configuration a run directory was started with (its config.yaml), with
// overrides; InputError when the directory holds no config.yaml.
TrainerConfig LoadRunConfig(const std::string& run_dir, const std::vector<std::string>& overrides = {});
// The configuration to resume a run with: LoadRunConfig, where only run.*
// keys (length, logging, checkpoints) may be overridden, since anything else
// would change the experiment mid-way. InputError naming the key otherwise.
TrainerConfig LoadResumeConfig(const std::string& run_dir, const std::vector<std::string>& overrides);

// The session of a run of `config` in `dir` (its config.yaml text: ToYaml).
experiment::SessionRequest SessionRequestOf(const TrainerConfig& config, const std::string& dir,
                                            experiment::RunDirectory::Mode mode);

}  // namespace vvc::apps
