// Bus admittance matrix and per-branch admittances (MATPOWER's makeYbus
// conventions: pi-model branches with off-nominal tap and phase shift, bus
// shunts Gs + jBs in MW/MVAr at 1 pu divided by baseMVA).
#pragma once

#include <Eigen/Sparse>
#include <complex>
#include <vector>

#include "vvc/grid/network.h"

namespace vvc::grid {

using Complex = std::complex<double>;

struct BranchAdmittance {
  int branch = 0;  // index into Network::branches
  int from = 0;
  int to = 0;
  // I_from = yff V_from + yft V_to, I_to = ytf V_from + ytt V_to (pu).
  Complex yff, yft, ytf, ytt;
};

struct Admittance {
  // n x n, compressed column-major. Its pattern holds every diagonal entry and
  // both (i, k) and (k, i) of every in-service branch, so it is symmetric.
  Eigen::SparseMatrix<Complex> ybus;
  std::vector<BranchAdmittance> branches;  // in-service branches only
};

Admittance BuildAdmittance(const Network& network);

}  // namespace vvc::grid
