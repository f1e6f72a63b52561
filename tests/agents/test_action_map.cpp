// The paper's action mappings (linear_map, clip_action_space,
// map_clip_action_space and the WM-SAC-W residual space) against hand-computed
// values and their stated guarantees.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "vvc/agents/action_map.h"
#include "vvc/core/error.h"

namespace vvc::agents {
namespace {

TEST(ActionMap, LinearMapEndpointsAndCentre) {
  const ActionMap map({-2.0, 0.0}, {2.0, 1.5}, {});
  double a[2];
  const double lo[2] = {-1.0, -1.0}, mid[2] = {0.0, 0.0}, hi[2] = {1.0, 1.0}, q[2] = {0.5, -0.5};
  map.Map(lo, nullptr, a);
  EXPECT_DOUBLE_EQ(a[0], -2.0);
  EXPECT_DOUBLE_EQ(a[1], 0.0);
  map.Map(mid, nullptr, a);
  EXPECT_DOUBLE_EQ(a[0], 0.0);
  EXPECT_DOUBLE_EQ(a[1], 0.75);
  map.Map(hi, nullptr, a);
  EXPECT_DOUBLE_EQ(a[0], 2.0);
  EXPECT_DOUBLE_EQ(a[1], 1.5);
  map.Map(q, nullptr, a);  // k = (2, 0.75), b = (0, 0.75)
  EXPECT_DOUBLE_EQ(a[0], 1.0);
  EXPECT_DOUBLE_EQ(a[1], 0.375);
}

TEST(ActionMap, DynamicBoundsHandComputed) {
  // a in [-2, 2], lambda = 0.25: delta = 0.5.
  ResidualInterval r = DynamicResidualBounds(/*a_m=*/0.5, -2.0, 2.0, /*lambda=*/0.25);
  EXPECT_DOUBLE_EQ(r.lo, -0.5);  // box not binding: (-delta, delta)
  EXPECT_DOUBLE_EQ(r.hi, 0.5);
  r = DynamicResidualBounds(/*a_m=*/1.8, -2.0, 2.0, 0.25);
  EXPECT_DOUBLE_EQ(r.lo, -0.5);
  EXPECT_NEAR(r.hi, 0.2, 1e-15);  // 0.5 - max(1.8 + 0.5 - 2, 0)
  r = DynamicResidualBounds(/*a_m=*/-1.9, -2.0, 2.0, 0.25);
  EXPECT_NEAR(r.lo, -0.1, 1e-15);  // -0.5 - min(-1.9 - 0.5 + 2, 0)
  EXPECT_DOUBLE_EQ(r.hi, 0.5);

  const ActionMap map({-2.0}, {2.0}, {ActionMapKind::kResidual, 0.25});
  const double a_m = 1.8;
  double a = 0.0;
  const double p_lo = -1.0, p_hi = 1.0, p_mid = 0.0;
  map.Map(&p_lo, &a_m, &a);
  EXPECT_NEAR(a, 1.3, 1e-15);
  map.Map(&p_hi, &a_m, &a);
  EXPECT_NEAR(a, 2.0, 1e-15);
  map.Map(&p_mid, &a_m, &a);  // b = (0.2 - 0.5)/2 = -0.15
  EXPECT_NEAR(a, 1.65, 1e-15);
}

TEST(ActionMap, DynamicMappingNeverLeavesTheBox) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const std::vector<double> a_min = {-2.0, -1.0, 0.0, -0.3}, a_max = {2.0, 1.0, 2.0, 5.0};
  for (int trial = 0; trial < 200; ++trial) {
    const double lambda = u01(rng);
    const ActionMap map(a_min, a_max, {ActionMapKind::kResidual, lambda});
    for (int j = 0; j < 500; ++j) {
      double a_m[4], p[4], a[4];
      for (int i = 0; i < 4; ++i) {
        a_m[i] = a_min[i] + (a_max[i] - a_min[i]) * u01(rng);
        p[i] = 2.0 * u01(rng) - 1.0;
      }
      if (j == 0) {  // the box corners and the bounds of the pre-action
        for (int i = 0; i < 4; ++i) {
          a_m[i] = (i % 2) ? a_max[i] : a_min[i];
          p[i] = (i / 2) ? 1.0 : -1.0;
        }
      }
      map.Map(p, a_m, a);
      for (int i = 0; i < 4; ++i) {
        ASSERT_GE(a[i], a_min[i]);
        ASSERT_LE(a[i], a_max[i]);
        // The formula itself (before the rounding clamp) keeps the box.
        const ResidualInterval r = DynamicResidualBounds(a_m[i], a_min[i], a_max[i], lambda);
        ASSERT_LE(r.lo, r.hi);
        ASSERT_GE(a_m[i] + r.lo, a_min[i] - 1e-12);
        ASSERT_LE(a_m[i] + r.hi, a_max[i] + 1e-12);
        ASSERT_GE(a_m[i] + MapToInterval(p[i], r.lo, r.hi), a_min[i] - 1e-12);
        ASSERT_LE(a_m[i] + MapToInterval(p[i], r.lo, r.hi), a_max[i] + 1e-12);
        // The residual never exceeds delta in magnitude.
        const double delta = lambda * (a_max[i] - a_min[i]) / 2.0;
        ASSERT_LE(std::abs(a[i] - a_m[i]), delta + 1e-12);
      }
    }
  }
}

TEST(ActionMap, LambdaZeroIsTheReference) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const ActionMap map({-2.0, 0.0}, {2.0, 3.0}, {ActionMapKind::kResidual, 0.0});
  for (int j = 0; j < 1000; ++j) {
    const double a_m[2] = {-2.0 + 4.0 * u01(rng), 3.0 * u01(rng)};
    const double p[2] = {2.0 * u01(rng) - 1.0, 2.0 * u01(rng) - 1.0};
    double a[2];
    map.Map(p, a_m, a);
    EXPECT_EQ(a[0], a_m[0]);
    EXPECT_EQ(a[1], a_m[1]);
  }
}

TEST(ActionMap, LambdaOneAtTheCentreIsTheLinearMap) {
  const std::vector<double> a_min = {-2.0, 0.5}, a_max = {2.0, 3.5};
  const ActionMap residual(a_min, a_max, {ActionMapKind::kResidual, 1.0});
  const ActionMap linear(a_min, a_max, {});
  const double centre[2] = {0.0, 2.0};
  for (double p0 = -1.0; p0 <= 1.0; p0 += 0.125) {
    const double p[2] = {p0, -p0};
    double a_r[2], a_l[2];
    residual.Map(p, centre, a_r);
    linear.Map(p, nullptr, a_l);
    EXPECT_NEAR(a_r[0], a_l[0], 1e-14);
    EXPECT_NEAR(a_r[1], a_l[1], 1e-14);
  }
}

TEST(ActionMap, WideResidualSpaceIsTheWholeBox) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const std::vector<double> a_min = {-2.0, 0.0}, a_max = {2.0, 2.0};
  const ActionMap wide(a_min, a_max, {ActionMapKind::kResidualWide, 1.0});
  const ActionMap linear(a_min, a_max, {});
  for (int j = 0; j < 1000; ++j) {
    const double a_m[2] = {-2.0 + 4.0 * u01(rng), 2.0 * u01(rng)};
    const double p[2] = {2.0 * u01(rng) - 1.0, 2.0 * u01(rng) - 1.0};
    const ResidualInterval r = WideResidualBounds(a_m[0], a_min[0], a_max[0]);
    EXPECT_DOUBLE_EQ(r.lo, a_min[0] - a_m[0]);
    EXPECT_DOUBLE_EQ(r.hi, a_max[0] - a_m[0]);
    double a_w[2], a_l[2];
    wide.Map(p, a_m, a_w);
    linear.Map(p, nullptr, a_l);
    for (int i = 0; i < 2; ++i) {
      EXPECT_GE(a_w[i], a_min[i]);
      EXPECT_LE(a_w[i], a_max[i]);
      // Same k, b as the dynamic map: algebraically the linear map of a_rp.
      EXPECT_NEAR(a_w[i], a_l[i], 1e-14);
    }
  }
  // Its end points reach the box from any reference.
  const double a_m[2] = {1.5, 0.25}, lo[2] = {-1.0, -1.0}, hi[2] = {1.0, 1.0};
  double a[2];
  wide.Map(lo, a_m, a);
  EXPECT_NEAR(a[0], -2.0, 1e-15);
  EXPECT_NEAR(a[1], 0.0, 1e-15);
  wide.Map(hi, a_m, a);
  EXPECT_NEAR(a[0], 2.0, 1e-15);
  EXPECT_NEAR(a[1], 2.0, 1e-15);
}

TEST(ActionMap, ClampsOutOfRangeInputs) {
  const ActionMap map({-1.0}, {1.0}, {ActionMapKind::kResidual, 0.5});
  const double a_m = 1.2, p = 1.5;  // OPF overshoot, pre-action beyond tanh's range
  double a = 0.0;
  map.Map(&p, &a_m, &a);
  EXPECT_DOUBLE_EQ(a, 1.0);
}

// The paper's eq. (linear_map) on the 33-bus feeder's bounds (IB-ERs [-2, 2],
// SVC [0, 2]): k = 2, b = 0 and k = 1, b = 1, and its inverse.
TEST(ActionMap, LinearMapAtTheBoundsAndItsInverse) {
  const ActionMap map({-2, -2, -2, 0}, {2, 2, 2, 2}, {});
  double out[4];
  const double lower[4] = {-1, -1, -1, -1}, upper[4] = {1, 1, 1, 1}, mid[4] = {0, 0, 0, 0};
  map.Map(lower, nullptr, out);
  EXPECT_EQ(std::vector<double>(out, out + 4), (std::vector<double>{-2, -2, -2, 0}));
  map.Map(upper, nullptr, out);
  EXPECT_EQ(std::vector<double>(out, out + 4), (std::vector<double>{2, 2, 2, 2}));
  map.Map(mid, nullptr, out);
  EXPECT_EQ(std::vector<double>(out, out + 4), (std::vector<double>{0, 0, 0, 1}));
  const double beyond[4] = {1.5, -7, 0.25, -1.0000001};
  map.Map(beyond, nullptr, out);
  EXPECT_EQ(std::vector<double>(out, out + 4), (std::vector<double>{2, -2, 0.5, 0}));
  const double mvar[4] = {0.6, -1.4, 2.0, 0.5}, outside[4] = {3.0, -2.5, 0.0, 7.0};
  double pre[4];
  map.LinearPreAction(mvar, pre);
  EXPECT_EQ(std::vector<double>(pre, pre + 4), (std::vector<double>{0.3, -0.7, 1.0, -0.5}));
  map.LinearPreAction(outside, pre);
  EXPECT_EQ(std::vector<double>(pre, pre + 4), (std::vector<double>{1.0, -1.0, 0.0, 1.0}));
}

// A device without reactive range (a_min == a_max) is allowed by every kind
// and always gets its one value; its pre-action is 0.
TEST(ActionMap, ComponentWithoutRangeMapsToItsOnlyValue) {
  for (ActionMapKind kind :
       {ActionMapKind::kLinear, ActionMapKind::kResidual, ActionMapKind::kResidualWide}) {
    const ActionMap map({-1.0, 0.5}, {1.0, 0.5}, {kind, 0.3});
    for (double p : {-1.0, -0.3, 0.0, 0.8, 1.0}) {
      const double pre[2] = {p, p}, a_m[2] = {0.2, 0.5};
      double a[2];
      map.Map(pre, a_m, a);
      EXPECT_EQ(a[1], 0.5) << ToString(kind);
      EXPECT_GE(a[0], -1.0);
      EXPECT_LE(a[0], 1.0);
    }
    const double action[2] = {0.4, 0.5};
    double pre[2];
    map.LinearPreAction(action, pre);
    EXPECT_EQ(pre[1], 0.0);
    EXPECT_DOUBLE_EQ(pre[0], 0.4);
  }
}

TEST(ActionMap, BatchMatchesSingle) {
  const ActionMap map({-2.0, 0.0}, {2.0, 1.0}, {ActionMapKind::kResidual, 0.4});
  const double p[6] = {0.1, -0.2, 0.9, 0.3, -1.0, 1.0}, a_m[6] = {0.0, 0.5, 1.9, 0.9, -2.0, 0.1};
  double batch[6], single[2];
  map.MapBatch(3, p, a_m, batch);
  for (int j = 0; j < 3; ++j) {
    map.Map(p + 2 * j, a_m + 2 * j, single);
    EXPECT_EQ(batch[2 * j], single[0]);
    EXPECT_EQ(batch[2 * j + 1], single[1]);
  }
}

TEST(ActionMap, BadInputsNameTheProblem) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([] {
              ActionMap({-1.0}, {1.0}, {ActionMapKind::kResidual, 1.5});
            }).find("lambda"),
            std::string::npos);
  EXPECT_NE(message([] { ActionMap({-1.0, 2.5}, {1.0, 2.0}, {}); }).find("component 1"), std::string::npos);
  EXPECT_NE(message([] { ActionMap({-1.0, NAN}, {1.0, 2.0}, {}); }).find("component 1"), std::string::npos);
  EXPECT_NE(message([] { ActionMap({-1.0}, {1.0, 2.0}, {}); }).find("a_max has 2"), std::string::npos);
  EXPECT_NE(message([] { ParseActionMapKind("clipped"); }).find("clipped"), std::string::npos);
  EXPECT_EQ(ParseActionMapKind("residual_wide"), ActionMapKind::kResidualWide);
  const ActionMap residual({-1.0}, {1.0}, {ActionMapKind::kResidual, 0.5});
  EXPECT_NE(message([&] {
              double p = 0.0, a = 0.0;
              residual.Map(&p, nullptr, &a);
            }).find("reference"),
            std::string::npos);
}

}  // namespace
}  // namespace vvc::agents
