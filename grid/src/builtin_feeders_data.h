// Compiled-in tables of the built-in feeders (see builtin_feeders_data.cpp).
#pragma once

namespace vvc::grid::detail {

// MATPOWER columns bus_i type Pd Qd Gs Bs Vm Va baseKV Vmax Vmin.
struct BusRow {
  int number, type;
  double pd_mw, qd_mvar, gs_mw, bs_mvar, vm_pu, va_deg, base_kv, vmax_pu, vmin_pu;
};
// MATPOWER columns bus Pg Qg Vg status.
struct GenRow {
  int bus;
  double pg_mw, qg_mvar, vg_pu;
  int status;
};
// MATPOWER columns fbus tbus r x b ratio angle status.
struct BranchRow {
  int from, to;
  double r_pu, x_pu, b_pu, ratio, angle_deg;
  int status;
};

struct FeederTable {
  const char* key;
  const char* case_name;
  double base_mva;
  const BusRow* buses;
  int bus_count;
  const GenRow* gens;
  int gen_count;
  const BranchRow* branches;
  int branch_count;
};

extern const FeederTable kFeederTables[];
extern const int kFeederTableCount;

}  // namespace vvc::grid::detail
