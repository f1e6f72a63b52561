// Helpers for the grid tests: reading the shared MATPOWER references and
// the OpenDSS references' CSV files.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace vvc::test {

inline std::string SharedData(const std::string& rel) { return std::string(VVC_SHARED_DATA) + "/" + rel; }

struct ReferenceVoltage {
  int bus;
  double vm_pu;
  double va_deg;
};

// Reads reference/pf_<case>.csv (bus,vm_pu,va_deg).
inline std::vector<ReferenceVoltage> ReadReferenceVoltages(const std::string& case_name) {
  std::ifstream in(SharedData("reference/pf_" + case_name + ".csv"));
  std::vector<ReferenceVoltage> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string a, b, c;
    std::getline(ss, a, ',');
    std::getline(ss, b, ',');
    std::getline(ss, c, ',');
    rows.push_back({std::stoi(a), std::stod(b), std::stod(c)});
  }
  return rows;
}

// A small CSV file with a header row (no quoting: the reference files have
// none): its rows' fields by column name.
class CsvTable {
 public:
  explicit CsvTable(const std::string& path) {
    std::ifstream in(path);
    EXPECT_TRUE(in) << "cannot read " << path;
    std::string line;
    if (std::getline(in, line)) header_ = Split(line);
    while (std::getline(in, line)) {
      if (!line.empty()) rows_.push_back(Split(line));
    }
  }
  size_t size() const { return rows_.size(); }
  // Row `r`'s field in column `name` ("" past the row's end: an empty
  // trailing field); a column the header lacks fails the test.
  const std::string& At(size_t r, const std::string& name) const {
    static const std::string empty;
    const auto it = std::find(header_.begin(), header_.end(), name);
    EXPECT_NE(it, header_.end()) << "no column '" << name << "'";
    const size_t c = static_cast<size_t>(it - header_.begin());
    return it == header_.end() || c >= rows_[r].size() ? empty : rows_[r][c];
  }
  double Number(size_t r, const std::string& name) const { return std::stod(At(r, name)); }

 private:
  static std::vector<std::string> Split(const std::string& line) {
    std::vector<std::string> fields;
    std::stringstream row(line);
    std::string field;
    while (std::getline(row, field, ',')) fields.push_back(field);
    return fields;
  }
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

}  // namespace vvc::test
