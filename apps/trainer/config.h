// The trainer's configuration: YAML -> validated plain structs.
//
// The schema (ConfigSchema()) lists every key once: how it is read into a
// TrainerConfig (type, allowed values) and how it is written back. The loader
// (LoadTrainerConfig) and the resolved-config writer (ToYaml) both iterate
// it, and configs/README.md documents the same keys (a test compares the
// three). Unknown keys, removed keys, wrong types and out-of-range values are
// core::InputError naming the file, the key and what is allowed.
//
// Keys that map onto a library's Options are read straight into that
// Options struct, which holds their default (each default exists once) and
// whose own Validate() checks them (its message then names the file and the
// key): grid::DeviceOptions (network.iber_*, svc_*, q_limit),
// grid::ScenarioOptions (scenario.seed, seasonal_amplitude, cloudiness; noise
// maps onto noise_low / noise_high), grid::EnvironmentOptions (env.*),
// agents::TrainingOptions with its SacOptions and Td3Options
// (algorithm.name, algorithm.lambda, agent.*, workers.*). The other keys
// (run.*, network.feeder, case_file, device buses, scenario.source, files and
// days, algorithm.rx_scale, opf_mode, cache_*) are the trainer's own.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vvc/agents/options.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/network.h"
#include "vvc/grid/profiles.h"
#include "yaml_reader.h"

namespace vvc::apps {

// The built-in feeders network.feeder accepts.
const std::vector<std::string>& FeederNames();

struct NetworkConfig {
  std::string feeder = "ieee33";  // built-in feeder, or "" with case_file
  std::string case_file;          // MATPOWER file (then iber_buses/svc_buses are required)
  std::vector<int> iber_buses;    // 0-based; empty: the paper's placement of the feeder
  std::vector<int> svc_buses;
  grid::DeviceOptions devices;  // ratings of the devices placed
};

struct ScenarioConfig {
  std::string source = "builtin";  // builtin | npy | csv
  std::string load_file;           // npy: load profile; csv: the profile file
  std::string gen_file;            // npy: generation profile
  std::string csv_load_column = "load96";
  std::string csv_gen_column = "gen96";
  int train_days = 300;
  int test_days = 10;
  // U(1 - noise, 1 + noise): the half-width of ScenarioOptions' band
  // [noise_low, noise_high], whose default 0.8..1.2 it equals (a test checks;
  // a double computed from the band would print as 0.19999999999999996).
  double noise = 0.2;
  // seed, seasonal_load_amplitude, cloudiness; num_days and the noise band
  // are set from the keys above when the scenario is built.
  grid::ScenarioOptions options;
};

// The trainer's own keys of the algorithm section (name and lambda are
// TrainingOptions').
struct AlgorithmConfig {
  double rx_scale = 0.0;          // reference model R, X factor; 0: the feeder's default (1.5 / 1.3)
  std::string opf_mode = "soft";  // soft | hard
  std::string cache_dir;          // reference-action cache; "": the user's cache directory
  int cache_jobs = 2;             // processes that build a missing cache
};

struct RunConfig {
  std::string name = "run";
  std::uint64_t seed = 0;  // the training's seed (TrainingOptions::seed and the learners')
  int checkpoint_every_days = 10;
  bool export_policy = true;
  // MBO and WMBO evaluated beside every step (agents/baselines.h): days.csv's
  // mbo_* / wmbo_* columns, summary.yaml's baselines and the closing table.
  bool baselines = true;
  int log_every_steps = 96;
  int max_steps = 0;  // stop after this many steps (0: train_days * 96), for quick runs
};

struct TrainerConfig {
  std::string source;  // the YAML file
  RunConfig run;
  NetworkConfig network;
  ScenarioConfig scenario;
  grid::EnvironmentOptions env;
  AlgorithmConfig algorithm;
  // algorithm.name, algorithm.lambda, agent.*, workers.*. The keys shared by
  // both learners (agent.hidden, batch_size, learning rates, gamma, tau,
  // threads, gemm) set training.sac and training.td3 alike. total_steps,
  // seed, train_days and the testing hook are set when a run starts.
  agents::TrainingOptions training;

  int TotalSteps() const;  // steps the run trains for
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
  // library's complaint is traced back to the key. Empty for the trainer's own keys.
  std::string library_field;
};
// Every key, grouped by section, in the order ToYaml writes them.
const std::vector<ConfigKey>& ConfigSchema();

// Keys of earlier versions that are errors now, saying why they went.
struct RemovedConfigKey {
  std::string key;
  std::string why;
};
const std::vector<RemovedConfigKey>& RemovedConfigKeys();

// Reads and validates every key of the schema, then the checks across keys;
// rejects removed and unknown keys.
TrainerConfig LoadTrainerConfig(YamlReader& reader);
// The resolved configuration (every key of the schema, defaults included) as
// YAML; loading it again gives the same TrainerConfig.
std::string ToYaml(const TrainerConfig& config);

}  // namespace vvc::apps
