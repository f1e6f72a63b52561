// Checked reading of YAML configuration files (apps only: libraries never see
// YAML; STYLE.md principle 5).
//
// Every key a program reads is declared through this reader; after reading,
// RejectUnknown() fails on any key that was not read, so a typo is an error
// and not a silently ignored setting. Every error is a core::InputError whose
// message names the file, the dotted key and what is allowed.
#pragma once

#include <yaml-cpp/yaml.h>

#include <functional>
#include <set>
#include <string>
#include <vector>

namespace vvc::apps {

class YamlReader {
 public:
  // Parses `path`; malformed YAML or a missing file is an InputError naming it.
  static YamlReader FromFile(const std::string& path);
  // `source` names the text in messages.
  static YamlReader FromString(const std::string& text, const std::string& source);
  // A document built in memory (Python's dict door); the same checks.
  static YamlReader FromNode(const YAML::Node& root, const std::string& source);

  // Applies a command-line override "a.b.c=value" (value parsed as YAML).
  void Override(const std::string& assignment);
  // Sets the dotted key to `value`, creating sections as needed.
  void Set(const std::string& key, const YAML::Node& value);

  // Typed getters: the key is dotted ("agent.batch_size"); a missing key
  // yields `fallback`. A present key of the wrong type is an error.
  double GetDouble(const std::string& key, double fallback);
  int GetInt(const std::string& key, int fallback);
  bool GetBool(const std::string& key, bool fallback);
  std::string GetString(const std::string& key, const std::string& fallback);
  // A string restricted to `allowed` (the message lists them).
  std::string GetChoice(const std::string& key, const std::string& fallback,
                        const std::vector<std::string>& allowed);
  std::vector<int> GetIntList(const std::string& key, const std::vector<int>& fallback);
  std::vector<double> GetDoubleList(const std::string& key, const std::vector<double>& fallback);
  // A list of lists of integers ([[100, 35, 6], [200]]).
  std::vector<std::vector<int>> GetIntLists(const std::string& key,
                                            const std::vector<std::vector<int>>& fallback);
  bool Has(const std::string& key) const;
  // Marks a whole subtree as read (for sections read by other code).
  void MarkRead(const std::string& key);

  // Getters with their range check: the value (or `fallback`) must lie in
  // [lo, hi], or above `lo` for GetDoubleAbove.
  int GetIntIn(const std::string& key, int fallback, double lo, double hi);
  double GetDoubleIn(const std::string& key, double fallback, double lo, double hi);
  double GetDoubleAbove(const std::string& key, double fallback, double lo);

  // Range checks: throw InputError "<file>: <key> = <value>: must be <rule>".
  void RequireRange(const std::string& key, double value, double lo, double hi) const;
  void RequireAbove(const std::string& key, double value, double lo) const;
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const;

  // Throws for the first key present in the document that no getter read.
  void RejectUnknown() const;
  // Every key a getter or MarkRead declared so far (their sections included),
  // sorted: the keys RejectUnknown accepts.
  std::vector<std::string> ReadKeys() const { return {read_.begin(), read_.end()}; }

  const std::string& source() const { return source_; }
  // The document as it stands after overrides.
  std::string Dump() const;

 private:
  YamlReader(YAML::Node root, std::string source) : root_(std::move(root)), source_(std::move(source)) {}
  YAML::Node Find(const std::string& key) const;
  template <typename T>
  T Scalar(const std::string& key, const T& fallback, const char* type_name);

  YAML::Node root_;
  std::string source_;
  std::set<std::string> read_;
};

}  // namespace vvc::apps
