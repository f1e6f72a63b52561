#include "sweep_spec.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>
#include <set>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "yaml_reader.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;
using core::InputError;

const std::vector<std::string> kAlgorithms = {"mbo", "wmbo", "sac", "wm_sac", "wm_sac_w", "td3", "wm_td3"};
const std::vector<std::string> kFeeders = {"ieee33", "ieee69", "ieee118"};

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

void Flatten(const YAML::Node& node, const std::string& prefix, const std::string& source,
             std::vector<Override>& out) {
  for (const auto& kv : node) {
    const std::string key = (prefix.empty() ? "" : prefix + ".") + kv.first.as<std::string>();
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
    if (!seen.insert(NodeText(v)).second) {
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

// Methods that read reference actions, by the model they come from.
std::string CacheClass(const std::string& algorithm) {
  if (algorithm == "sac" || algorithm == "td3") return "";
  if (algorithm == "mbo") return "accurate";
  return "reference";
}

// Keys the reference actions cannot depend on (learner, run bookkeeping, lambda).
bool CacheIrrelevant(const std::string& key) {
  for (const char* prefix : {"run.", "agent.", "workers."}) {
    if (key.rfind(prefix, 0) == 0) return true;
  }
  return key == "algorithm.lambda" || key == "algorithm.name" || key == "algorithm.cache_jobs";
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
    text = core::ReadFile(path);
  } catch (const core::IoError&) {
    throw InputError(path + ": cannot read the sweep spec");
  }
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  return ParseSweepSpec(text, path, dir.string());
}

SweepSpec ParseSweepSpec(const std::string& text, const std::string& source, const std::string& base_dir) {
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
  if (!fs::is_regular_file(base_path)) reader.Fail("base", base_path.string() + ": no such file");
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

  // Named axes, checked by type, then the generic ones.
  for (const NamedAxis& named : kNamedAxes) {
    const std::string key = named.spec_key;
    if (!reader.Has(key)) {
      reader.MarkRead(key);
      continue;
    }
    if (key == "lambda") {
      for (double v : reader.GetDoubleList(key, {})) reader.RequireRange(key, v, 0.0, 1.0);
    } else if (key == "seed") {
      for (int v : reader.GetIntList(key, {})) {
        if (v < 0) reader.Fail(key, "seeds must be >= 0");
      }
    } else {
      reader.MarkRead(key);
    }
    SweepAxis axis;
    axis.key = named.config_key;
    axis.column = key;
    for (const YAML::Node& v : AxisValues(root[key], source, key)) {
      const std::string value = NodeText(v);
      if (key == "algorithm" && !IsOneOf(value, kAlgorithms)) {
        reader.Fail(key, "'" + value + "' is not one of: " + JoinList(kAlgorithms));
      }
      if (key == "feeder" && !IsOneOf(value, kFeeders)) {
        reader.Fail(key, "'" + value + "' is not one of: " + JoinList(kFeeders));
      }
      axis.values.push_back(value);
      axis.labels.push_back(std::string(named.prefix) + Label(v));
    }
    spec.axes.push_back(std::move(axis));
  }
  reader.MarkRead("axes");
  if (root["axes"] && !root["axes"].IsNull()) {
    if (!root["axes"].IsMap()) reader.Fail("axes", "expected a mapping of config keys to lists of values");
    for (const auto& kv : root["axes"]) {
      SweepAxis axis;
      axis.key = kv.first.as<std::string>();
      axis.column = axis.key;
      if (axis.key.find('.') == std::string::npos) {
        reader.Fail("axes." + axis.key, "expected a dotted config key such as agent.batch_size");
      }
      const std::string short_name = axis.key.substr(axis.key.rfind('.') + 1);
      for (const YAML::Node& v : AxisValues(kv.second, source, "axes." + axis.key)) {
        axis.values.push_back(NodeText(v));
        axis.labels.push_back(Sanitize(short_name) + Label(v));
      }
      spec.axes.push_back(std::move(axis));
    }
  }
  reader.RejectUnknown();

  std::set<std::string> axis_keys;
  for (const auto& axis : spec.axes) {
    if (!axis_keys.insert(axis.key).second) {
      throw InputError(source + ": " + axis.key + " is swept twice (a named axis and axes." + axis.key + ")");
    }
    if (FindOverride(spec.set, axis.key)) {
      throw InputError(source + ": " + axis.key + " is both in set and an axis; keep one");
    }
  }

  // The base config's algorithm (for cache groups), unless `set` overrides it.
  spec.base_algorithm = "wm_sac";
  if (const std::string* v = FindOverride(spec.set, "algorithm.name")) {
    spec.base_algorithm = *v;
  } else {
    try {
      const YAML::Node base_root = YAML::LoadFile(spec.base_config);
      if (base_root["algorithm"] && base_root["algorithm"]["name"]) {
        spec.base_algorithm = NodeText(base_root["algorithm"]["name"]);
      }
    } catch (const YAML::Exception& e) {
      throw InputError(spec.base_config + ": malformed YAML (the base config of " + source +
                       "): " + e.what());
    }
  }
  return spec;
}

std::vector<Trial> ExpandTrials(const SweepSpec& spec) {
  size_t count = 1;
  for (const auto& axis : spec.axes) count *= axis.values.size();
  std::vector<Trial> trials;
  std::map<std::string, int> names;
  std::vector<size_t> digit(spec.axes.size(), 0);
  for (size_t i = 0; i < count; ++i) {
    Trial t;
    t.index = static_cast<int>(i);
    t.overrides = spec.set;
    for (size_t a = 0; a < spec.axes.size(); ++a) {
      const SweepAxis& axis = spec.axes[a];
      t.axis_values.push_back(axis.values[digit[a]]);
      t.overrides.emplace_back(axis.key, axis.values[digit[a]]);
      t.name += (t.name.empty() ? "" : "-") + axis.labels[digit[a]];
    }
    if (t.name.empty()) t.name = "run";
    if (!names.emplace(t.name, t.index).second) {
      throw InputError(spec.source + ": trials " + std::to_string(names[t.name]) + " and " +
                       std::to_string(i) + " would both be named '" + t.name +
                       "' (axis values that differ only in punctuation)");
    }
    const std::string* algorithm = FindOverride(t.overrides, "algorithm.name");
    const std::string cache_class = CacheClass(algorithm ? *algorithm : spec.base_algorithm);
    if (!cache_class.empty()) {
      std::vector<std::string> relevant;
      for (const auto& [k, v] : t.overrides) {
        if (!CacheIrrelevant(k)) relevant.push_back(k + "=" + v);
      }
      std::sort(relevant.begin(), relevant.end());
      t.cache_group = cache_class;
      for (const auto& r : relevant) t.cache_group += ";" + r;
    }
    trials.push_back(std::move(t));
    // Next index, last axis fastest.
    for (size_t a = spec.axes.size(); a-- > 0;) {
      if (++digit[a] < spec.axes[a].values.size()) break;
      digit[a] = 0;
    }
  }
  return trials;
}

}  // namespace vvc::apps
