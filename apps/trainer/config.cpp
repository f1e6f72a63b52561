#include "config.h"

#include <charconv>
#include <sstream>

#include "vvc/core/error.h"

namespace vvc::apps {
namespace {

const std::vector<std::string> kAlgorithmNames = {"mbo",      "wmbo", "sac",   "wm_sac",
                                                  "wm_sac_w", "td3",  "wm_td3"};

Algorithm ParseAlgorithm(const std::string& name) {
  for (size_t i = 0; i < kAlgorithmNames.size(); ++i) {
    if (kAlgorithmNames[i] == name) return static_cast<Algorithm>(i);
  }
  throw core::InputError("unknown algorithm " + name);
}

// Shortest text that reads back as the same double.
std::string Fmt(double v) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v);
  return std::string(buffer, result.ptr);
}

}  // namespace

const char* ToString(Algorithm algorithm) { return kAlgorithmNames[static_cast<int>(algorithm)].c_str(); }

bool UsesLearner(Algorithm a) { return a != Algorithm::kMbo && a != Algorithm::kWmbo; }
bool UsesReference(Algorithm a) { return a != Algorithm::kSac && a != Algorithm::kTd3; }
bool IsTd3(Algorithm a) { return a == Algorithm::kTd3 || a == Algorithm::kWmTd3; }

int TrainerConfig::TotalSteps() const {
  const int full = scenario.train_days * 96;
  return run.max_steps > 0 && run.max_steps < full ? run.max_steps : full;
}

TrainerConfig LoadTrainerConfig(YamlReader& r) {
  TrainerConfig c;
  c.source = r.source();

  c.run.name = r.GetString("run.name", c.run.name);
  const int seed = r.GetInt("run.seed", 0);
  if (seed < 0) r.Fail("run.seed", "must be >= 0");
  c.run.seed = static_cast<std::uint64_t>(seed);
  c.run.checkpoint_every_days = r.GetIntIn("run.checkpoint_every_days", c.run.checkpoint_every_days, 0, 1e6);
  c.run.export_policy = r.GetBool("run.export_policy", c.run.export_policy);
  c.run.log_every_steps = r.GetIntIn("run.log_every_steps", c.run.log_every_steps, 1, 1e9);
  c.run.max_steps = r.GetIntIn("run.max_steps", c.run.max_steps, 0, 1e9);
  c.run.fault_nan_at_update = r.GetIntIn("run.fault_nan_at_update", 0, 0, 1e9);

  NetworkConfig& n = c.network;
  n.case_file = r.GetString("network.case_file", n.case_file);
  n.feeder =
      r.GetChoice("network.feeder", n.case_file.empty() ? n.feeder : "", {"ieee33", "ieee69", "ieee118", ""});
  if (n.feeder.empty() == n.case_file.empty()) {
    r.Fail("network", "give exactly one of network.feeder (ieee33, ieee69, ieee118) or network.case_file");
  }
  n.iber_buses = r.GetIntList("network.iber_buses", {});
  n.svc_buses = r.GetIntList("network.svc_buses", {});
  if (!n.case_file.empty() && n.iber_buses.empty() && n.svc_buses.empty()) {
    r.Fail("network.iber_buses", "a case_file needs device buses (network.iber_buses / network.svc_buses)");
  }
  n.iber_p_max_mw = r.GetDoubleIn("network.iber_p_max_mw", n.iber_p_max_mw, 0, 1e4);
  n.iber_q_max_mvar = r.GetDoubleIn("network.iber_q_max_mvar", n.iber_q_max_mvar, 0, 1e4);
  n.svc_q_min_mvar = r.GetDouble("network.svc_q_min_mvar", n.svc_q_min_mvar);
  n.svc_q_max_mvar = r.GetDouble("network.svc_q_max_mvar", n.svc_q_max_mvar);
  if (n.svc_q_min_mvar > n.svc_q_max_mvar)
    r.Fail("network.svc_q_min_mvar", "must be <= network.svc_q_max_mvar");
  n.q_limit = r.GetChoice("network.q_limit", n.q_limit, {"box", "capability"});
  n.iber_s_rating_mva = r.GetDoubleAbove("network.iber_s_rating_mva", n.iber_s_rating_mva, 0);

  ScenarioConfig& s = c.scenario;
  s.source = r.GetChoice("scenario.source", s.source, {"builtin", "npy", "csv"});
  s.load_file = r.GetString("scenario.load_file", s.load_file);
  s.gen_file = r.GetString("scenario.gen_file", s.gen_file);
  if (s.source == "npy" && (s.load_file.empty() || s.gen_file.empty())) {
    r.Fail("scenario.load_file", "scenario.source npy needs scenario.load_file and scenario.gen_file");
  }
  if (s.source == "csv" && s.load_file.empty()) {
    r.Fail("scenario.load_file", "scenario.source csv needs scenario.load_file (the CSV file)");
  }
  s.csv_load_columns = {r.GetString("scenario.csv_load_column", s.csv_load_columns.at(0))};
  s.csv_gen_columns = {r.GetString("scenario.csv_gen_column", s.csv_gen_columns.at(0))};
  s.train_days = r.GetIntIn("scenario.train_days", s.train_days, 1, 100000);
  s.test_days = r.GetIntIn("scenario.test_days", s.test_days, 0, 100000);
  s.noise = r.GetDoubleIn("scenario.noise", s.noise, 0, 0.99);
  const int scenario_seed = r.GetInt("scenario.seed", 0);
  if (scenario_seed < 0) r.Fail("scenario.seed", "must be >= 0");
  s.seed = static_cast<std::uint64_t>(scenario_seed);
  s.seasonal_amplitude = r.GetDoubleIn("scenario.seasonal_amplitude", s.seasonal_amplitude, 0, 0.99);
  s.cloudiness = r.GetDoubleIn("scenario.cloudiness", s.cloudiness, 0, 1);

  EnvConfig& e = c.env;
  e.cv = r.GetDoubleIn("env.cv", e.cv, 0, 1e6);
  e.v_min_pu = r.GetDoubleIn("env.v_min_pu", e.v_min_pu, 0.5, 1.0);
  e.v_max_pu = r.GetDoubleIn("env.v_max_pu", e.v_max_pu, 1.0, 1.5);
  e.normalize_state = r.GetBool("env.normalize_state", e.normalize_state);
  e.state_power_scale_mva = r.GetDoubleAbove("env.state_power_scale_mva", e.state_power_scale_mva, 0);

  AlgorithmConfig& a = c.algorithm;
  a.name = ParseAlgorithm(r.GetChoice("algorithm.name", "wm_sac", kAlgorithmNames));
  a.lambda = r.GetDoubleIn("algorithm.lambda", a.lambda, 0, 1);
  a.rx_scale = r.GetDoubleIn("algorithm.rx_scale", a.rx_scale, 0, 100);
  a.opf_mode = r.GetChoice("algorithm.opf_mode", a.opf_mode, {"soft", "hard"});
  a.cache_dir = r.GetString("algorithm.cache_dir", a.cache_dir);
  a.cache_jobs = r.GetIntIn("algorithm.cache_jobs", a.cache_jobs, 1, 256);

  AgentConfig& g = c.agent;
  g.hidden = r.GetIntList("agent.hidden", g.hidden);
  if (g.hidden.empty()) r.Fail("agent.hidden", "needs at least one layer size");
  for (int h : g.hidden) {
    if (h < 1 || h > 65536) r.Fail("agent.hidden", "layer sizes must be in [1, 65536]");
  }
  g.batch_size = r.GetIntIn("agent.batch_size", g.batch_size, 1, 1 << 20);
  g.buffer_size = r.GetInt("agent.buffer_size", g.buffer_size);
  if (g.buffer_size < g.batch_size) {
    r.Fail("agent.buffer_size", "= " + std::to_string(g.buffer_size) + ": must be >= agent.batch_size (" +
                                    std::to_string(g.batch_size) + ")");
  }
  g.actor_lr = r.GetDoubleIn("agent.actor_lr", g.actor_lr, 0, 1);
  g.critic_lr = r.GetDoubleIn("agent.critic_lr", g.critic_lr, 0, 1);
  g.alpha_lr = r.GetDoubleIn("agent.alpha_lr", g.alpha_lr, 0, 1);
  g.gamma = r.GetDoubleIn("agent.gamma", g.gamma, 0, 0.9999);
  g.tau = r.GetDoubleIn("agent.tau", g.tau, 0, 1);
  g.initial_alpha = r.GetDoubleAbove("agent.initial_alpha", g.initial_alpha, 0);
  g.initial_random_steps = r.GetIntIn("agent.initial_random_steps", g.initial_random_steps, 0, 1e9);
  g.updates_per_step = r.GetIntIn("agent.updates_per_step", g.updates_per_step, 0, 1000);
  g.threads = r.GetIntIn("agent.threads", g.threads, 1, 256);
  g.gemm = r.GetChoice("agent.gemm", g.gemm, {"auto", "onednn", "blas"});
  g.td3_exploration_noise = r.GetDoubleIn("agent.td3_exploration_noise", g.td3_exploration_noise, 0, 10);
  g.td3_policy_delay = r.GetIntIn("agent.td3_policy_delay", g.td3_policy_delay, 1, 1000);

  WorkersConfig& w = c.workers;
  w.count = r.GetIntIn("workers.count", w.count, 1, 1024);
  w.threads = r.GetIntIn("workers.threads", w.threads, 1, 1024);
  if (w.threads > w.count) r.Fail("workers.threads", "must be <= workers.count");
  // The rollout pool also has an asynchronous mode (grid/rollout.h); the
  // trainer's learner is single-threaded, so runs are synchronous.
  w.mode = r.GetChoice("workers.mode", w.mode, {"sync"});

  r.RejectUnknown();
  return c;
}

std::string ToYaml(const TrainerConfig& c) {
  std::ostringstream y;
  y.precision(17);
  auto list = [](const auto& v) {
    std::ostringstream s;
    s.precision(17);
    s << "[";
    for (size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
    s << "]";
    return s.str();
  };
  auto quoted = [](const std::string& s) { return "\"" + s + "\""; };
  y << "# Resolved configuration (every key, defaults included). Source: " << c.source << "\n";
  y << "run:\n  name: " << quoted(c.run.name) << "\n  seed: " << c.run.seed
    << "\n  checkpoint_every_days: " << c.run.checkpoint_every_days
    << "\n  export_policy: " << (c.run.export_policy ? "true" : "false")
    << "\n  log_every_steps: " << c.run.log_every_steps << "\n  max_steps: " << c.run.max_steps
    << "\n  fault_nan_at_update: " << c.run.fault_nan_at_update << "\n";
  const NetworkConfig& n = c.network;
  y << "network:\n";
  if (!n.feeder.empty()) y << "  feeder: " << n.feeder << "\n";
  if (!n.case_file.empty()) y << "  case_file: " << quoted(n.case_file) << "\n";
  y << "  iber_buses: " << list(n.iber_buses) << "\n  svc_buses: " << list(n.svc_buses)
    << "\n  iber_p_max_mw: " << Fmt(n.iber_p_max_mw) << "\n  iber_q_max_mvar: " << Fmt(n.iber_q_max_mvar)
    << "\n  svc_q_min_mvar: " << Fmt(n.svc_q_min_mvar) << "\n  svc_q_max_mvar: " << Fmt(n.svc_q_max_mvar)
    << "\n  q_limit: " << n.q_limit << "\n  iber_s_rating_mva: " << Fmt(n.iber_s_rating_mva) << "\n";
  const ScenarioConfig& s = c.scenario;
  y << "scenario:\n  source: " << s.source << "\n  load_file: " << quoted(s.load_file)
    << "\n  gen_file: " << quoted(s.gen_file) << "\n  csv_load_column: " << quoted(s.csv_load_columns.at(0))
    << "\n  csv_gen_column: " << quoted(s.csv_gen_columns.at(0)) << "\n  train_days: " << s.train_days
    << "\n  test_days: " << s.test_days << "\n  noise: " << Fmt(s.noise) << "\n  seed: " << s.seed
    << "\n  seasonal_amplitude: " << Fmt(s.seasonal_amplitude) << "\n  cloudiness: " << Fmt(s.cloudiness)
    << "\n";
  const EnvConfig& e = c.env;
  y << "env:\n  cv: " << Fmt(e.cv) << "\n  v_min_pu: " << Fmt(e.v_min_pu)
    << "\n  v_max_pu: " << Fmt(e.v_max_pu)
    << "\n  normalize_state: " << (e.normalize_state ? "true" : "false")
    << "\n  state_power_scale_mva: " << Fmt(e.state_power_scale_mva) << "\n";
  const AlgorithmConfig& a = c.algorithm;
  y << "algorithm:\n  name: " << ToString(a.name) << "\n  lambda: " << Fmt(a.lambda)
    << "\n  rx_scale: " << Fmt(a.rx_scale) << "\n  opf_mode: " << a.opf_mode
    << "\n  cache_dir: " << quoted(a.cache_dir) << "\n  cache_jobs: " << a.cache_jobs << "\n";
  const AgentConfig& g = c.agent;
  y << "agent:\n  hidden: " << list(g.hidden) << "\n  batch_size: " << g.batch_size
    << "\n  buffer_size: " << g.buffer_size << "\n  actor_lr: " << Fmt(g.actor_lr)
    << "\n  critic_lr: " << Fmt(g.critic_lr) << "\n  alpha_lr: " << Fmt(g.alpha_lr)
    << "\n  gamma: " << Fmt(g.gamma) << "\n  tau: " << Fmt(g.tau)
    << "\n  initial_alpha: " << Fmt(g.initial_alpha) << "\n  initial_random_steps: " << g.initial_random_steps
    << "\n  updates_per_step: " << g.updates_per_step << "\n  threads: " << g.threads
    << "\n  gemm: " << g.gemm << "\n  td3_exploration_noise: " << Fmt(g.td3_exploration_noise)
    << "\n  td3_policy_delay: " << g.td3_policy_delay << "\n";
  const WorkersConfig& w = c.workers;
  y << "workers:\n  count: " << w.count << "\n  threads: " << w.threads << "\n  mode: " << w.mode << "\n";
  return y.str();
}

}  // namespace vvc::apps
