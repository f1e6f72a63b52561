#include "yaml_reader.h"

#include <cmath>
#include <sstream>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"

namespace vvc::apps {
namespace {

using core::InputError;

std::vector<std::string> SplitKey(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  std::string part;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  return parts;
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

void CollectKeys(const YAML::Node& node, const std::string& prefix, std::vector<std::string>& out) {
  if (!node.IsMap()) return;
  std::set<std::string> seen;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) {
      throw InputError("a key under '" + (prefix.empty() ? std::string("<top level>") : prefix) +
                       "' is not a plain name");
    }
    const std::string key = prefix.empty() ? kv.first.Scalar() : prefix + "." + kv.first.Scalar();
    // YAML's lookup takes the first of two equal keys: the second is a typo
    // that would go unseen.
    if (!seen.insert(kv.first.Scalar()).second) {
      const int line = kv.first.Mark().line + 1;
      throw InputError((line > 0 ? "line " + std::to_string(line) + ": " : std::string()) + "key '" + key +
                       "' appears twice");
    }
    out.push_back(key);
    CollectKeys(kv.second, key, out);
  }
}

}  // namespace

YamlReader YamlReader::FromFile(const std::string& path) {
  std::string text;
  try {
    text = core::ReadInputFile(path, core::kMaxConfigBytes, "configuration");
  } catch (const core::IoError&) {
    throw InputError(path + ": cannot read the configuration file");
  }
  return FromString(text, path);
}

YamlReader YamlReader::FromString(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg);
  }
  return FromNode(root, source);
}

YamlReader YamlReader::FromNode(const YAML::Node& root, const std::string& source) {
  if (!root.IsMap() && !root.IsNull()) throw InputError(source + ": the top level must be a mapping of keys");
  std::vector<std::string> keys;
  try {
    CollectKeys(root, "", keys);  // every key must be a plain name
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
  return YamlReader(root.IsNull() ? YAML::Node(YAML::NodeType::Map) : root, source);
}

void YamlReader::Override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError("--set '" + assignment + "': expected key=value (for example agent.batch_size=64)");
  }
  const std::string key = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::ParserException& e) {
    throw InputError("--set " + key + ": malformed value: " + e.msg);
  }
  Set(key, value);
}

void YamlReader::Set(const std::string& key, const YAML::Node& value) {
  const auto parts = SplitKey(key);
  // yaml-cpp nodes are handles: walk down creating maps as needed.
  std::vector<YAML::Node> chain{root_};
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (!next.IsDefined() || next.IsNull()) {
      chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = chain.back()[parts[i]];
    } else if (!next.IsMap()) {
      throw InputError("--set " + key + ": '" + parts[i] + "' is not a section");
    }
    chain.push_back(next);
  }
  chain.back()[parts.back()] = value;
}

YAML::Node YamlReader::Find(const std::string& key) const {
  YAML::Node node = YAML::Clone(root_);
  for (const auto& part : SplitKey(key)) {
    if (!node.IsMap()) return YAML::Node();
    YAML::Node child = node[part];
    if (!child.IsDefined()) return YAML::Node();
    node = child;
  }
  return node;
}

bool YamlReader::Has(const std::string& key) const {
  const YAML::Node n = Find(key);
  return n.IsDefined() && !n.IsNull();
}

void YamlReader::MarkRead(const std::string& key) {
  read_.insert(key);
  std::vector<std::string> keys;
  CollectKeys(Find(key), key, keys);
  read_.insert(keys.begin(), keys.end());
}

void YamlReader::Fail(const std::string& key, const std::string& what) const {
  throw InputError(source_ + ": " + key + ": " + what);
}

template <typename T>
T YamlReader::Scalar(const std::string& key, const T& fallback, const char* type_name) {
  read_.insert(key);
  // Parent sections count as read.
  for (size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', dot + 1)) {
    read_.insert(key.substr(0, dot));
  }
  const YAML::Node node = Find(key);
  if (!node.IsDefined() || node.IsNull()) return fallback;
  if (!node.IsScalar()) Fail(key, std::string("expected ") + type_name);
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    Fail(key, std::string("expected ") + type_name + ", got '" + node.Scalar() + "'");
  }
}

double YamlReader::GetDouble(const std::string& key, double fallback) {
  const double v = Scalar<double>(key, fallback, "a number");
  if (!std::isfinite(v)) Fail(key, "must be a finite number");
  return v;
}

int YamlReader::GetInt(const std::string& key, int fallback) {
  return Scalar<int>(key, fallback, "an integer");
}

bool YamlReader::GetBool(const std::string& key, bool fallback) {
  return Scalar<bool>(key, fallback, "true or false");
}

std::string YamlReader::GetString(const std::string& key, const std::string& fallback) {
  return Scalar<std::string>(key, fallback, "a string");
}

std::string YamlReader::GetChoice(const std::string& key, const std::string& fallback,
                                  const std::vector<std::string>& allowed) {
  const std::string v = GetString(key, fallback);
  for (const auto& a : allowed) {
    if (a == v) return v;
  }
  Fail(key, "'" + v + "' is not one of: " + Join(allowed));
}

std::vector<double> YamlReader::GetDoubleList(const std::string& key, const std::vector<double>& fallback) {
  read_.insert(key);
  for (size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', dot + 1)) {
    read_.insert(key.substr(0, dot));
  }
  const YAML::Node node = Find(key);
  if (!node.IsDefined() || node.IsNull()) return fallback;
  if (node.IsScalar()) {
    try {
      return {node.as<double>()};
    } catch (const YAML::Exception&) {
      Fail(key, "expected a list of numbers");
    }
  }
  if (!node.IsSequence()) Fail(key, "expected a list of numbers");
  std::vector<double> out;
  for (const auto& item : node) {
    try {
      out.push_back(item.as<double>());
    } catch (const YAML::Exception&) {
      Fail(key,
           "expected a list of numbers, got '" + (item.IsScalar() ? item.Scalar() : "<non-scalar>") + "'");
    }
    if (!std::isfinite(out.back())) Fail(key, "list entries must be finite");
  }
  return out;
}

std::vector<int> YamlReader::GetIntList(const std::string& key, const std::vector<int>& fallback) {
  std::vector<double> fallback_d(fallback.begin(), fallback.end());
  const std::vector<double> values = GetDoubleList(key, fallback_d);
  std::vector<int> out;
  for (double v : values) {
    if (v != std::floor(v)) Fail(key, "expected a list of integers");
    out.push_back(static_cast<int>(v));
  }
  return out;
}

std::vector<std::vector<int>> YamlReader::GetIntLists(const std::string& key,
                                                      const std::vector<std::vector<int>>& fallback) {
  read_.insert(key);
  for (size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', dot + 1)) {
    read_.insert(key.substr(0, dot));
  }
  const YAML::Node node = Find(key);
  if (!node.IsDefined() || node.IsNull()) return fallback;
  const char* expected = "expected a list of lists of integers, such as [[100, 35, 6], [200, 33, 9]]";
  if (!node.IsSequence()) Fail(key, expected);
  std::vector<std::vector<int>> out;
  for (const auto& list : node) {
    if (!list.IsSequence()) Fail(key, expected);
    out.emplace_back();
    for (const auto& item : list) {
      double v = 0.0;
      try {
        v = item.as<double>();
      } catch (const YAML::Exception&) {
        Fail(key,
             std::string(expected) + ", got '" + (item.IsScalar() ? item.Scalar() : "<non-scalar>") + "'");
      }
      if (!std::isfinite(v) || v != std::floor(v) || std::fabs(v) > 1e9) Fail(key, expected);
      out.back().push_back(static_cast<int>(v));
    }
  }
  return out;
}

int YamlReader::GetIntIn(const std::string& key, int fallback, double lo, double hi) {
  const int value = GetInt(key, fallback);
  RequireRange(key, value, lo, hi);
  return value;
}

double YamlReader::GetDoubleIn(const std::string& key, double fallback, double lo, double hi) {
  const double value = GetDouble(key, fallback);
  RequireRange(key, value, lo, hi);
  return value;
}

double YamlReader::GetDoubleAbove(const std::string& key, double fallback, double lo) {
  const double value = GetDouble(key, fallback);
  RequireAbove(key, value, lo);
  return value;
}

void YamlReader::RequireRange(const std::string& key, double value, double lo, double hi) const {
  if (!(value >= lo && value <= hi)) {
    std::ostringstream msg;
    msg << "= " << value << ": must be in [" << lo << ", " << hi << "]";
    Fail(key, msg.str());
  }
}

void YamlReader::RequireAbove(const std::string& key, double value, double lo) const {
  if (!(value > lo)) {
    std::ostringstream msg;
    msg << "= " << value << ": must be > " << lo;
    Fail(key, msg.str());
  }
}

void YamlReader::RejectUnknown() const {
  std::vector<std::string> keys;
  CollectKeys(root_, "", keys);
  for (const auto& key : keys) {
    if (read_.count(key)) continue;
    // Suggest the known keys of the same section.
    const auto dot = key.rfind('.');
    const std::string section = dot == std::string::npos ? "" : key.substr(0, dot + 1);
    std::vector<std::string> siblings;
    for (const auto& r : read_) {
      if (r.rfind(section, 0) == 0 && r.find('.', section.size()) == std::string::npos) {
        siblings.push_back(r.substr(section.size()));
      }
    }
    throw InputError(source_ + ": unknown key '" + key + "'" +
                     (siblings.empty() ? "" : " (known keys here: " + Join(siblings) + ")"));
  }
}

std::string YamlReader::Dump() const {
  YAML::Emitter out;
  out << root_;
  return std::string(out.c_str()) + "\n";
}

}  // namespace vvc::apps
