#include <gtest/gtest.h>

#include <cmath>

#include "test_util.h"
#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/matpower.h"

namespace vvc::grid {
namespace {

class Builtin : public ::testing::TestWithParam<std::pair<const char*, const char*>> {};

TEST_P(Builtin, CarriesExactlyTheFiguresOfTheMatpowerCase) {
  const Network built = BuiltinNetwork(GetParam().first);
  const Network file = ReadMatpowerCase(test::SharedData(std::string("cases/") + GetParam().second + ".m"));
  ASSERT_EQ(built.BusCount(), file.BusCount());
  ASSERT_EQ(built.branches.size(), file.branches.size());
  EXPECT_EQ(built.base_mva, file.base_mva);
  for (int i = 0; i < built.BusCount(); ++i) {
    EXPECT_EQ(built.buses[i].number, file.buses[i].number);
    EXPECT_EQ(built.buses[i].type, file.buses[i].type);
    EXPECT_EQ(built.buses[i].pd_mw, file.buses[i].pd_mw);
    EXPECT_EQ(built.buses[i].qd_mvar, file.buses[i].qd_mvar);
    EXPECT_EQ(built.buses[i].vm_pu, file.buses[i].vm_pu);
  }
  for (size_t k = 0; k < built.branches.size(); ++k) {
    EXPECT_EQ(built.branches[k].from, file.branches[k].from);
    EXPECT_EQ(built.branches[k].to, file.branches[k].to);
    EXPECT_EQ(built.branches[k].r_pu, file.branches[k].r_pu);
    EXPECT_EQ(built.branches[k].x_pu, file.branches[k].x_pu);
    EXPECT_EQ(built.branches[k].in_service, file.branches[k].in_service);
  }
}

INSTANTIATE_TEST_SUITE_P(Feeders, Builtin,
                         ::testing::Values(std::make_pair("ieee33", "case33bw"),
                                           std::make_pair("ieee69", "case69"),
                                           std::make_pair("ieee118", "case118zh")),
                         [](const auto& param_info) { return std::string(param_info.param.first); });

TEST(Builtin, PaperDevicePlacement) {
  const Network net = BuiltinFeeder("ieee33");
  ASSERT_EQ(net.DeviceCount(), 4);
  const int buses[] = {17, 21, 24, 32};
  for (int d = 0; d < 4; ++d) EXPECT_EQ(net.devices[d].bus, buses[d]);
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(net.devices[d].kind, DeviceKind::kIber);
    EXPECT_EQ(net.devices[d].q_min_mvar, -2.0);
    EXPECT_EQ(net.devices[d].q_max_mvar, 2.0);
    EXPECT_EQ(net.devices[d].p_max_mw, 1.5);
  }
  EXPECT_EQ(net.devices[3].kind, DeviceKind::kSvc);
  EXPECT_EQ(net.devices[3].q_min_mvar, 0.0);
  EXPECT_EQ(net.devices[3].q_max_mvar, 2.0);
  EXPECT_EQ(BuiltinFeeder("ieee69").DeviceCount(), 5);
  const Network n118 = BuiltinFeeder("ieee118");
  ASSERT_EQ(n118.DeviceCount(), 10);
  EXPECT_EQ(n118.devices[8].bus, 44);
  EXPECT_EQ(n118.devices[9].bus, 104);
}

TEST(Builtin, CapabilityForm) {
  DeviceOptions options;
  options.q_limit = QLimitMode::kCapability;
  options.iber_p_max_mw = 1.5;
  options.iber_s_rating_mva = 2.5;
  const Network net = BuiltinFeeder("ieee33", options);
  EXPECT_NEAR(net.devices[0].q_max_mvar, std::sqrt(2.5 * 2.5 - 1.5 * 1.5), 1e-12);
  EXPECT_NEAR(net.devices[0].q_min_mvar, -2.0, 1e-12);
  options.iber_s_rating_mva = 1.0;  // below the active capacity
  EXPECT_THROW(BuiltinFeeder("ieee33", options), core::InputError);
}

TEST(Builtin, UnknownNameListsKnownOnes) {
  try {
    BuiltinNetwork("ieee13");
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ieee33"), std::string::npos);
  }
}

TEST(Network, ScaledImpedanceIsTheReferenceModel) {
  const Network net = BuiltinNetwork("ieee33");
  const Network ref = WithScaledImpedance(net, 1.5);
  for (size_t k = 0; k < net.branches.size(); ++k) {
    EXPECT_DOUBLE_EQ(ref.branches[k].r_pu, 1.5 * net.branches[k].r_pu);
    EXPECT_DOUBLE_EQ(ref.branches[k].x_pu, 1.5 * net.branches[k].x_pu);
  }
  EXPECT_THROW(WithScaledImpedance(net, 0.0), core::InputError);
  EXPECT_THROW(WithScaledImpedance(net, -1.0), core::InputError);
}

// What a step changes goes across; nothing else does (the structure, the
// limits), and networks of other sizes are refused.
TEST(Network, CopyOperatingPointCopiesLoadsAndSetPointsOnly) {
  const Network base = BuiltinFeeder("ieee33");
  Network from = base;
  for (int i = 0; i < from.BusCount(); ++i) {
    from.buses[i].pd_mw = 0.01 * (i + 1);
    from.buses[i].qd_mvar = -0.02 * i;
  }
  for (int d = 0; d < from.DeviceCount(); ++d) {
    from.devices[d].p_mw = 0.1 * d;
    from.devices[d].q_mvar = -0.3 + 0.1 * d;
    from.devices[d].q_max_mvar += 1.0;  // not a step value
  }
  from.generators[0].pg_mw = 3.7;
  from.branches[3].r_pu *= 2.0;  // nor this
  Network to = base;
  CopyOperatingPoint(from, to);
  for (int i = 0; i < to.BusCount(); ++i) {
    EXPECT_EQ(to.buses[i].pd_mw, from.buses[i].pd_mw);
    EXPECT_EQ(to.buses[i].qd_mvar, from.buses[i].qd_mvar);
  }
  for (int d = 0; d < to.DeviceCount(); ++d) {
    EXPECT_EQ(to.devices[d].p_mw, from.devices[d].p_mw);
    EXPECT_EQ(to.devices[d].q_mvar, from.devices[d].q_mvar);
    EXPECT_EQ(to.devices[d].q_max_mvar, base.devices[d].q_max_mvar);
  }
  EXPECT_EQ(to.generators[0].pg_mw, 3.7);
  EXPECT_EQ(to.branches[3].r_pu, base.branches[3].r_pu);
  Network other = BuiltinFeeder("ieee69");
  EXPECT_THROW(CopyOperatingPoint(from, other), core::InputError);
}

TEST(Network, PlaceDevicesRejectsBadBuses) {
  Network net = BuiltinNetwork("ieee33");
  EXPECT_THROW(PlaceDevices(net, {40}, {}, {}), core::InputError);
  EXPECT_THROW(PlaceDevices(net, {0}, {}, {}), core::InputError);  // the slack
  EXPECT_THROW(PlaceDevices(net, {}, {-1}, {}), core::InputError);
  // A bus given twice (a typo that doubled a device) is refused, in one list or across both.
  EXPECT_THROW(PlaceDevices(net, {5, 5}, {}, {}), core::InputError);
  EXPECT_THROW(PlaceDevices(net, {5}, {5}, {}), core::InputError);
  EXPECT_NO_THROW(PlaceDevices(net, {5}, {6}, {}));
}

TEST(Network, ValidationCatchesDisconnectedBus) {
  Network net = BuiltinNetwork("ieee33");
  net.branches[17].in_service = false;  // 18-19: cuts off the lateral beyond it
  EXPECT_THROW(ValidateNetwork(net, "test"), core::InputError);
}

}  // namespace
}  // namespace vvc::grid
