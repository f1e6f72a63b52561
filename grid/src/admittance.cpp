#include "vvc/grid/admittance.h"

#include <cmath>

namespace vvc::grid {

Admittance BuildAdmittance(const Network& network) {
  const int n = network.BusCount();
  Admittance out;
  std::vector<Eigen::Triplet<Complex>> triplets;
  triplets.reserve(4 * network.branches.size() + n);
  for (int i = 0; i < n; ++i) {
    const Bus& b = network.buses[i];
    // Always present (even if zero) so the diagonal pattern is complete.
    triplets.emplace_back(i, i, Complex(b.gs_mw, b.bs_mvar) / network.base_mva);
  }
  for (int k = 0; k < static_cast<int>(network.branches.size()); ++k) {
    const Branch& br = network.branches[k];
    if (!br.in_service) continue;
    const Complex ys = 1.0 / Complex(br.r_pu, br.x_pu);
    const Complex bc(0.0, br.b_pu / 2.0);
    const Complex tap = std::polar(br.tap, br.shift_deg * M_PI / 180.0);
    BranchAdmittance y;
    y.branch = k;
    y.from = br.from;
    y.to = br.to;
    y.ytt = ys + bc;
    y.yff = y.ytt / (tap * std::conj(tap));
    y.yft = -ys / std::conj(tap);
    y.ytf = -ys / tap;
    triplets.emplace_back(br.from, br.from, y.yff);
    triplets.emplace_back(br.from, br.to, y.yft);
    triplets.emplace_back(br.to, br.from, y.ytf);
    triplets.emplace_back(br.to, br.to, y.ytt);
    out.branches.push_back(y);
  }
  out.ybus.resize(n, n);
  out.ybus.setFromTriplets(triplets.begin(), triplets.end());  // sums duplicates
  out.ybus.makeCompressed();
  return out;
}

}  // namespace vvc::grid
