#include "sweep_spec.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "config.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"
#include "vvc/experiment/build.h"
#include "yaml_reader.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;
using core::InputError;

// The named axes: spec key, config key, name prefix (empty: the value alone).
struct NamedAxis {
  const char* spec_key;
  const char* config_key;
  const char* prefix;
};
const NamedAxis kNamedAxes[] = {{"algorithm", "algorithm.name", ""},
                                {"feeder", "network.feeder", ""},
                                {"lambda", "algorithm.lambda", "lambda"},
                                {"seed", "run.seed", "seed"}};

std::string NodeText(const YAML::Node& node) {
  if (node.IsScalar()) return node.Scalar();
  YAML::Emitter out;
  out << YAML::Flow << node;
  return out.c_str();
}

std::string Sanitize(const std::string& text) {
  std::string out;
  for (char c : text) {
    const bool ok =
        std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '+' || c == '-';
    out += ok ? c : '_';
  }
  return out;
}

std::string Label(const YAML::Node& node) {
  if (node.IsSequence()) {
    std::string out;
    for (const auto& item : node) out += (out.empty() ? "" : "x") + Label(item);
    return out;
  }
  return Sanitize(NodeText(node));
}

// A mapping key as text; a key that is not a plain scalar (null, a list, a
// mapping: `{!tag : v}`, `? [a]: v`) is an InputError naming where it is, as
// YamlReader says it of the mappings it walks (it does not enter `extra`'s list).
std::string KeyText(const YAML::Node& key, const std::string& source, const std::string& where) {
  if (!key.IsScalar()) throw InputError(source + ": a key under '" + where + "' is not a plain name");
  return key.Scalar();
}

void Flatten(const YAML::Node& node, const std::string& prefix, const std::string& source,
             std::vector<Override>& out) {
  for (const auto& kv : node) {
    const std::string key = (prefix.empty() ? "" : prefix + ".") +
                            KeyText(kv.first, source, prefix.empty() ? "set" : "set." + prefix);
    const YAML::Node& value = kv.second;
    if (value.IsMap() && value.size() > 0) {
      Flatten(value, key, source, out);
    } else if (!value.IsDefined() || value.IsNull()) {
      throw InputError(source + ": set." + key + ": has no value");
    } else {
      out.emplace_back(key, NodeText(value));
    }
  }
}

// Two values that mean the same (0.1 and 0.10, 64 and 064.0) give the same key.
std::string SameValueKey(const YAML::Node& v) {
  double x = 0;
  if (v.IsScalar() && YAML::convert<double>::decode(v, x) && std::isfinite(x)) {
    char text[40];
    std::snprintf(text, sizeof text, "%.17g", x);
    return text;
  }
  return NodeText(v);
}

std::vector<YAML::Node> AxisValues(const YAML::Node& node, const std::string& source,
                                   const std::string& what) {
  std::vector<YAML::Node> values;
  if (node.IsScalar()) {
    values.push_back(node);
  } else if (node.IsSequence()) {
    for (const auto& item : node) values.push_back(item);
  } else {
    throw InputError(source + ": " + what + ": expected a list of values");
  }
  if (values.empty()) throw InputError(source + ": " + what + ": the list of values is empty");
  std::set<std::string> seen;
  for (const auto& v : values) {
    if (v.IsNull()) throw InputError(source + ": " + what + ": a value is empty");
    if (!seen.insert(SameValueKey(v)).second) {
      throw InputError(source + ": " + what + ": value " + NodeText(v) +
                       " appears twice (to sweep a list-valued key, write a list of lists)");
    }
  }
  return values;
}

bool IsOneOf(const std::string& v, const std::vector<std::string>& allowed) {
  return std::find(allowed.begin(), allowed.end(), v) != allowed.end();
}

std::string JoinList(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

// A named axis from its values; `where` names it in messages ("lambda", "extra[1].seed").
SweepAxis NamedAxisFrom(const NamedAxis& named, const YAML::Node& node, const std::string& source,
                        const std::string& where) {
  SweepAxis axis;
  axis.key = named.config_key;
  axis.column = named.spec_key;
  const std::string spec_key = named.spec_key;
  for (const YAML::Node& v : AxisValues(node, source, where)) {
    const std::string value = NodeText(v);
    auto fail = [&](const std::string& what) { throw InputError(source + ": " + where + ": " + what); };
    if (!v.IsScalar()) fail("expected a list of single values");
    if (spec_key == "lambda") {
      double x = 0;
      if (!YAML::convert<double>::decode(v, x) || !std::isfinite(x)) fail("'" + value + "' is not a number");
      if (x < 0.0 || x > 1.0) fail("= " + value + ": must be in [0, 1]");
    } else if (spec_key == "seed") {
      long long x = 0;
      if (!YAML::convert<long long>::decode(v, x)) fail("'" + value + "' is not an integer");
      if (x < 0) fail("seeds must be >= 0");
    } else if (spec_key == "algorithm" && !IsOneOf(value, agents::MethodNames())) {
      fail("'" + value + "' is not one of: " + JoinList(agents::MethodNames()));
    } else if (spec_key == "feeder" && !IsOneOf(value, FeederNames())) {
      fail("'" + value + "' is not one of: " + JoinList(FeederNames()));
    }
    axis.values.push_back(value);
    axis.labels.push_back(std::string(named.prefix) + Label(v));
  }
  return axis;
}

SweepAxis GenericAxisFrom(const std::string& key, const YAML::Node& node, const std::string& source,
                          const std::string& where) {
  SweepAxis axis;
  axis.key = key;
  axis.column = key;
  if (key.find('.') == std::string::npos || key.front() == '.' || key.back() == '.' ||
      key.find("..") != std::string::npos) {
    throw InputError(source + ": " + where + ": expected a dotted config key such as agent.batch_size");
  }
  const std::string short_name = key.substr(key.rfind('.') + 1);
  for (const YAML::Node& v : AxisValues(node, source, where)) {
    axis.values.push_back(NodeText(v));
    axis.labels.push_back(Sanitize(short_name) + Label(v));
  }
  return axis;
}

bool IsNamedKey(const std::string& key) {
  for (const NamedAxis& named : kNamedAxes) {
    if (key == named.spec_key) return true;
  }
  return false;
}

// One `extra` entry: named keys (in the fixed order), then dotted keys (in file order).
std::vector<SweepAxis> ExtraProduct(const YAML::Node& entry, const std::string& source,
                                    const std::string& where) {
  if (!entry.IsMap() || entry.size() == 0) {
    throw InputError(source + ": " + where + ": expected a mapping of keys to values, e.g. {algorithm: sac}");
  }
  std::vector<SweepAxis> axes;
  for (const NamedAxis& named : kNamedAxes) {
    if (entry[named.spec_key]) {
      axes.push_back(NamedAxisFrom(named, entry[named.spec_key], source, where + "." + named.spec_key));
    }
  }
  for (const auto& kv : entry) {
    const std::string key = KeyText(kv.first, source, where);
    if (!IsNamedKey(key)) axes.push_back(GenericAxisFrom(key, kv.second, source, where + "." + key));
  }
  return axes;
}

void CheckProduct(const std::vector<SweepAxis>& axes, const SweepSpec& spec, const std::string& where) {
  std::set<std::string> keys;
  for (const auto& axis : axes) {
    if (!keys.insert(axis.key).second) {
      throw InputError(spec.source + ": " + axis.key + " is swept twice (" + where + ")");
    }
    if (FindOverride(spec.set, axis.key)) {
      throw InputError(spec.source + ": " + axis.key + " is both in set and an axis (" + where +
                       "); keep one");
    }
  }
}

// The trials of one product, appended to `trials`.
void AppendProduct(const SweepSpec& spec, const std::vector<SweepAxis>& axes, std::vector<Trial>& trials) {
  size_t count = 1;
  for (const auto& axis : axes) count *= axis.values.size();
  std::vector<size_t> digit(axes.size(), 0);
  for (size_t i = 0; i < count; ++i) {
    Trial t;
    t.index = static_cast<int>(trials.size());
    t.overrides = spec.set;
    t.column_values.assign(spec.columns.size(), "");
    for (size_t a = 0; a < axes.size(); ++a) {
      const SweepAxis& axis = axes[a];
      const auto col = std::find(spec.column_keys.begin(), spec.column_keys.end(), axis.key);
      t.column_values[static_cast<size_t>(col - spec.column_keys.begin())] = axis.values[digit[a]];
      t.overrides.emplace_back(axis.key, axis.values[digit[a]]);
      t.name += (t.name.empty() ? "" : "-") + axis.labels[digit[a]];
    }
    if (t.name.empty()) t.name = "run";
    trials.push_back(std::move(t));
    // Next index, last axis fastest.
    for (size_t a = axes.size(); a-- > 0;) {
      if (++digit[a] < axes[a].values.size()) break;
      digit[a] = 0;
    }
  }
}

}  // namespace

const std::string* FindOverride(const std::vector<Override>& overrides, const std::string& key) {
  const std::string* found = nullptr;
  for (const auto& [k, v] : overrides) {
    if (k == key) found = &v;
  }
  return found;
}

SweepSpec LoadSweepSpec(const std::string& path) {
  std::string text;
  try {
    text = core::ReadInputFile(path, core::kMaxConfigBytes, "sweep spec");
  } catch (const core::IoError&) {
    throw InputError(path + ": cannot read the sweep spec");
  }
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  return ParseSweepSpec(text, path, dir.string());
}

namespace {

SweepSpec ParseSweepSpecOrThrowYaml(const std::string& text, const std::string& source,
                                    const std::string& base_dir) {
  YamlReader reader = YamlReader::FromString(text, source);
  YAML::Node root = YAML::Load(text);
  if (!root.IsDefined() || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);

  SweepSpec spec;
  spec.source = source;
  const std::string base = reader.GetString("base", "");
  if (base.empty()) reader.Fail("base", "missing: the base trainer config (a path relative to the spec)");
  fs::path base_path(base);
  if (base_path.is_relative()) base_path = fs::path(base_dir) / base_path;
  base_path = base_path.lexically_normal();
  std::error_code error;  // a name too long or not a path at all is no file either (the fuzzer's find)
  if (!fs::is_regular_file(base_path, error)) {
    reader.Fail("base", base_path.string() + ": " + (error ? error.message() : "no such file"));
  }
  spec.base_config = base_path.string();

  reader.MarkRead("set");
  if (root["set"] && !root["set"].IsNull()) {
    if (!root["set"].IsMap()) reader.Fail("set", "expected a mapping of config keys to values");
    Flatten(root["set"], "", source, spec.set);
    for (auto& [key, value] : spec.set) {
      if (key == "algorithm.cache_dir" && fs::path(value).is_relative() && !value.empty()) {
        value = (fs::path(base_dir) / value).lexically_normal().string();
      }
    }
  }

  // The main product: named axes (fixed order), then `axes` (file order).
  for (const NamedAxis& named : kNamedAxes) {
    reader.MarkRead(named.spec_key);
    if (root[named.spec_key] && !root[named.spec_key].IsNull()) {
      spec.axes.push_back(NamedAxisFrom(named, root[named.spec_key], source, named.spec_key));
    }
  }
  reader.MarkRead("axes");
  if (root["axes"] && !root["axes"].IsNull()) {
    if (!root["axes"].IsMap()) reader.Fail("axes", "expected a mapping of config keys to lists of values");
    for (const auto& kv : root["axes"]) {
      const std::string key = KeyText(kv.first, source, "axes");
      spec.axes.push_back(GenericAxisFrom(key, kv.second, source, "axes." + key));
    }
  }
  reader.MarkRead("extra");
  if (root["extra"] && !root["extra"].IsNull()) {
    if (!root["extra"].IsSequence())
      reader.Fail("extra", "expected a list of mappings, e.g. [{algorithm: sac}]");
    for (size_t i = 0; i < root["extra"].size(); ++i) {
      spec.extra.push_back(ExtraProduct(root["extra"][i], source, "extra[" + std::to_string(i) + "]"));
    }
  }
  reader.RejectUnknown();

  CheckProduct(spec.axes, spec, "the main axes");
  for (size_t i = 0; i < spec.extra.size(); ++i)
    CheckProduct(spec.extra[i], spec, "extra[" + std::to_string(i) + "]");
  auto add_columns = [&spec](const std::vector<SweepAxis>& axes) {
    for (const auto& axis : axes) {
      if (std::find(spec.column_keys.begin(), spec.column_keys.end(), axis.key) == spec.column_keys.end()) {
        spec.column_keys.push_back(axis.key);
        spec.columns.push_back(axis.column);
      }
    }
  };
  add_columns(spec.axes);
  for (const auto& axes : spec.extra) add_columns(axes);

  // The base config's algorithm (trials of one algorithm run at one speed), unless `set` overrides it.
  spec.base_algorithm = "wm_sac";
  YAML::Node base_root;
  try {
    base_root = YAML::Load(core::ReadInputFile(spec.base_config, core::kMaxConfigBytes, "configuration"));
  } catch (const core::IoError& e) {
    throw InputError(spec.base_config + ": cannot read the base config of " + source + ": " + e.what());
  } catch (const YAML::Exception& e) {
    throw InputError(spec.base_config + ": malformed YAML (the base config of " + source + "): " + e.what());
  }
  if (const std::string* v = FindOverride(spec.set, "algorithm.name")) {
    spec.base_algorithm = *v;
  } else if (base_root["algorithm"] && base_root["algorithm"]["name"]) {
    spec.base_algorithm = NodeText(base_root["algorithm"]["name"]);
  }
  return spec;
}

}  // namespace

SweepSpec ParseSweepSpec(const std::string& text, const std::string& source, const std::string& base_dir) {
  // yaml-cpp and std::filesystem throw on inputs the checks above do not
  // foresee (the fuzzer found a tagged null key and a 'base' too long for a
  // file name): they are the spec's errors, not ours.
  try {
    return ParseSweepSpecOrThrowYaml(text, source, base_dir);
  } catch (const YAML::Exception& e) {
    throw InputError(source + ": malformed YAML: " + e.what());
  } catch (const fs::filesystem_error& e) {
    throw InputError(source + ": " + e.what());
  }
}

std::vector<Trial> ExpandTrials(const SweepSpec& spec) {
  std::vector<Trial> trials;
  AppendProduct(spec, spec.axes, trials);
  for (const auto& axes : spec.extra) AppendProduct(spec, axes, trials);
  std::map<std::string, int> names;
  for (Trial& t : trials) {
    // A trial's name is a directory and a log's name (trials/<name>, logs/<name>.txt).
    try {
      core::CheckPathComponent(t.name, "its name");
    } catch (const InputError& e) {
      throw InputError(spec.source + ": trial " + std::to_string(t.index) + ": " + e.what() +
                       " (trial names join the axis values' labels; choose other values)");
    }
    if (!names.emplace(t.name, t.index).second) {
      throw InputError(spec.source + ": trials " + std::to_string(names[t.name]) + " and " +
                       std::to_string(t.index) + " would both be named '" + t.name +
                       "' (the same values twice, or values that differ only in punctuation)");
    }
  }
  return trials;
}

std::vector<Override> TrialOverrides(const Trial& t, const std::string& cache_dir) {
  std::vector<Override> o = {
      {"run.name", t.name}, {"agent.threads", "1"}, {"algorithm.cache_dir", cache_dir}};
  o.insert(o.end(), t.overrides.begin(), t.overrides.end());
  return o;
}

TrainerConfig TrialConfig(const SweepSpec& spec, const Trial& trial, const std::string& cache_dir) {
  YamlReader reader = YamlReader::FromFile(spec.base_config);
  for (const auto& [key, value] : TrialOverrides(trial, cache_dir)) reader.Override(key + "=" + value);
  return LoadTrainerConfig(reader);
}

std::string CacheGroup(const TrainerConfig& config) {
  const experiment::CachePlan plan = experiment::PlanCaches(config.experiment);
  if (plan.caches.empty()) return "";
  std::vector<std::string> keys;
  for (const experiment::PlannedCache& c : plan.caches) {
    char hex[32];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(c.key));
    keys.push_back(hex);
  }
  std::sort(keys.begin(), keys.end());
  std::string group = plan.caches.front().options.cache_dir + ":";
  for (size_t i = 0; i < keys.size(); ++i) group += (i ? "," : "") + keys[i];
  return group;
}

}  // namespace vvc::apps
