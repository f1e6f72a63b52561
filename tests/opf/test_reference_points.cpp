// The OPF against MATPOWER's optima (reference/opf_points.csv) and against the
// grid library's power flow.
#include <gtest/gtest.h>

#include <cmath>

#include "test_util.h"
#include "vvc/grid/powerflow.h"
#include "vvc/opf/ipopt_solver.h"

namespace {

using vvc::opf::OpfOptions;
using vvc::opf::OpfStatus;
using vvc::opf::VoltageMode;

OpfOptions Hard() {
  OpfOptions o;
  o.mode = VoltageMode::kHard;
  return o;
}

TEST(OpfReference, HardModeMatchesMatpowerOnEveryRow) {
  const auto rows = vvc::test::ReadOpfPoints();
  ASSERT_EQ(rows.size(), 18u);
  for (const auto& row : rows) {
    SCOPED_TRACE(row.case_name + " load_scale=" + std::to_string(row.load_scale) +
                 " pv_mw=" + std::to_string(row.pv_mw));
    const auto net =
        vvc::test::OperatingPoint(vvc::test::BuiltinName(row.case_name), row.load_scale, row.pv_mw);
    const vvc::opf::OpfSummary s = vvc::opf::SolveOpf(net, Hard());
    if (!row.success) {
      EXPECT_EQ(s.status, OpfStatus::kInfeasible) << s.message;
      continue;
    }
    ASSERT_EQ(s.status, OpfStatus::kOptimal) << s.message;
    EXPECT_NEAR(s.loss_mw, row.loss_mw, 1e-6);
    EXPECT_NEAR(s.objective, row.loss_mw, 1e-6);
    EXPECT_NEAR(s.vmin_pu, row.vmin, 1e-6);
    EXPECT_NEAR(s.vmax_pu, row.vmax, 1e-6);
    ASSERT_EQ(s.q_mvar.size(), row.q_mvar.size());
    for (size_t d = 0; d < row.q_mvar.size(); ++d)
      EXPECT_NEAR(s.q_mvar[d], row.q_mvar[d], 1e-4) << "device " << d;
  }
}

}  // namespace
