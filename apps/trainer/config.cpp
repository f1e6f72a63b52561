#include "config.h"

#include <algorithm>
#include <charconv>
#include <regex>

#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"

namespace vvc::apps {
namespace {

using C = TrainerConfig;

// Where a key's value lives in a TrainerConfig (any depth).
template <typename T>
using Place = T& (*)(C&);

template <typename T>
const T& Get(Place<T> place, const C& c) {
  return place(const_cast<C&>(c));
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

// Key builders. `also` (optional) receives the value after it was read: the
// keys shared by the two learners copy it from training.sac to training.td3.
template <typename T>
using Also = void (*)(C&);

ConfigKey Number(const std::string& key, Place<double> place, Check<double> check, std::string field = "",
                 Also<double> also = nullptr) {
  return {key,
          [key, place, check, also](YamlReader& r, C& c) {
            place(c) = r.GetDouble(key, place(c));
            check(r, key, place(c));
            if (also) also(c);
          },
          [place](const C& c) { return Fmt(Get(place, c)); }, field};
}

// Integers of any width; [lo, hi] bounds the conversion (the library checks
// the value's meaning when `field` is set).
template <typename T>
ConfigKey Integer(const std::string& key, Place<T> place, double lo, double hi, std::string field = "",
                  Also<T> also = nullptr) {
  return {key,
          [key, place, lo, hi, also](YamlReader& r, C& c) {
            place(c) = static_cast<T>(r.GetIntIn(key, static_cast<int>(place(c)), lo, hi));
            if (also) also(c);
          },
          [place](const C& c) { return std::to_string(Get(place, c)); }, field};
}

ConfigKey Seed(const std::string& key, Place<std::uint64_t> place, std::string field = "") {
  return {key,
          [key, place](YamlReader& r, C& c) {
            const int seed = r.GetInt(key, static_cast<int>(place(c)));
            if (seed < 0) r.Fail(key, "must be >= 0");
            place(c) = static_cast<std::uint64_t>(seed);
          },
          [place](const C& c) { return std::to_string(Get(place, c)); }, field};
}

ConfigKey Flag(const std::string& key, Place<bool> place, std::string field = "") {
  return {key, [key, place](YamlReader& r, C& c) { place(c) = r.GetBool(key, place(c)); },
          [place](const C& c) { return std::string(Get(place, c) ? "true" : "false"); }, field};
}

ConfigKey Text(const std::string& key, Place<std::string> place) {
  return {key, [key, place](YamlReader& r, C& c) { place(c) = r.GetString(key, place(c)); },
          [place](const C& c) { return Quoted(Get(place, c)); }, ""};
}

ConfigKey Choice(const std::string& key, Place<std::string> place, const std::vector<std::string>& allowed) {
  return {key, [key, place, allowed](YamlReader& r, C& c) { place(c) = r.GetChoice(key, place(c), allowed); },
          [place](const C& c) { return Word(Get(place, c)); }, ""};
}

// An enum field spelled as one of `names` (in enum order).
template <typename E>
ConfigKey EnumChoice(const std::string& key, Place<E> place, std::vector<std::string> names,
                     std::string field = "", Also<E> also = nullptr) {
  return {key,
          [key, place, names, also](YamlReader& r, C& c) {
            const std::string name = r.GetChoice(key, names.at(static_cast<size_t>(place(c))), names);
            place(c) = static_cast<E>(std::find(names.begin(), names.end(), name) - names.begin());
            if (also) also(c);
          },
          [place, names](const C& c) { return Word(names.at(static_cast<size_t>(Get(place, c)))); }, field};
}

ConfigKey Ints(const std::string& key, Place<std::vector<int>> place) {
  return {key, [key, place](YamlReader& r, C& c) { place(c) = r.GetIntList(key, place(c)); },
          [place](const C& c) { return IntList(Get(place, c)); }, ""};
}

// The libraries' checks, after every key is read: each Options struct's own
// Validate(); a complaint names the key whose library field it mentions.
void CheckWithLibraries(const YamlReader& r, const C& c, const std::vector<ConfigKey>& schema) {
  auto run = [&](const std::string& section_prefixes, auto&& validate) {
    try {
      validate();
    } catch (const core::InputError& e) {
      const std::string what = e.what();
      for (const ConfigKey& k : schema) {
        if (k.library_field.empty() ||
            section_prefixes.find(k.key.substr(0, k.key.find('.')) + ".") == std::string::npos)
          continue;
        if (std::regex_search(what, std::regex("\\b" + k.library_field + "\\b"))) r.Fail(k.key, what);
      }
      r.Fail(section_prefixes.substr(0, section_prefixes.find('.')), what);
    }
  };
  run("env.", [&] { c.env.Validate(); });
  run("scenario.", [&] {
    grid::ScenarioOptions o = c.scenario.options;
    o.num_days = c.scenario.train_days + c.scenario.test_days;
    o.noise_low = 1.0 - c.scenario.noise;
    o.noise_high = 1.0 + c.scenario.noise;
    o.Validate();
  });
  // TrainingOptions checks both learners' options too.
  run("algorithm.workers.agent.", [&] { c.training.Validate(); });
}

const std::vector<std::string> kGemmNames = {"auto", "blas", "onednn"};  // agents::GemmBackend order
const std::vector<std::string> kQLimitNames = {"box", "capability"};     // grid::QLimitMode order

// Shared learner keys: training.sac holds the value, training.td3 gets a copy.
void CopyHidden(C& c) {
  c.training.td3.actor_hidden = c.training.td3.critic_hidden = c.training.sac.actor_hidden;
}

std::vector<ConfigKey> MakeSchema() {
  static_assert(static_cast<int>(agents::GemmBackend::kAuto) == 0 &&
                static_cast<int>(agents::GemmBackend::kBlas) == 1 &&
                static_cast<int>(agents::GemmBackend::kOneDnn) == 2);
  static_assert(static_cast<int>(grid::QLimitMode::kBox) == 0 &&
                static_cast<int>(grid::QLimitMode::kCapability) == 1);
  std::vector<ConfigKey> s = {
      Text("run.name", [](C& c) -> std::string& { return c.run.name; }),
      Seed("run.seed", [](C& c) -> std::uint64_t& { return c.run.seed; }),
      Integer<int>(
          "run.checkpoint_every_days", [](C& c) -> int& { return c.run.checkpoint_every_days; }, 0, 1e6),
      Flag("run.export_policy", [](C& c) -> bool& { return c.run.export_policy; }),
      Flag("run.baselines", [](C& c) -> bool& { return c.run.baselines; }),
      Integer<int>(
          "run.log_every_steps", [](C& c) -> int& { return c.run.log_every_steps; }, 1, 1e9),
      Integer<int>(
          "run.max_steps", [](C& c) -> int& { return c.run.max_steps; }, 0, 1e9),

      // case_file first: the feeder's default depends on it.
      Text("network.case_file", [](C& c) -> std::string& { return c.network.case_file; }),
      {"network.feeder",
       [](YamlReader& r, C& c) {
         NetworkConfig& n = c.network;
         std::vector<std::string> allowed = FeederNames();
         allowed.push_back("");
         n.feeder = r.GetChoice("network.feeder", n.case_file.empty() ? n.feeder : "", allowed);
       },
       [](const C& c) { return Word(c.network.feeder); }, ""},
      Ints("network.iber_buses", [](C& c) -> std::vector<int>& { return c.network.iber_buses; }),
      Ints("network.svc_buses", [](C& c) -> std::vector<int>& { return c.network.svc_buses; }),
      Number(
          "network.iber_p_max_mw", [](C& c) -> double& { return c.network.devices.iber_p_max_mw; },
          In(0, 1e4)),
      Number(
          "network.iber_q_max_mvar", [](C& c) -> double& { return c.network.devices.iber_q_max_mvar; },
          In(0, 1e4)),
      Number(
          "network.svc_q_min_mvar", [](C& c) -> double& { return c.network.devices.svc_q_min_mvar; }, Any()),
      Number(
          "network.svc_q_max_mvar", [](C& c) -> double& { return c.network.devices.svc_q_max_mvar; }, Any()),
      EnumChoice<grid::QLimitMode>(
          "network.q_limit", [](C& c) -> grid::QLimitMode& { return c.network.devices.q_limit; },
          kQLimitNames),
      Number(
          "network.iber_s_rating_mva", [](C& c) -> double& { return c.network.devices.iber_s_rating_mva; },
          Above(0)),

      Choice("scenario.source", [](C& c) -> std::string& { return c.scenario.source; },
             {"builtin", "npy", "csv"}),
      Text("scenario.load_file", [](C& c) -> std::string& { return c.scenario.load_file; }),
      Text("scenario.gen_file", [](C& c) -> std::string& { return c.scenario.gen_file; }),
      Text("scenario.csv_load_column", [](C& c) -> std::string& { return c.scenario.csv_load_column; }),
      Text("scenario.csv_gen_column", [](C& c) -> std::string& { return c.scenario.csv_gen_column; }),
      Integer<int>(
          "scenario.train_days", [](C& c) -> int& { return c.scenario.train_days; }, 1, 100000),
      Integer<int>(
          "scenario.test_days", [](C& c) -> int& { return c.scenario.test_days; }, 0, 100000),
      Number(
          "scenario.noise", [](C& c) -> double& { return c.scenario.noise; }, In(0, 0.99)),
      Seed(
          "scenario.seed", [](C& c) -> std::uint64_t& { return c.scenario.options.seed; }, "seed"),
      Number(
          "scenario.seasonal_amplitude",
          [](C& c) -> double& { return c.scenario.options.seasonal_load_amplitude; }, Any(),
          "seasonal_load_amplitude"),
      Number(
          "scenario.cloudiness", [](C& c) -> double& { return c.scenario.options.cloudiness; }, Any(),
          "cloudiness"),

      Number(
          "env.cv", [](C& c) -> double& { return c.env.cv; }, Any(), "cv"),
      Number(
          "env.v_min_pu", [](C& c) -> double& { return c.env.v_min_pu; }, Any(), "v_min_pu"),
      Number(
          "env.v_max_pu", [](C& c) -> double& { return c.env.v_max_pu; }, Any(), "v_max_pu"),
      Flag(
          "env.normalize_state", [](C& c) -> bool& { return c.env.normalize_state; }, "normalize_state"),
      Number(
          "env.state_power_scale_mva", [](C& c) -> double& { return c.env.state_power_scale_mva; }, Any(),
          "state_power_scale_mva"),

      EnumChoice<agents::Method>(
          "algorithm.name", [](C& c) -> agents::Method& { return c.training.method; }, agents::MethodNames(),
          "method"),
      Number(
          "algorithm.lambda", [](C& c) -> double& { return c.training.lambda; }, Any(), "lambda"),
      Number(
          "algorithm.rx_scale", [](C& c) -> double& { return c.algorithm.rx_scale; }, In(0, 100)),
      Choice("algorithm.opf_mode", [](C& c) -> std::string& { return c.algorithm.opf_mode; },
             {"soft", "hard"}),
      Text("algorithm.cache_dir", [](C& c) -> std::string& { return c.algorithm.cache_dir; }),
      Integer<int>(
          "algorithm.cache_jobs", [](C& c) -> int& { return c.algorithm.cache_jobs; }, 1, 256),

      {"agent.hidden",
       [](YamlReader& r, C& c) {
         std::vector<int>& h = c.training.sac.actor_hidden;
         h = r.GetIntList("agent.hidden", h);
         if (h.empty()) r.Fail("agent.hidden", "needs at least one layer size");
         for (int size : h) {
           if (size < 1 || size > 65536) r.Fail("agent.hidden", "layer sizes must be in [1, 65536]");
         }
         c.training.sac.critic_hidden = h;
         CopyHidden(c);
       },
       [](const C& c) { return IntList(c.training.sac.actor_hidden); }, "actor_hidden"},
      Integer<int>(
          "agent.batch_size", [](C& c) -> int& { return c.training.sac.batch_size; }, 1, 1 << 20,
          "batch_size", [](C& c) { c.training.td3.batch_size = c.training.sac.batch_size; }),
      Integer<std::int64_t>(
          "agent.buffer_size", [](C& c) -> std::int64_t& { return c.training.buffer_size; }, 1, 1e9,
          "buffer_size"),
      Number(
          "agent.actor_lr", [](C& c) -> double& { return c.training.sac.actor_lr; }, Any(), "actor_lr",
          [](C& c) { c.training.td3.actor_lr = c.training.sac.actor_lr; }),
      Number(
          "agent.critic_lr", [](C& c) -> double& { return c.training.sac.critic_lr; }, Any(), "critic_lr",
          [](C& c) { c.training.td3.critic_lr = c.training.sac.critic_lr; }),
      Number(
          "agent.alpha_lr", [](C& c) -> double& { return c.training.sac.alpha_lr; }, Any(), "alpha_lr"),
      Number(
          "agent.gamma", [](C& c) -> double& { return c.training.sac.gamma; }, Any(), "gamma",
          [](C& c) { c.training.td3.gamma = c.training.sac.gamma; }),
      Number(
          "agent.tau", [](C& c) -> double& { return c.training.sac.tau; }, Any(), "tau",
          [](C& c) { c.training.td3.tau = c.training.sac.tau; }),
      Number(
          "agent.initial_alpha", [](C& c) -> double& { return c.training.sac.initial_alpha; }, Any(),
          "initial_alpha"),
      Integer<std::int64_t>(
          "agent.initial_random_steps", [](C& c) -> std::int64_t& { return c.training.initial_random_steps; },
          0, 1e9, "initial_random_steps"),
      Integer<int>(
          "agent.updates_per_step", [](C& c) -> int& { return c.training.updates_per_step; }, 0, 1000,
          "updates_per_step"),
      Integer<int>(
          "agent.threads", [](C& c) -> int& { return c.training.sac.threads; }, 1, 256, "threads",
          [](C& c) { c.training.td3.threads = c.training.sac.threads; }),
      EnumChoice<agents::GemmBackend>(
          "agent.gemm", [](C& c) -> agents::GemmBackend& { return c.training.sac.gemm; }, kGemmNames, "gemm",
          [](C& c) { c.training.td3.gemm = c.training.sac.gemm; }),
      Number(
          "agent.td3_exploration_noise", [](C& c) -> double& { return c.training.td3.exploration_noise; },
          Any(), "exploration_noise"),
      Integer<int>(
          "agent.td3_policy_delay", [](C& c) -> int& { return c.training.td3.policy_delay; }, 1, 1000,
          "policy_delay"),

      Integer<int>(
          "workers.count", [](C& c) -> int& { return c.training.num_envs; }, 1, 1024, "num_envs"),
      Integer<int>(
          "workers.threads", [](C& c) -> int& { return c.training.num_threads; }, 1, 1024, "num_threads"),
  };
  return s;
}

// The rules between the trainer's own keys, after every key is read.
void CheckAcrossKeys(const YamlReader& r, const C& c) {
  try {  // runs/<run.name> is the default run directory
    core::CheckPathComponent(c.run.name, "the name");
  } catch (const core::InputError& e) {
    r.Fail("run.name", e.what());
  }
  const NetworkConfig& n = c.network;
  if (n.feeder.empty() == n.case_file.empty()) {
    r.Fail("network",
           "give exactly one of network.feeder (" + Join(FeederNames()) + ") or network.case_file");
  }
  if (!n.case_file.empty() && n.iber_buses.empty() && n.svc_buses.empty()) {
    r.Fail("network.iber_buses", "a case_file needs device buses (network.iber_buses / network.svc_buses)");
  }
  if (n.devices.svc_q_min_mvar > n.devices.svc_q_max_mvar)
    r.Fail("network.svc_q_min_mvar", "must be <= network.svc_q_max_mvar");

  const ScenarioConfig& s = c.scenario;
  if (s.source == "npy" && (s.load_file.empty() || s.gen_file.empty())) {
    r.Fail("scenario.load_file", "scenario.source npy needs scenario.load_file and scenario.gen_file");
  }
  if (s.source == "csv" && s.load_file.empty()) {
    r.Fail("scenario.load_file", "scenario.source csv needs scenario.load_file (the CSV file)");
  }

  const agents::TrainingOptions& t = c.training;
  if (t.buffer_size < t.sac.batch_size) {
    r.Fail("agent.buffer_size", "= " + std::to_string(t.buffer_size) + ": must be >= agent.batch_size (" +
                                    std::to_string(t.sac.batch_size) + ")");
  }
  if (t.num_threads > t.num_envs) r.Fail("workers.threads", "must be <= workers.count");
}

}  // namespace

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
  CheckWithLibraries(r, c, ConfigSchema());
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
