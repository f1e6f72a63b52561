// Helpers of the OPF tests: reading the shared MATPOWER OPF references and
// building the operating points they describe.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "vvc/grid/builtin.h"
#include "vvc/grid/network.h"

namespace vvc::test {

inline std::string SharedData(const std::string& rel) { return std::string(VVC_SHARED_DATA) + "/" + rel; }

// One row of reference/opf_points.csv.
struct OpfPoint {
  std::string case_name;  // case33bw or case69
  double load_scale = 1.0;
  double pv_mw = 0.0;
  bool success = false;
  double loss_mw = 0.0, vmin = 0.0, vmax = 0.0;
  std::vector<double> q_mvar;
};

inline std::vector<OpfPoint> ReadOpfPoints() {
  std::ifstream in(SharedData("reference/opf_points.csv"));
  std::vector<OpfPoint> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::vector<std::string> f;
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    if (f.size() != 9) continue;
    OpfPoint p;
    p.case_name = f[0];
    p.load_scale = std::stod(f[2]);
    p.pv_mw = std::stod(f[3]);
    p.success = f[4] == "1";
    p.loss_mw = std::stod(f[5]);
    p.vmin = std::stod(f[6]);
    p.vmax = std::stod(f[7]);
    std::stringstream qs(f[8]);
    while (std::getline(qs, cell, ';')) p.q_mvar.push_back(std::stod(cell));
    rows.push_back(p);
  }
  return rows;
}

inline std::string BuiltinName(const std::string& case_name) {
  if (case_name == "case33bw") return "ieee33";
  if (case_name == "case69") return "ieee69";
  return "ieee118";
}

// The feeder of a reference row: the paper's devices, loads scaled, every
// IB-ER at pv_mw.
inline grid::Network OperatingPoint(const std::string& feeder, double load_scale, double pv_mw) {
  grid::Network net = grid::BuiltinFeeder(feeder);
  grid::ScaleLoads(net, load_scale);
  for (grid::Device& d : net.devices) {
    if (d.kind == grid::DeviceKind::kIber) d.p_mw = pv_mw;
  }
  return net;
}

// Dense matrix of triplets (duplicates summed): a Jacobian or Hessian to
// compare with finite differences.
inline std::vector<std::vector<double>> Dense(int rows, int cols, const std::vector<int>& r,
                                              const std::vector<int>& c, const std::vector<double>& v) {
  std::vector<std::vector<double>> m(rows, std::vector<double>(cols, 0.0));
  for (size_t e = 0; e < v.size(); ++e) m[r[e]][c[e]] += v[e];
  return m;
}

}  // namespace vvc::test
