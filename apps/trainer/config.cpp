#include "config.h"

#include <algorithm>
#include <charconv>

#include "vvc/core/error.h"

namespace vvc::apps {
namespace {

// A field of a TrainerConfig: section, then member.
template <typename S, typename T>
struct Field {
  S TrainerConfig::*section;
  T S::*member;
  T& operator()(TrainerConfig& c) const { return (c.*section).*member; }
  const T& operator()(const TrainerConfig& c) const { return (c.*section).*member; }
};
template <typename S, typename T>
Field<S, T> F(S TrainerConfig::*section, T S::*member) {
  return {section, member};
}

// A check of a value read for `key`; throws through the reader (file and key).
template <typename T>
using Check = std::function<void(const YamlReader&, const std::string& key, T value)>;

Check<double> Any() {
  return [](const YamlReader&, const std::string&, double) {};
}
Check<double> In(double lo, double hi) {
  return [lo, hi](const YamlReader& r, const std::string& key, double v) { r.RequireRange(key, v, lo, hi); };
}
Check<double> Above(double lo) {
  return [lo](const YamlReader& r, const std::string& key, double v) { r.RequireAbove(key, v, lo); };
}
// (lo, hi]
Check<double> AboveUpTo(double lo, double hi) {
  return [lo, hi](const YamlReader& r, const std::string& key, double v) {
    r.RequireAbove(key, v, lo);
    r.RequireRange(key, v, lo, hi);
  };
}

// Shortest text that reads back as the same double.
std::string Fmt(double v) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v);
  return std::string(buffer, result.ptr);
}

// A double-quoted YAML string (escapes included), so that any text, "null"
// or "" among them, reads back as itself.
std::string Quoted(const std::string& s) {
  YAML::Emitter out;
  out << YAML::DoubleQuoted << s;
  return out.c_str();
}

// One of a key's allowed words (none of which YAML reads as anything but a
// string) as a plain scalar; "" quoted.
std::string Word(const std::string& s) { return s.empty() ? Quoted(s) : s; }

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

std::string IntList(const std::vector<int>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

template <typename S>
ConfigKey Number(const std::string& key, Field<S, double> f, Check<double> check) {
  return {key,
          [key, f, check](YamlReader& r, TrainerConfig& c) {
            f(c) = r.GetDouble(key, f(c));
            check(r, key, f(c));
          },
          [f](const TrainerConfig& c) { return Fmt(f(c)); }};
}

template <typename S>
ConfigKey Integer(const std::string& key, Field<S, int> f, double lo, double hi) {
  return {key, [key, f, lo, hi](YamlReader& r, TrainerConfig& c) { f(c) = r.GetIntIn(key, f(c), lo, hi); },
          [f](const TrainerConfig& c) { return std::to_string(f(c)); }};
}

template <typename S>
ConfigKey Seed(const std::string& key, Field<S, std::uint64_t> f) {
  return {key,
          [key, f](YamlReader& r, TrainerConfig& c) {
            const int seed = r.GetInt(key, static_cast<int>(f(c)));
            if (seed < 0) r.Fail(key, "must be >= 0");
            f(c) = static_cast<std::uint64_t>(seed);
          },
          [f](const TrainerConfig& c) { return std::to_string(f(c)); }};
}

template <typename S>
ConfigKey Flag(const std::string& key, Field<S, bool> f) {
  return {key, [key, f](YamlReader& r, TrainerConfig& c) { f(c) = r.GetBool(key, f(c)); },
          [f](const TrainerConfig& c) { return std::string(f(c) ? "true" : "false"); }};
}

template <typename S>
ConfigKey Text(const std::string& key, Field<S, std::string> f) {
  return {key, [key, f](YamlReader& r, TrainerConfig& c) { f(c) = r.GetString(key, f(c)); },
          [f](const TrainerConfig& c) { return Quoted(f(c)); }};
}

template <typename S>
ConfigKey Choice(const std::string& key, Field<S, std::string> f, const std::vector<std::string>& allowed) {
  return {key, [key, f, allowed](YamlReader& r, TrainerConfig& c) { f(c) = r.GetChoice(key, f(c), allowed); },
          [f](const TrainerConfig& c) { return Word(f(c)); }};
}

template <typename S>
ConfigKey Ints(const std::string& key, Field<S, std::vector<int>> f) {
  return {key, [key, f](YamlReader& r, TrainerConfig& c) { f(c) = r.GetIntList(key, f(c)); },
          [f](const TrainerConfig& c) { return IntList(f(c)); }};
}

std::vector<ConfigKey> MakeSchema() {
  using C = TrainerConfig;
  using A = AgentConfig;
  const auto run = [](auto member) { return F(&C::run, member); };
  const auto net = [](auto member) { return F(&C::network, member); };
  const auto scen = [](auto member) { return F(&C::scenario, member); };
  const auto env = [](auto member) { return F(&C::env, member); };
  const auto alg = [](auto member) { return F(&C::algorithm, member); };
  const auto agent = [](auto member) { return F(&C::agent, member); };
  const auto workers = [](auto member) { return F(&C::workers, member); };
  std::vector<ConfigKey> s = {
      Text("run.name", run(&RunConfig::name)),
      Seed("run.seed", run(&RunConfig::seed)),
      Integer("run.checkpoint_every_days", run(&RunConfig::checkpoint_every_days), 0, 1e6),
      Flag("run.export_policy", run(&RunConfig::export_policy)),
      Integer("run.log_every_steps", run(&RunConfig::log_every_steps), 1, 1e9),
      Integer("run.max_steps", run(&RunConfig::max_steps), 0, 1e9),

      // case_file first: the feeder's default depends on it.
      Text("network.case_file", net(&NetworkConfig::case_file)),
      {"network.feeder",
       [](YamlReader& r, C& c) {
         NetworkConfig& n = c.network;
         std::vector<std::string> allowed = FeederNames();
         allowed.push_back("");
         n.feeder = r.GetChoice("network.feeder", n.case_file.empty() ? n.feeder : "", allowed);
       },
       [](const C& c) { return Word(c.network.feeder); }},
      Ints("network.iber_buses", net(&NetworkConfig::iber_buses)),
      Ints("network.svc_buses", net(&NetworkConfig::svc_buses)),
      Number("network.iber_p_max_mw", net(&NetworkConfig::iber_p_max_mw), In(0, 1e4)),
      Number("network.iber_q_max_mvar", net(&NetworkConfig::iber_q_max_mvar), In(0, 1e4)),
      Number("network.svc_q_min_mvar", net(&NetworkConfig::svc_q_min_mvar), Any()),
      Number("network.svc_q_max_mvar", net(&NetworkConfig::svc_q_max_mvar), Any()),
      Choice("network.q_limit", net(&NetworkConfig::q_limit), {"box", "capability"}),
      Number("network.iber_s_rating_mva", net(&NetworkConfig::iber_s_rating_mva), Above(0)),

      Choice("scenario.source", scen(&ScenarioConfig::source), {"builtin", "npy", "csv"}),
      Text("scenario.load_file", scen(&ScenarioConfig::load_file)),
      Text("scenario.gen_file", scen(&ScenarioConfig::gen_file)),
      Text("scenario.csv_load_column", scen(&ScenarioConfig::csv_load_column)),
      Text("scenario.csv_gen_column", scen(&ScenarioConfig::csv_gen_column)),
      Integer("scenario.train_days", scen(&ScenarioConfig::train_days), 1, 100000),
      Integer("scenario.test_days", scen(&ScenarioConfig::test_days), 0, 100000),
      Number("scenario.noise", scen(&ScenarioConfig::noise), In(0, 0.99)),
      Seed("scenario.seed", scen(&ScenarioConfig::seed)),
      Number("scenario.seasonal_amplitude", scen(&ScenarioConfig::seasonal_amplitude), In(0, 0.99)),
      Number("scenario.cloudiness", scen(&ScenarioConfig::cloudiness), In(0, 1)),

      Number("env.cv", env(&EnvConfig::cv), In(0, 1e6)),
      Number("env.v_min_pu", env(&EnvConfig::v_min_pu), In(0.5, 1.0)),
      Number("env.v_max_pu", env(&EnvConfig::v_max_pu), In(1.0, 1.5)),
      Flag("env.normalize_state", env(&EnvConfig::normalize_state)),
      Number("env.state_power_scale_mva", env(&EnvConfig::state_power_scale_mva), Above(0)),

      {"algorithm.name",
       [](YamlReader& r, C& c) {
         const std::string name = r.GetChoice("algorithm.name", ToString(c.algorithm.name), AlgorithmNames());
         const auto& names = AlgorithmNames();
         c.algorithm.name =
             static_cast<Algorithm>(std::find(names.begin(), names.end(), name) - names.begin());
       },
       [](const C& c) { return Word(ToString(c.algorithm.name)); }},
      Number("algorithm.lambda", alg(&AlgorithmConfig::lambda), In(0, 1)),
      Number("algorithm.rx_scale", alg(&AlgorithmConfig::rx_scale), In(0, 100)),
      Choice("algorithm.opf_mode", alg(&AlgorithmConfig::opf_mode), {"soft", "hard"}),
      Text("algorithm.cache_dir", alg(&AlgorithmConfig::cache_dir)),
      Integer("algorithm.cache_jobs", alg(&AlgorithmConfig::cache_jobs), 1, 256),

      {"agent.hidden",
       [](YamlReader& r, C& c) {
         std::vector<int>& h = c.agent.hidden;
         h = r.GetIntList("agent.hidden", h);
         if (h.empty()) r.Fail("agent.hidden", "needs at least one layer size");
         for (int size : h) {
           if (size < 1 || size > 65536) r.Fail("agent.hidden", "layer sizes must be in [1, 65536]");
         }
       },
       [](const C& c) { return IntList(c.agent.hidden); }},
      Integer("agent.batch_size", agent(&A::batch_size), 1, 1 << 20),
      Integer("agent.buffer_size", agent(&A::buffer_size), 1, 1e9),
      Number("agent.actor_lr", agent(&A::actor_lr), AboveUpTo(0, 1)),
      Number("agent.critic_lr", agent(&A::critic_lr), AboveUpTo(0, 1)),
      Number("agent.alpha_lr", agent(&A::alpha_lr), AboveUpTo(0, 1)),
      Number("agent.gamma", agent(&A::gamma), In(0, 0.9999)),
      Number("agent.tau", agent(&A::tau), AboveUpTo(0, 1)),
      Number("agent.initial_alpha", agent(&A::initial_alpha), Above(0)),
      Integer("agent.initial_random_steps", agent(&A::initial_random_steps), 0, 1e9),
      Integer("agent.updates_per_step", agent(&A::updates_per_step), 0, 1000),
      Integer("agent.threads", agent(&A::threads), 1, 256),
      Choice("agent.gemm", agent(&A::gemm), {"auto", "onednn", "blas"}),
      Number("agent.td3_exploration_noise", agent(&A::td3_exploration_noise), In(0, 10)),
      Integer("agent.td3_policy_delay", agent(&A::td3_policy_delay), 1, 1000),

      Integer("workers.count", workers(&WorkersConfig::count), 1, 1024),
      Integer("workers.threads", workers(&WorkersConfig::threads), 1, 1024),
  };
  return s;
}

// The rules between keys, after every key is read.
void CheckAcrossKeys(const YamlReader& r, const TrainerConfig& c) {
  const NetworkConfig& n = c.network;
  if (n.feeder.empty() == n.case_file.empty()) {
    r.Fail("network",
           "give exactly one of network.feeder (" + Join(FeederNames()) + ") or network.case_file");
  }
  if (!n.case_file.empty() && n.iber_buses.empty() && n.svc_buses.empty()) {
    r.Fail("network.iber_buses", "a case_file needs device buses (network.iber_buses / network.svc_buses)");
  }
  if (n.svc_q_min_mvar > n.svc_q_max_mvar)
    r.Fail("network.svc_q_min_mvar", "must be <= network.svc_q_max_mvar");

  const ScenarioConfig& s = c.scenario;
  if (s.source == "npy" && (s.load_file.empty() || s.gen_file.empty())) {
    r.Fail("scenario.load_file", "scenario.source npy needs scenario.load_file and scenario.gen_file");
  }
  if (s.source == "csv" && s.load_file.empty()) {
    r.Fail("scenario.load_file", "scenario.source csv needs scenario.load_file (the CSV file)");
  }

  if (!(c.env.v_min_pu < c.env.v_max_pu)) r.Fail("env.v_min_pu", "must be < env.v_max_pu");

  const AgentConfig& g = c.agent;
  if (g.buffer_size < g.batch_size) {
    r.Fail("agent.buffer_size", "= " + std::to_string(g.buffer_size) + ": must be >= agent.batch_size (" +
                                    std::to_string(g.batch_size) + ")");
  }
  if (c.workers.threads > c.workers.count) r.Fail("workers.threads", "must be <= workers.count");
}

}  // namespace

const std::vector<std::string>& AlgorithmNames() {
  static const std::vector<std::string> names = {"mbo", "wmbo", "sac", "wm_sac", "wm_sac_w", "td3", "wm_td3"};
  return names;
}

const char* ToString(Algorithm algorithm) { return AlgorithmNames()[static_cast<int>(algorithm)].c_str(); }

bool UsesLearner(Algorithm a) { return a != Algorithm::kMbo && a != Algorithm::kWmbo; }

const std::vector<std::string>& FeederNames() {
  static const std::vector<std::string> names = {"ieee33", "ieee69", "ieee118"};
  return names;
}

int TrainerConfig::TotalSteps() const {
  const int full = scenario.train_days * 96;
  return run.max_steps > 0 && run.max_steps < full ? run.max_steps : full;
}

const std::vector<ConfigKey>& ConfigSchema() {
  static const std::vector<ConfigKey> schema = MakeSchema();
  return schema;
}

const std::vector<RemovedConfigKey>& RemovedConfigKeys() {
  static const std::vector<RemovedConfigKey> removed = {
      {"workers.mode", "the trainer always steps its environments synchronously"},
      {"run.fault_nan_at_update",
       "the NaN fault is a testing hook now, the environment variable VVC_TEST_NAN_AT_UPDATE"},
  };
  return removed;
}

TrainerConfig LoadTrainerConfig(YamlReader& r) {
  TrainerConfig c;
  c.source = r.source();
  for (const RemovedConfigKey& k : RemovedConfigKeys()) {
    if (r.Has(k.key)) r.Fail(k.key, "this key was removed: " + k.why + "; delete it");
  }
  for (const ConfigKey& k : ConfigSchema()) k.read(r, c);
  CheckAcrossKeys(r, c);
  r.RejectUnknown();
  return c;
}

std::string ToYaml(const TrainerConfig& c) {
  std::string y = "# Resolved configuration (every key, defaults included). Source: " + c.source + "\n";
  std::string section;
  for (const ConfigKey& k : ConfigSchema()) {
    const size_t dot = k.key.find('.');
    if (k.key.substr(0, dot) != section) {
      section = k.key.substr(0, dot);
      y += section + ":\n";
    }
    y += "  " + k.key.substr(dot + 1) + ": " + k.write(c) + "\n";
  }
  return y;
}

}  // namespace vvc::apps
