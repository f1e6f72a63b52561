// End-to-end checks of the opf command-line interface.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <sstream>

#include "test_process.h"
#include "test_util.h"

namespace {

using vvc::test::CommandRun;
using vvc::test::RunCommand;

const std::string kOpf = std::string(VVC_BIN_DIR) + "/opf";

// The value of `key=` on the last line of `output`.
std::string Field(const std::string& output, const std::string& key) {
  std::string last;
  std::istringstream in(output);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) last = line;
  }
  const std::string tag = key + "=";
  size_t pos = 0;
  while ((pos = last.find(tag, pos)) != std::string::npos) {
    if (pos == 0 || last[pos - 1] == ' ') break;
    ++pos;
  }
  if (pos == std::string::npos) return "";
  const size_t start = pos + tag.size();
  return last.substr(start, last.find(' ', start) - start);
}

std::vector<double> List(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  for (std::string cell; std::getline(ss, cell, ';');) v.push_back(std::stod(cell));
  return v;
}

TEST(OpfCli, SummaryLineMatchesMatpowerReference) {
  for (const auto& row : vvc::test::ReadOpfPoints()) {
    if (row.case_name != "case33bw" || row.load_scale != 1.0) continue;
    char args[128];
    std::snprintf(args, sizeof args, " --builtin ieee33 --mode hard --load-scale %.2f --pv-mw %.2f",
                  row.load_scale, row.pv_mw);
    const CommandRun r = RunCommand(kOpf + args);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(r.output.rfind("status=optimal loss_mw=", 0), 0u) << r.output;
    EXPECT_NEAR(std::stod(Field(r.output, "loss_mw")), row.loss_mw, 1e-6) << r.output;
    EXPECT_NEAR(std::stod(Field(r.output, "vmin")), row.vmin, 1e-6);
    EXPECT_NEAR(std::stod(Field(r.output, "vmax")), row.vmax, 1e-6);
    const std::vector<double> q = List(Field(r.output, "q_mvar"));
    ASSERT_EQ(q.size(), row.q_mvar.size()) << r.output;
    for (size_t d = 0; d < q.size(); ++d) EXPECT_NEAR(q[d], row.q_mvar[d], 1e-4);
    EXPECT_EQ(Field(r.output, "true_loss_mw"), "");
  }
}

TEST(OpfCli, CaseFileWithExplicitDevicesEqualsBuiltin) {
  const CommandRun a = RunCommand(kOpf + " --case " + vvc::test::SharedData("cases/case69.m") +
                                  " --ibers 5,22,44,63 --svcs 13 --pv-mw 0.75 --mode hard");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  EXPECT_NEAR(std::stod(Field(a.output, "loss_mw")), 0.049839161, 1e-6) << a.output;
  const CommandRun b = RunCommand(kOpf + " --builtin ieee69 --pv-mw 0.75 --mode hard");
  EXPECT_EQ(Field(a.output, "q_mvar"), Field(b.output, "q_mvar"));
  // Devices only where given: one SVC, and no devices at all.
  const CommandRun one = RunCommand(kOpf + " --builtin ieee33 --svcs 17");
  ASSERT_EQ(one.exit_code, 0) << one.output;
  EXPECT_EQ(List(Field(one.output, "q_mvar")).size(), 1u);
  const CommandRun none = RunCommand(kOpf + " --case " + vvc::test::SharedData("cases/case33bw.m"));
  ASSERT_EQ(none.exit_code, 0) << none.output;
  EXPECT_EQ(Field(none.output, "q_mvar"), "");
  EXPECT_NEAR(std::stod(Field(none.output, "loss_mw")), 0.202677, 1e-5);  // the base-case power flow
}

TEST(OpfCli, RxScaleAppendsTheAccurateNetworksFigures) {
  const CommandRun r = RunCommand(kOpf + " --builtin ieee33 --pv-mw 0.75 --rx-scale 1.5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const double model_loss = std::stod(Field(r.output, "loss_mw"));
  const double true_loss = std::stod(Field(r.output, "true_loss_mw"));
  const CommandRun accurate = RunCommand(kOpf + " --builtin ieee33 --pv-mw 0.75");
  // R, X x 1.5 make the model lossier; its action is worse on the real feeder.
  EXPECT_GT(model_loss, true_loss);
  EXPECT_GT(true_loss, std::stod(Field(accurate.output, "loss_mw")));
  EXPECT_NE(Field(r.output, "true_vmin"), "");
  EXPECT_NE(Field(r.output, "true_vmax"), "");
}

TEST(OpfCli, ExitCodes) {
  // Infeasible under hard limits (opf_points.csv), solvable when soft.
  const CommandRun hard = RunCommand(kOpf + " --builtin ieee69 --load-scale 1.2 --mode hard");
  EXPECT_EQ(hard.exit_code, 3) << hard.output;
  EXPECT_EQ(hard.output.find("status=infeasible"), hard.output.rfind("status=")) << hard.output;
  const CommandRun soft = RunCommand(kOpf + " --builtin ieee69 --load-scale 1.2 --mode soft --cv 50");
  EXPECT_EQ(soft.exit_code, 0) << soft.output;
  EXPECT_EQ(RunCommand(kOpf).exit_code, 2);
  EXPECT_EQ(RunCommand(kOpf + " --builtin nope").exit_code, 2);
  EXPECT_EQ(RunCommand(kOpf + " --case /nonexistent.m").exit_code, 2);
  EXPECT_EQ(RunCommand(kOpf + " --builtin ieee33 --case x.m").exit_code, 2);
  EXPECT_EQ(RunCommand(kOpf + " --builtin ieee33 --mode medium").exit_code, 2);
  EXPECT_EQ(RunCommand(kOpf + " --builtin ieee33 --cv -1").exit_code, 2);
  EXPECT_EQ(RunCommand(kOpf + " --builtin ieee33 --ibers 0").exit_code, 2);  // the slack bus
  EXPECT_EQ(RunCommand(kOpf + " --builtin ieee33 --ibers 5,99").exit_code, 2);
  EXPECT_EQ(RunCommand(kOpf + " --builtin ieee33 --svcs x").exit_code, 2);
  EXPECT_EQ(RunCommand(kOpf + " --builtin ieee33 --rx-scale 0").exit_code, 2);
  EXPECT_EQ(RunCommand(kOpf + " --builtin ieee33 --load-scale -1").exit_code, 2);
  const CommandRun bad =
      RunCommand("printf 'mpc.baseMVA = 10;\\nmpc.bus = [\\n1 3 0\\n' > /tmp/vvc_opf_bad.m && " + kOpf +
                 " --case /tmp/vvc_opf_bad.m");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("/tmp/vvc_opf_bad.m"), std::string::npos) << bad.output;
}

}  // namespace
