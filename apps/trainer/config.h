// The trainer's configuration: YAML -> validated plain structs.
//
// Every key, its default and its allowed values are listed in
// configs/README.md; LoadTrainerConfig is the single place that reads them.
// Unknown keys, wrong types and out-of-range values are core::InputError
// naming the file, the key and what is allowed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "yaml_reader.h"

namespace vvc::apps {

// The methods of the paper (section V) and one more:
//   mbo      - the OPF on the accurate model at every step (the yardstick)
//   wmbo     - the OPF on the reference model at every step
//   sac      - single-period SAC in the full action space
//   wm_sac   - reference-model-assisted SAC, residual space of half-width lambda
//   wm_sac_w - the same with the full-size residual space (the ablation)
//   td3, wm_td3 - TD3 plain and with the residual wrapper
enum class Algorithm { kMbo, kWmbo, kSac, kWmSac, kWmSacW, kTd3, kWmTd3 };
const char* ToString(Algorithm algorithm);
bool UsesLearner(Algorithm algorithm);
bool UsesReference(Algorithm algorithm);  // needs reference actions a_m
bool IsTd3(Algorithm algorithm);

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
  std::vector<std::string> csv_load_columns = {"load96"};
  std::vector<std::string> csv_gen_columns = {"gen96"};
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
  std::string cache_dir;          // reference-action cache; "": <out>/../.refcache
  int cache_jobs = 2;             // processes that build a missing cache
};

struct WorkersConfig {
  int count = 1;              // environments stepped per round
  int threads = 1;            // threads stepping them
  std::string mode = "sync";  // the trainer steps synchronously (reproducible, resumable)
};

struct RunConfig {
  std::string name = "run";
  std::uint64_t seed = 0;
  int checkpoint_every_days = 10;
  bool export_policy = true;
  int log_every_steps = 96;
  int max_steps = 0;  // stop after this many steps (0: train_days * 96), for quick runs
  // Testing only: poison the batch of this update (1-based) with NaN rewards,
  // to exercise the NaN handling end to end. 0: off.
  int fault_nan_at_update = 0;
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

// Reads and validates every section; rejects unknown keys.
TrainerConfig LoadTrainerConfig(YamlReader& reader);
// The resolved configuration (every key, defaults included) as YAML; loading
// it again gives the same TrainerConfig.
std::string ToYaml(const TrainerConfig& config);

}  // namespace vvc::apps
