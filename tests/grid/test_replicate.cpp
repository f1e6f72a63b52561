// Synthetic large feeders (replicate.h) and the MATPOWER writer
// (matpower.h). Oracles: the reader gives back exactly what the writer was
// given (the MATPOWER reference cases as input), and N copies behind a tie
// line of near-zero impedance each solve to the base feeder's own voltages,
// with N times its loss.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "test_util.h"
#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/matpower.h"
#include "vvc/grid/powerflow.h"
#include "vvc/grid/replicate.h"

namespace vvc::grid {
namespace {

TEST(MatpowerWriter, TheReaderGivesBackWhatWasWritten) {
  for (const char* name : {"case33bw", "case69", "case118zh"}) {
    const Network a = ReadMatpowerCase(test::SharedData(std::string("cases/") + name + ".m"));
    const Network b = ParseMatpowerCase(FormatMatpowerCase(a), name);
    ASSERT_EQ(a.BusCount(), b.BusCount()) << name;
    ASSERT_EQ(a.branches.size(), b.branches.size()) << name;
    ASSERT_EQ(a.generators.size(), b.generators.size()) << name;
    EXPECT_EQ(a.base_mva, b.base_mva);
    for (int i = 0; i < a.BusCount(); ++i) {
      const Bus &x = a.buses[i], &y = b.buses[i];
      EXPECT_EQ(x.number, y.number);
      EXPECT_EQ(x.type, y.type);
      EXPECT_EQ(x.pd_mw, y.pd_mw);
      EXPECT_EQ(x.qd_mvar, y.qd_mvar);
      EXPECT_EQ(x.gs_mw, y.gs_mw);
      EXPECT_EQ(x.bs_mvar, y.bs_mvar);
      EXPECT_EQ(x.vm_pu, y.vm_pu);
      EXPECT_EQ(x.va_deg, y.va_deg);
      EXPECT_EQ(x.base_kv, y.base_kv);
      EXPECT_EQ(x.vmax_pu, y.vmax_pu);
      EXPECT_EQ(x.vmin_pu, y.vmin_pu);
    }
    for (size_t k = 0; k < a.branches.size(); ++k) {
      const Branch &x = a.branches[k], &y = b.branches[k];
      EXPECT_EQ(x.from, y.from);
      EXPECT_EQ(x.to, y.to);
      EXPECT_EQ(x.r_pu, y.r_pu);
      EXPECT_EQ(x.x_pu, y.x_pu);
      EXPECT_EQ(x.b_pu, y.b_pu);
      EXPECT_EQ(x.tap, y.tap);
      EXPECT_EQ(x.shift_deg, y.shift_deg);
      EXPECT_EQ(x.in_service, y.in_service);
    }
    for (size_t k = 0; k < a.generators.size(); ++k) {
      EXPECT_EQ(a.generators[k].bus, b.generators[k].bus);
      EXPECT_EQ(a.generators[k].pg_mw, b.generators[k].pg_mw);
      EXPECT_EQ(a.generators[k].vg_pu, b.generators[k].vg_pu);
      EXPECT_EQ(a.generators[k].in_service, b.generators[k].in_service);
    }
    PowerFlow pa(a), pb(b);
    EXPECT_EQ(pa.Solve().loss_mw, pb.Solve().loss_mw) << name;  // bit for bit
  }
}

TEST(ReplicateFeeder, OneCopyIsTheBase) {
  const Network base = BuiltinFeeder("ieee33");
  ReplicateOptions o;
  o.copies = 1;
  const Network one = ReplicateFeeder(base, o);
  ASSERT_EQ(one.BusCount(), base.BusCount());
  ASSERT_EQ(one.DeviceCount(), base.DeviceCount());
  PowerFlow a(base), b(one);
  EXPECT_EQ(a.Solve().loss_mw, b.Solve().loss_mw);
}

// Behind a tie line of 1e-6 pu each copy is the base feeder at the same
// source voltage: its voltages are the base's and the loss is N times its own.
TEST(ReplicateFeeder, CopiesBehindAStiffTieSolveToTheBaseFeeder) {
  for (const char* feeder : {"ieee33", "ieee69"}) {
    const Network base = BuiltinFeeder(feeder);
    ReplicateOptions o;
    o.copies = 5;
    o.tie_r_pu = o.tie_x_pu = 1e-6;
    const Network net = ReplicateFeeder(base, o);
    const int n = base.BusCount();
    ASSERT_EQ(net.BusCount(), 5 * n);
    ASSERT_EQ(net.branches.size(), 5 * base.branches.size() + 4);
    int slacks = 0;
    for (const Bus& b : net.buses) slacks += b.type == BusType::kSlack ? 1 : 0;
    EXPECT_EQ(slacks, 1);
    PowerFlow pb(base), pn(net);
    const PowerFlowResult rb = pb.Solve();
    const PowerFlowResult rn = pn.Solve();
    ASSERT_TRUE(rn.converged());
    EXPECT_NEAR(rn.loss_mw, 5 * rb.loss_mw, 1e-4 * rb.loss_mw) << feeder;
    for (int k = 0; k < 5; ++k) {
      for (int i = 0; i < n; ++i) EXPECT_NEAR(rn.vm_pu[k * n + i], rb.vm_pu[i], 1e-5) << feeder << " " << k;
    }
    // Devices: every copy's, IB-ERs first (the action order), on the copy's buses.
    ASSERT_EQ(net.DeviceCount(), 5 * base.DeviceCount());
    int ibers = 0;
    for (const Device& d : base.devices) ibers += d.kind == DeviceKind::kIber ? 1 : 0;
    for (int k = 0; k < 5; ++k) {
      for (int j = 0; j < ibers; ++j) {
        EXPECT_EQ(net.devices[k * ibers + j].bus, base.devices[j].bus + k * n);
        EXPECT_EQ(net.devices[k * ibers + j].kind, DeviceKind::kIber);
      }
    }
    EXPECT_EQ(net.devices.back().kind, base.devices.back().kind);
    EXPECT_EQ(net.devices.back().bus, base.devices.back().bus + 4 * n);
  }
}

// The default tie line lowers each copy's voltages by a little, and the
// written case reads back to the same power flow.
TEST(ReplicateFeeder, DefaultTieLineAndTheWrittenCase) {
  const Network base = BuiltinFeeder("ieee33");
  ReplicateOptions o;
  o.copies = 3;
  const Network net = ReplicateFeeder(base, o);
  PowerFlow pb(base), pn(net);
  const PowerFlowResult rb = pb.Solve(), rn = pn.Solve();
  EXPECT_GT(rn.loss_mw, 3 * rb.loss_mw);
  for (int i = 1; i < base.BusCount(); ++i) {
    EXPECT_LT(rn.vm_pu[base.BusCount() + i], rb.vm_pu[i]);
    EXPECT_GT(rn.vm_pu[base.BusCount() + i], rb.vm_pu[i] - 5e-3);
  }
  const Network back = ParseMatpowerCase(FormatMatpowerCase(net), "copies.m");
  EXPECT_EQ(back.BusCount(), net.BusCount());
  PowerFlow pk(back);
  EXPECT_EQ(pk.Solve().loss_mw, rn.loss_mw);
  EXPECT_NE(FormatMatpowerCase(net).find("iber_buses: [17, 21, 24, 50,"), std::string::npos);
}

TEST(ReplicateFeeder, BadOptionsAreInputErrors) {
  const Network base = BuiltinFeeder("ieee33");
  ReplicateOptions o;
  o.copies = 0;
  EXPECT_THROW(ReplicateFeeder(base, o), core::InputError);
  o.copies = 2;
  o.tie_r_pu = o.tie_x_pu = 0.0;
  EXPECT_THROW(ReplicateFeeder(base, o), core::InputError);
  o.tie_r_pu = NAN;
  EXPECT_THROW(ReplicateFeeder(base, o), core::InputError);
}

}  // namespace
}  // namespace vvc::grid
