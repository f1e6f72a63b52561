// The trainer's configuration: YAML -> validated plain structs.
//
// The schema (ConfigSchema()) lists every key once: how it is read into a
// TrainerConfig (type, allowed values) and how it is written back. The loader
// (LoadTrainerConfig) and the resolved-config writer (ToYaml) both iterate
// it, and configs/README.md documents the same keys (a test compares the
// three). Unknown keys, removed keys, wrong types and out-of-range values are
// core::InputError naming the file, the key and what is allowed.
//
// Keys that map onto a library's Options (run.cpp maps them field by field)
// default to that library's value: grid::DeviceOptions (network.*),
// grid::ScenarioOptions (scenario.noise, seed, seasonal_amplitude,
// cloudiness), grid::EnvironmentOptions (env.*), agents::TrainingOptions and
// its SacOptions / Td3Options (algorithm.name, lambda, agent.*, workers.*).
// This library is built without grid and agents (no LibTorch: the fuzzers and
// the sweep tests link it alone), so those values are restated below and must
// equal the libraries'. The other keys (run.*, network.feeder, case_file,
// scenario.source, files, days, algorithm.rx_scale, opf_mode, cache_*) are
// the trainer's own.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "yaml_reader.h"

namespace vvc::apps {

// The methods of the paper (section V) and one more (agents::Method, whose
// names these are):
//   mbo      - the OPF on the accurate model at every step (the yardstick)
//   wmbo     - the OPF on the reference model at every step
//   sac      - single-period SAC in the full action space
//   wm_sac   - reference-model-assisted SAC, residual space of half-width lambda
//   wm_sac_w - the same with the full-size residual space (the ablation)
//   td3, wm_td3 - TD3 plain and with the residual wrapper
enum class Algorithm { kMbo, kWmbo, kSac, kWmSac, kWmSacW, kTd3, kWmTd3 };
const char* ToString(Algorithm algorithm);
const std::vector<std::string>& AlgorithmNames();  // in enum order
bool UsesLearner(Algorithm algorithm);
// The built-in feeders network.feeder accepts (grid::BuiltinFeederNames()).
const std::vector<std::string>& FeederNames();

struct NetworkConfig {
  std::string feeder = "ieee33";  // built-in feeder, or "" with case_file
  std::string case_file;          // MATPOWER file (then iber_buses/svc_buses are required)
  std::vector<int> iber_buses;    // 0-based; empty: the paper's placement of the feeder
  std::vector<int> svc_buses;
  double iber_p_max_mw = 1.5;
  double iber_q_max_mvar = 2.0;
  double svc_q_min_mvar = 0.0;
  double svc_q_max_mvar = 2.0;
  std::string q_limit = "box";  // box | capability
  double iber_s_rating_mva = 2.5;
};

struct ScenarioConfig {
  std::string source = "builtin";  // builtin | npy | csv
  std::string load_file;           // npy: load profile; csv: the profile file
  std::string gen_file;            // npy: generation profile
  std::string csv_load_column = "load96";
  std::string csv_gen_column = "gen96";
  int train_days = 300;
  int test_days = 10;
  double noise = 0.2;  // U(1 - noise, 1 + noise) per bus load and IB-ER
  std::uint64_t seed = 0;
  double seasonal_amplitude = 0.0;
  double cloudiness = 0.0;
};

struct EnvConfig {
  double cv = 50.0;
  double v_min_pu = 0.95;
  double v_max_pu = 1.05;
  bool normalize_state = true;
  double state_power_scale_mva = 1.0;
};

struct AgentConfig {
  std::vector<int> hidden = {512, 512};  // actor and critics
  int batch_size = 128;
  int buffer_size = 30000;
  double actor_lr = 1e-4;
  double critic_lr = 3e-4;
  double alpha_lr = 3e-4;
  double gamma = 0.0;
  double tau = 0.005;
  double initial_alpha = 1.0;
  int initial_random_steps = 960;
  int updates_per_step = 4;
  int threads = 1;            // LibTorch intra-op threads (OpenBLAS is always 1)
  std::string gemm = "auto";  // auto | onednn | blas: the learners' GEMM library (agents::GemmBackend)
  double td3_exploration_noise = 0.1;
  int td3_policy_delay = 2;
};

struct AlgorithmConfig {
  Algorithm name = Algorithm::kWmSac;
  double lambda = 0.3;            // wm_sac / wm_td3: delta = lambda * (a_max - a_min) / 2
  double rx_scale = 0.0;          // reference model R, X factor; 0: the feeder's default (1.5 / 1.3)
  std::string opf_mode = "soft";  // soft | hard
  std::string cache_dir;          // reference-action cache; "": the user's cache directory
  int cache_jobs = 2;             // processes that build a missing cache
};

struct WorkersConfig {
  int count = 1;    // environments stepped per round
  int threads = 1;  // threads stepping them
};

struct RunConfig {
  std::string name = "run";
  std::uint64_t seed = 0;
  int checkpoint_every_days = 10;
  bool export_policy = true;
  int log_every_steps = 96;
  int max_steps = 0;  // stop after this many steps (0: train_days * 96), for quick runs
};

struct TrainerConfig {
  std::string source;  // the YAML file
  RunConfig run;
  NetworkConfig network;
  ScenarioConfig scenario;
  EnvConfig env;
  AlgorithmConfig algorithm;
  AgentConfig agent;
  WorkersConfig workers;

  int TotalSteps() const;  // steps the run trains for
};

// One key of the schema.
struct ConfigKey {
  std::string key;  // dotted: "agent.batch_size"
  // Reads the key (its default: the field's current value) and checks its
  // type and range; errors name the reader's file and the key.
  std::function<void(YamlReader&, TrainerConfig&)> read;
  // The value as YAML text that `read` gives back unchanged.
  std::function<std::string(const TrainerConfig&)> write;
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
