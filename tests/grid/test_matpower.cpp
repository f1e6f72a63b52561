#include <gtest/gtest.h>

#include <regex>

#include "test_util.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/grid/matpower.h"

namespace vvc::grid {
namespace {

using core::InputError;

const char* kSmallCase = R"(function mpc = tiny
% a three-bus test case
mpc.version = '2';
mpc.baseMVA = 10;
mpc.bus = [
	1	3	0	0	0	0	1	1	0	12.66	1	1	1;
	2	1	0.1	0.06	0	0	1	1	0	12.66	1	1.1	0.9;  % trailing comment
	3	1	0.2	0.1	0	0	1	1	0	12.66	1	1.1	0.9;
];
mpc.gen = [
	1	0	0	10	-10	1	100	1	10	0	0	0	0	0	0	0	0	0	0	0	0;
];
mpc.branch = [
	1	2	0.01	0.02	0	0	0	0	0	0	1	-360	360;
	2	3	0.01	0.02	0	0	0	0	0	0	1	-360	360;
	1	3	0.01	0.02	0	0	0	0	0	0	0	-360	360;
];
mpc.gencost = [
	2	0	0	3	0	20	0;
];
)";

// Parses `text` and returns the error message (empty if it parsed).
std::string ErrorOf(const std::string& text) {
  try {
    ParseMatpowerCase(text, "bad.m");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Matpower, ReadsSmallCase) {
  const Network net = ParseMatpowerCase(kSmallCase, "tiny.m");
  EXPECT_EQ(net.name, "tiny");
  EXPECT_DOUBLE_EQ(net.base_mva, 10.0);
  ASSERT_EQ(net.BusCount(), 3);
  ASSERT_EQ(net.branches.size(), 3u);
  EXPECT_FALSE(net.branches[2].in_service);
  EXPECT_DOUBLE_EQ(net.buses[2].pd_mw, 0.2);
  EXPECT_EQ(net.SlackBus(), 0);
}

struct SharedCase {
  const char* file;
  int buses, branches, open_branches;
  double load_mw, load_mvar;
};

class SharedCases : public ::testing::TestWithParam<SharedCase> {};

TEST_P(SharedCases, ReadsFiguresOfTheReadme) {
  const SharedCase& c = GetParam();
  const Network net = ReadMatpowerCase(test::SharedData(std::string("cases/") + c.file + ".m"));
  EXPECT_EQ(net.BusCount(), c.buses);
  EXPECT_EQ(static_cast<int>(net.branches.size()), c.branches);
  int open = 0;
  for (const Branch& br : net.branches) open += br.in_service ? 0 : 1;
  EXPECT_EQ(open, c.open_branches);
  EXPECT_NEAR(net.TotalLoadMw(), c.load_mw, 1e-9);
  EXPECT_NEAR(net.TotalLoadMvar(), c.load_mvar, 1e-9);
  EXPECT_DOUBLE_EQ(net.base_mva, 10.0);
}

INSTANTIATE_TEST_SUITE_P(Readme, SharedCases,
                         ::testing::Values(SharedCase{"case33bw", 33, 37, 5, 3.715, 2.300},
                                           SharedCase{"case69", 69, 68, 0, 3.8021, 2.6947},
                                           SharedCase{"case118zh", 118, 132, 15, 22.70972, 17.041068}),
                         [](const auto& param_info) { return std::string(param_info.param.file); });

TEST(Matpower, TruncatedMatrixNamesFileAndLine) {
  std::string text = kSmallCase;
  text = text.substr(0, text.find("mpc.branch") + 60);  // cut inside the branch matrix
  const std::string error = ErrorOf(text);
  EXPECT_NE(error.find("bad.m:13"), std::string::npos) << error;
  EXPECT_NE(error.find("not closed"), std::string::npos) << error;
}

TEST(Matpower, TruncatedSharedFileIsRejected) {
  const std::string full = core::ReadFile(test::SharedData("cases/case69.m"));
  for (double fraction : {0.1, 0.3, 0.5, 0.7, 0.9}) {
    const std::string cut = full.substr(0, static_cast<size_t>(fraction * full.size()));
    EXPECT_FALSE(ErrorOf(cut).empty()) << "fraction " << fraction;
  }
}

TEST(Matpower, WrongColumnCount) {
  std::string text = kSmallCase;
  const std::string row = "0.2\t0.1\t0\t0\t1\t1\t0\t12.66\t1\t1.1\t0.9;";
  text.replace(text.find(row), row.size(), "0.2\t0.1\t0\t0\t1\t1\t0\t12.66\t1\t1.1;");
  const std::string error = ErrorOf(text);
  EXPECT_NE(error.find("bad.m:8"), std::string::npos) << error;
  EXPECT_NE(error.find("columns"), std::string::npos) << error;
}

TEST(Matpower, TooFewColumnsEverywhere) {
  const std::string error =
      ErrorOf(std::regex_replace(std::string(kSmallCase), std::regex("\t-360\t360"), ""));
  EXPECT_EQ(error, "");  // 11 branch columns are enough
  const std::string short_branch =
      std::regex_replace(std::string(kSmallCase), std::regex("\t0\t-360\t360|\t1\t-360\t360"), "");
  EXPECT_NE(ErrorOf(short_branch).find("at least 11"), std::string::npos) << ErrorOf(short_branch);
}

TEST(Matpower, MissingBaseMva) {
  std::string text = kSmallCase;
  text.erase(text.find("mpc.baseMVA = 10;"), 17);
  EXPECT_NE(ErrorOf(text).find("missing mpc.baseMVA"), std::string::npos) << ErrorOf(text);
}

TEST(Matpower, NaNIsRejectedWithLine) {
  std::string text = kSmallCase;
  text.replace(text.find("0.1\t0.06"), 3, "NaN");
  const std::string error = ErrorOf(text);
  EXPECT_NE(error.find("bad.m:7"), std::string::npos) << error;
  EXPECT_NE(error.find("NaN"), std::string::npos) << error;
}

TEST(Matpower, GarbageTokenIsRejected) {
  std::string text = kSmallCase;
  text.replace(text.find("0.1\t0.06"), 3, "0.1x");
  EXPECT_NE(ErrorOf(text).find("'0.1x' is not a decimal number"), std::string::npos) << ErrorOf(text);
}

TEST(Matpower, UnknownBusInBranch) {
  std::string text = kSmallCase;
  text.replace(text.find("\t2\t3\t0.01"), 9, "\t2\t9\t0.01");
  EXPECT_NE(ErrorOf(text).find("9 is not in mpc.bus"), std::string::npos) << ErrorOf(text);
}

TEST(Matpower, NegativeImpedance) {
  std::string text = kSmallCase;
  text.replace(text.find("2\t3\t0.01"), 8, "2\t3\t-0.01");
  EXPECT_NE(ErrorOf(text).find("negative"), std::string::npos) << ErrorOf(text);
}

TEST(Matpower, IslandWithoutSlack) {
  std::string text = kSmallCase;
  // Open the only path to bus 3 (branch 2-3); 1-3 is already open.
  const std::string in_service = "2\t3\t0.01\t0.02\t0\t0\t0\t0\t0\t0\t1";
  const auto pos = text.find(in_service);
  ASSERT_NE(pos, std::string::npos);
  text[pos + in_service.size() - 1] = '0';
  EXPECT_NE(ErrorOf(text).find("not connected to the slack"), std::string::npos) << ErrorOf(text);
}

TEST(Matpower, VersionOneRejected) {
  std::string text = kSmallCase;
  text.replace(text.find("'2'"), 3, "'1'");
  EXPECT_NE(ErrorOf(text).find("version"), std::string::npos);
}

TEST(Matpower, MissingFileIsIoError) { EXPECT_THROW(ReadMatpowerCase("/nonexistent/case.m"), core::IoError); }

// What the hardening pass found accepted: a negative bus number, hexadecimal
// numbers, NUL bytes; and an isolated bus, which the power flow took and the
// OPF refused (both refuse it now, here).
TEST(Matpower, BusNumbersNumbersAndBytesAreChecked) {
  const std::string good = core::ReadFile(test::SharedData("cases/case33bw.m"));
  auto error = [](const std::string& text) {
    try {
      ParseMatpowerCase(text, "bad.m");
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("parsed");
  };
  ASSERT_EQ(error(good), "parsed");
  std::string negative = good;
  negative.replace(negative.find("\n\t1\t3\t") + 2, 1, "-5");
  EXPECT_NE(error(negative).find("positive integer"), std::string::npos) << error(negative);
  std::string hex = good;
  hex.replace(hex.find("12.66"), 5, "0x1p3");
  EXPECT_NE(error(hex).find("not a decimal number"), std::string::npos) << error(hex);
  std::string nul = good;
  nul.insert(nul.size() / 2, 1, '\0');
  EXPECT_NE(error(nul).find("NUL"), std::string::npos);
  std::string isolated = good;
  isolated.replace(isolated.find("\n\t33\t1\t") + 5, 1, "4");
  EXPECT_NE(error(isolated).find("isolated"), std::string::npos) << error(isolated);
}

}  // namespace
}  // namespace vvc::grid
