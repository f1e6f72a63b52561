// End-to-end checks of the powerflow command-line interface.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>

#include "test_process.h"
#include "test_util.h"

namespace {

using vvc::test::CommandRun;
using vvc::test::RunCommand;

const std::string kPowerflow = std::string(VVC_BIN_DIR) + "/powerflow";

TEST(PowerflowCli, BuiltinSummaryLine) {
  const CommandRun r = RunCommand(kPowerflow + " --builtin ieee33");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("converged=1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("loss_mw=0.2026"), std::string::npos) << r.output;
}

TEST(PowerflowCli, CsvOfCaseFileMatchesReference) {
  const std::string csv = "/tmp/vvc_pf_cli_test.csv";
  const CommandRun r =
      RunCommand(kPowerflow + " --case " + vvc::test::SharedData("cases/case69.m") + " --out-csv " + csv);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "bus,vm_pu,va_deg");
  const auto reference = vvc::test::ReadReferenceVoltages("case69");
  int rows = 0;
  std::string line;
  while (std::getline(in, line)) {
    int bus;
    double vm, va;
    ASSERT_EQ(std::sscanf(line.c_str(), "%d,%lf,%lf", &bus, &vm, &va), 3);
    EXPECT_EQ(bus, reference[rows].bus);
    EXPECT_NEAR(vm, reference[rows].vm_pu, 1e-8);
    ++rows;
  }
  EXPECT_EQ(rows, 69);
}

TEST(PowerflowCli, ExitCodes) {
  EXPECT_EQ(RunCommand(kPowerflow + " --builtin ieee33 --load-scale 6").exit_code, 3);
  EXPECT_EQ(RunCommand(kPowerflow + " --builtin nope").exit_code, 2);
  EXPECT_EQ(RunCommand(kPowerflow + " --case /nonexistent.m").exit_code, 2);
  EXPECT_EQ(RunCommand(kPowerflow).exit_code, 2);
  const CommandRun bad =
      RunCommand("printf 'mpc.baseMVA = 10;\\nmpc.bus = [\\n1 3 0\\n' > /tmp/vvc_bad.m && " + kPowerflow +
                 " --case /tmp/vvc_bad.m");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("/tmp/vvc_bad.m"), std::string::npos) << bad.output;
}

// The feeder generator: a replicated feeder written as a case file solves
// to the same line when read back, and the trainer's keys are printed.
TEST(PowerflowCli, CopiesAreWrittenAsACaseThatSolvesTheSame) {
  const std::string path = "/tmp/vvc_pf_cli_copies_" + std::to_string(::getpid()) + ".m";
  const CommandRun made = RunCommand(kPowerflow + " --builtin ieee33 --copies 3 --write-case " + path);
  ASSERT_EQ(made.exit_code, 0) << made.output;
  EXPECT_NE(made.output.find("99 buses, 12 devices"), std::string::npos) << made.output;
  EXPECT_NE(made.output.find("iber_buses: [17, 21, 24, 50, 54, 57, 83, 87, 90]"), std::string::npos)
      << made.output;
  EXPECT_NE(made.output.find("svc_buses: [32, 65, 98]"), std::string::npos) << made.output;
  const CommandRun read = RunCommand(kPowerflow + " --case " + path);
  ASSERT_EQ(read.exit_code, 0) << read.output;
  const auto last_line = [](const std::string& s) { return s.substr(s.rfind("converged=")); };
  EXPECT_EQ(last_line(read.output), last_line(made.output));
  EXPECT_EQ(RunCommand(kPowerflow + " --builtin ieee33 --copies 0").exit_code, 2);
  EXPECT_EQ(RunCommand(kPowerflow + " --case " + path + " --ibers 5000 --copies 2").exit_code, 2);
  std::remove(path.c_str());
}

}  // namespace
