// Helpers for the grid tests: reading the shared MATPOWER references.
#pragma once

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

}  // namespace vvc::test
