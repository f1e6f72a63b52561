// The binary records of the OPF's inputs (records.h) and the worker's job,
// part and progress formats (reference_worker.h).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>

#include "test_process.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/opf/records.h"
#include "vvc/opf/reference_worker.h"

namespace {

using vvc::core::InputError;
using vvc::core::RecordReader;
using vvc::core::RecordWriter;

// A network with every field away from its default.
vvc::grid::Network OddNetwork() {
  vvc::grid::Network net = vvc::grid::BuiltinFeeder("ieee33");
  net.name = "odd feeder";
  net.base_mva = 7.25;
  net.buses[3].type = vvc::grid::BusType::kPV;
  net.buses[4].type = vvc::grid::BusType::kIsolated;
  net.buses[5].gs_mw = 0.125;
  net.buses[5].bs_mvar = -0.5;
  net.buses[6].va_deg = -1.0 / 3.0;
  net.buses[7].number = -12;
  net.branches[2].in_service = false;
  net.branches[3].tap = 0.975;
  net.branches[3].shift_deg = 2.5;
  net.branches[4].b_pu = 1e-300;
  net.generators[0].in_service = false;
  net.generators[0].qg_mvar = 0.1 + 0.2;
  net.devices[1].kind = vvc::grid::DeviceKind::kSvc;
  net.devices[2].q_mvar = -0.0;
  return net;
}

// Bit-for-bit equality of two doubles (tells -0.0 from 0.0).
bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void ExpectSameNetwork(const vvc::grid::Network& a, const vvc::grid::Network& b) {
  EXPECT_TRUE(Same(a.base_mva, b.base_mva));
  ASSERT_EQ(a.buses.size(), b.buses.size());
  for (size_t i = 0; i < a.buses.size(); ++i) {
    const auto &x = a.buses[i], &y = b.buses[i];
    EXPECT_EQ(x.number, y.number) << i;
    EXPECT_EQ(x.type, y.type) << i;
    for (auto f : {&vvc::grid::Bus::pd_mw, &vvc::grid::Bus::qd_mvar, &vvc::grid::Bus::gs_mw,
                   &vvc::grid::Bus::bs_mvar, &vvc::grid::Bus::vm_pu, &vvc::grid::Bus::va_deg,
                   &vvc::grid::Bus::base_kv, &vvc::grid::Bus::vmax_pu, &vvc::grid::Bus::vmin_pu}) {
      EXPECT_TRUE(Same(x.*f, y.*f)) << "bus " << i;
    }
  }
  ASSERT_EQ(a.branches.size(), b.branches.size());
  for (size_t i = 0; i < a.branches.size(); ++i) {
    const auto &x = a.branches[i], &y = b.branches[i];
    EXPECT_EQ(x.from, y.from) << i;
    EXPECT_EQ(x.to, y.to) << i;
    EXPECT_EQ(x.in_service, y.in_service) << i;
    for (auto f : {&vvc::grid::Branch::r_pu, &vvc::grid::Branch::x_pu, &vvc::grid::Branch::b_pu,
                   &vvc::grid::Branch::tap, &vvc::grid::Branch::shift_deg}) {
      EXPECT_TRUE(Same(x.*f, y.*f)) << "branch " << i;
    }
  }
  ASSERT_EQ(a.generators.size(), b.generators.size());
  for (size_t i = 0; i < a.generators.size(); ++i) {
    const auto &x = a.generators[i], &y = b.generators[i];
    EXPECT_EQ(x.bus, y.bus);
    EXPECT_EQ(x.in_service, y.in_service);
    EXPECT_TRUE(Same(x.pg_mw, y.pg_mw) && Same(x.qg_mvar, y.qg_mvar) && Same(x.vg_pu, y.vg_pu));
  }
  ASSERT_EQ(a.devices.size(), b.devices.size());
  for (size_t i = 0; i < a.devices.size(); ++i) {
    const auto &x = a.devices[i], &y = b.devices[i];
    EXPECT_EQ(x.kind, y.kind) << i;
    EXPECT_EQ(x.bus, y.bus) << i;
    for (auto f : {&vvc::grid::Device::p_mw, &vvc::grid::Device::p_max_mw, &vvc::grid::Device::q_mvar,
                   &vvc::grid::Device::q_min_mvar, &vvc::grid::Device::q_max_mvar}) {
      EXPECT_TRUE(Same(x.*f, y.*f)) << "device " << i;
    }
  }
}

vvc::grid::Scenario SmallScenario() {
  vvc::grid::Scenario s;
  s.num_steps = 3;
  s.num_buses = 2;
  s.num_ibers = 1;
  s.load_multiplier = {1.0, 0.5, -0.0, 1e-310, 2.0, 3.0};
  s.iber_p_mw = {0.1, 0.2, 0.3};
  return s;
}

// Every proper prefix of `bytes` is refused with an InputError naming `what`.
template <typename Read>
void ExpectEveryTruncationThrows(const std::string& bytes, const std::string& what, Read read) {
  for (size_t n = 0; n < bytes.size(); ++n) {
    try {
      read(std::string_view(bytes).substr(0, n));
      ADD_FAILURE() << "prefix of " << n << " of " << bytes.size() << " bytes was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  }
}

TEST(OpfRecords, NetworkRoundTripIsExactButForTheName) {
  const vvc::grid::Network net = OddNetwork();
  RecordWriter w;
  vvc::opf::WriteNetwork(w, net);
  const std::string bytes = w.Take();
  // 8 base_mva + 4 counts x 8 + buses (2 ints, 9 doubles) + branches (2 ints,
  // 5 doubles, 1 bool) + generators (1 int, 3 doubles, 1 bool) + devices (2 ints, 5 doubles).
  EXPECT_EQ(bytes.size(), 8 + 4 * 8 + net.buses.size() * 88 + net.branches.size() * 57 +
                              net.generators.size() * 33 + net.devices.size() * 56);
  // base_mva first, then the bus count.
  double base;
  std::memcpy(&base, bytes.data(), 8);
  EXPECT_EQ(base, 7.25);
  EXPECT_EQ(static_cast<unsigned char>(bytes[8]), net.buses.size());
  RecordReader r(bytes, "network record");
  const vvc::grid::Network back = vvc::opf::ReadNetwork(r);
  r.ExpectEnd();
  EXPECT_EQ(back.name, "");
  ExpectSameNetwork(net, back);
  ExpectEveryTruncationThrows(bytes, "network record", [](std::string_view b) {
    RecordReader rr(b, "network record");
    vvc::opf::ReadNetwork(rr);
  });
}

TEST(OpfRecords, BadEnumsAndCountsAreRefused) {
  vvc::grid::Network net;
  net.buses.resize(1);
  RecordWriter w;
  vvc::opf::WriteNetwork(w, net);
  std::string bytes = w.Take();
  // The bus type is the i64 after base_mva (8), the count (8) and the number (8).
  bytes[24] = 9;
  RecordReader bad_type(bytes, "rec");
  EXPECT_THROW(vvc::opf::ReadNetwork(bad_type), InputError);
  bytes[24] = 3;
  // A bus count of 2^40 is refused before anything is allocated.
  bytes[8 + 5] = 1;
  RecordReader huge(bytes, "rec");
  EXPECT_THROW(vvc::opf::ReadNetwork(huge), InputError);

  RecordWriter o;
  vvc::opf::WriteOpfOptions(o, vvc::opf::OpfOptions{});
  std::string options = o.Take();
  options[0] = 2;  // mode: neither hard (0) nor soft (1)
  RecordReader bad_mode(options, "rec");
  EXPECT_THROW(vvc::opf::ReadOpfOptions(bad_mode), InputError);
}

TEST(OpfRecords, ScenarioAndOptionsRoundTrip) {
  const vvc::grid::Scenario s = SmallScenario();
  vvc::opf::OpfOptions o;
  o.mode = vvc::opf::VoltageMode::kHard;
  o.cv = 12.5;
  o.vmin_pu = 0.93;
  o.vmax_pu = 1.07;
  o.tolerance = 3e-9;
  o.max_iterations = 77;
  o.warm_start = false;
  o.print_level = 5;
  RecordWriter w;
  vvc::opf::WriteScenario(w, s);
  vvc::opf::WriteOpfOptions(w, o);
  const std::string bytes = w.Take();
  EXPECT_EQ(bytes.size(), 3 * 8 + (8 + 6 * 8) + (8 + 3 * 8) + (8 + 4 * 8 + 8 + 1));
  RecordReader r(bytes, "rec");
  const vvc::grid::Scenario s2 = vvc::opf::ReadScenario(r);
  const vvc::opf::OpfOptions o2 = vvc::opf::ReadOpfOptions(r);
  r.ExpectEnd();
  EXPECT_EQ(s2.num_steps, 3);
  EXPECT_EQ(s2.num_buses, 2);
  EXPECT_EQ(s2.num_ibers, 1);
  ASSERT_EQ(s2.load_multiplier.size(), 6u);
  for (size_t i = 0; i < 6; ++i) EXPECT_TRUE(Same(s.load_multiplier[i], s2.load_multiplier[i])) << i;
  EXPECT_EQ(s2.iber_p_mw, s.iber_p_mw);
  EXPECT_EQ(o2.mode, o.mode);
  EXPECT_EQ(o2.cv, o.cv);
  EXPECT_EQ(o2.vmin_pu, o.vmin_pu);
  EXPECT_EQ(o2.vmax_pu, o.vmax_pu);
  EXPECT_EQ(o2.tolerance, o.tolerance);
  EXPECT_EQ(o2.max_iterations, 77);
  EXPECT_FALSE(o2.warm_start);
  EXPECT_EQ(o2.print_level, 0) << "print_level is not part of the record";

  // A scenario whose arrays do not match its dimensions is refused.
  vvc::grid::Scenario bad = s;
  bad.iber_p_mw.pop_back();
  RecordWriter wb;
  vvc::opf::WriteScenario(wb, bad);
  RecordReader rb(wb.bytes(), "rec");
  EXPECT_THROW(vvc::opf::ReadScenario(rb), InputError);
}

vvc::opf::ReferenceJob SampleJob() {
  vvc::opf::ReferenceJob job;
  job.tag = 0x0123456789abcdefull;
  job.model = OddNetwork();
  job.opf.print_level = 3;
  job.opf.cv = 40.0;
  job.block_steps = 3;
  job.first_step = 6;
  job.steps = SmallScenario();
  // Two topologies of three branches, steps 0 and 2 on the second.
  job.steps.num_branches = 3;
  job.steps.branch_status = {1, 1, 0, 1, 0, 1};
  job.steps.step_topology = {1, 0, 1};
  job.part_path = "/some dir/part.bin";
  return job;
}

TEST(ReferenceWorkerFormats, JobRoundTrip) {
  const vvc::opf::ReferenceJob job = SampleJob();
  const std::string bytes = vvc::opf::SerializeReferenceJob(job);
  EXPECT_EQ(bytes.substr(0, 8), "VVCREFJ2");
  const vvc::opf::ReferenceJob back = vvc::opf::ParseReferenceJob(bytes, "job.bin");
  EXPECT_EQ(back.tag, job.tag);
  EXPECT_EQ(back.model.name, "odd feeder");
  ExpectSameNetwork(job.model, back.model);
  EXPECT_EQ(back.opf.print_level, 3);
  EXPECT_EQ(back.opf.cv, 40.0);
  EXPECT_EQ(back.block_steps, 3);
  EXPECT_EQ(back.first_step, 6);
  EXPECT_EQ(back.steps.num_steps, 3);
  EXPECT_EQ(back.steps.iber_p_mw, job.steps.iber_p_mw);
  EXPECT_EQ(back.steps.num_branches, 3);
  EXPECT_EQ(back.steps.branch_status, job.steps.branch_status);
  EXPECT_EQ(back.steps.step_topology, job.steps.step_topology);
  EXPECT_EQ(back.part_path, job.part_path);
  EXPECT_EQ(vvc::opf::SerializeReferenceJob(back), bytes);

  ExpectEveryTruncationThrows(bytes, "job.bin",
                              [](std::string_view b) { vvc::opf::ParseReferenceJob(b, "job.bin"); });
  EXPECT_THROW(vvc::opf::ParseReferenceJob(bytes + "x", "job.bin"), InputError);
  // Another build's algorithm (the tag's first letter, after the 16-byte
  // header and its u64 length) is refused by name.
  std::string other = bytes;
  other[24] ^= 0x20;
  try {
    vvc::opf::ParseReferenceJob(other, "job.bin");
    ADD_FAILURE() << "another algorithm was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("another build"), std::string::npos) << e.what();
  }
  // A job that does not start a block.
  vvc::opf::ReferenceJob misaligned = job;
  misaligned.first_step = 7;
  EXPECT_THROW(vvc::opf::ParseReferenceJob(vvc::opf::SerializeReferenceJob(misaligned), "job.bin"),
               InputError);
}

TEST(ReferenceWorkerFormats, PartRoundTripAndDamage) {
  vvc::opf::SolvedSteps s;
  s.first_step = 96;
  s.num_steps = 3;
  s.num_devices = 2;
  s.q_mvar = {0.5, -0.25, 1e-17, -0.0, 2.0, 3.5};
  s.status = {vvc::opf::OpfStatus::kOptimal, vvc::opf::OpfStatus::kInfeasible, vvc::opf::OpfStatus::kFailed};
  const std::string bytes = vvc::opf::SerializeReferencePart(s, 42);
  // header 16, tag 8, 3 ints 24, q (8 + 48), status (8 + 3), checksum 8.
  EXPECT_EQ(bytes.size(), 16u + 8 + 24 + 56 + 11 + 8);
  EXPECT_EQ(bytes.substr(0, 8), "VVCREFP1");
  std::uint64_t tag = 0;
  const vvc::opf::SolvedSteps back = vvc::opf::ParseReferencePart(bytes, "part", &tag);
  EXPECT_EQ(tag, 42u);
  EXPECT_EQ(back.first_step, 96);
  EXPECT_EQ(back.num_steps, 3);
  EXPECT_EQ(back.num_devices, 2);
  EXPECT_EQ(std::memcmp(back.q_mvar.data(), s.q_mvar.data(), 6 * sizeof(double)), 0);
  EXPECT_EQ(back.status, s.status);
  ExpectEveryTruncationThrows(bytes, "part", [](std::string_view b) {
    std::uint64_t t;
    vvc::opf::ParseReferencePart(b, "part", &t);
  });
  for (size_t i = 0; i < bytes.size(); ++i) {
    std::string flipped = bytes;
    flipped[i] ^= 0x10;
    std::uint64_t t;
    EXPECT_THROW(vvc::opf::ParseReferencePart(flipped, "part", &t), InputError) << "byte " << i;
  }
}

TEST(ReferenceWorkerFormats, ProgressEvents) {
  using vvc::opf::WorkerEvent;
  EXPECT_EQ(vvc::opf::FormatWorkerEvent({WorkerEvent::Kind::kStep, 17, ""}), "step 17\n");
  EXPECT_EQ(vvc::opf::FormatWorkerEvent({WorkerEvent::Kind::kDone, 0, ""}), "done\n");
  EXPECT_EQ(vvc::opf::FormatWorkerEvent({WorkerEvent::Kind::kError, 0, "two\nlines"}), "error two lines\n");
  WorkerEvent e;
  ASSERT_TRUE(vvc::opf::ParseWorkerEvent("step 17", &e));
  EXPECT_EQ(e.kind, WorkerEvent::Kind::kStep);
  EXPECT_EQ(e.steps_done, 17);
  ASSERT_TRUE(vvc::opf::ParseWorkerEvent("error disk full", &e));
  EXPECT_EQ(e.kind, WorkerEvent::Kind::kError);
  EXPECT_EQ(e.message, "disk full");
  ASSERT_TRUE(vvc::opf::ParseWorkerEvent("done", &e));
  EXPECT_EQ(e.kind, WorkerEvent::Kind::kDone);
  for (const char* bad : {"", "step", "step ", "step 1x", "step -1", "done ", "hello", "errors x"}) {
    EXPECT_FALSE(vvc::opf::ParseWorkerEvent(bad, &e)) << "'" << bad << "'";
  }
}

std::string ReadAll(int fd) {
  std::string out;
  char buffer[256];
  ssize_t n;
  while ((n = ::read(fd, buffer, sizeof buffer)) > 0) out.append(buffer, static_cast<size_t>(n));
  return out;
}

TEST(ReferenceWorker, RunsAJobAndReportsEachStep) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("vvc_worker_test_" + std::to_string(::getpid()))).string();
  std::filesystem::create_directories(dir);
  vvc::opf::ReferenceJob job;
  job.tag = 7;
  job.model = vvc::grid::BuiltinFeeder("ieee33");
  job.block_steps = 2;
  job.first_step = 4;
  job.steps.num_steps = 3;
  job.steps.num_buses = job.model.BusCount();
  for (const auto& d : job.model.devices)
    job.steps.num_ibers += d.kind == vvc::grid::DeviceKind::kIber ? 1 : 0;
  for (int t = 0; t < 3; ++t) {
    for (int i = 0; i < job.steps.num_buses; ++i) job.steps.load_multiplier.push_back(0.8 + 0.1 * t);
    for (int k = 0; k < job.steps.num_ibers; ++k) job.steps.iber_p_mw.push_back(0.5 + 0.2 * t);
  }
  job.part_path = dir + "/part";
  vvc::core::WriteFileAtomically(dir + "/job", vvc::opf::SerializeReferenceJob(job));

  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  EXPECT_EQ(vvc::opf::RunReferenceWorker(dir + "/job", fds[1]), 0);
  ::close(fds[1]);
  EXPECT_EQ(ReadAll(fds[0]), "step 1\nstep 2\nstep 3\ndone\n");
  ::close(fds[0]);
  std::uint64_t tag = 0;
  const vvc::opf::SolvedSteps part =
      vvc::opf::ParseReferencePart(vvc::core::ReadFile(job.part_path), "part", &tag);
  EXPECT_EQ(tag, 7u);
  // Oracle: the same steps solved here; steps 4 | 5 6 are two blocks.
  const vvc::opf::SolvedSteps here =
      vvc::opf::SolveReferenceBlocks(job.model, job.steps, /*first_step=*/4, job.opf, /*block_steps=*/2, {});
  EXPECT_EQ(part.first_step, 4);
  EXPECT_EQ(part.status, here.status);
  EXPECT_EQ(part.q_mvar, here.q_mvar);

  // A missing job file: exit status 1 and the reason as an error line.
  ASSERT_EQ(::pipe(fds), 0);
  EXPECT_EQ(vvc::opf::RunReferenceWorker(dir + "/missing", fds[1]), 1);
  ::close(fds[1]);
  const std::string events = ReadAll(fds[0]);
  ::close(fds[0]);
  EXPECT_EQ(events.rfind("error ", 0), 0u) << events;
  EXPECT_NE(events.find(dir + "/missing"), std::string::npos) << events;
  std::filesystem::remove_all(dir);
}

TEST(ReferenceWorker, ProgramRefusesABadCommandLine) {
  const std::string worker = std::string(VVC_BIN_DIR) + "/vvc-opf-worker";
  const vvc::test::CommandRun run = vvc::test::RunCommand(worker + " --job");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("usage"), std::string::npos) << run.output;
  EXPECT_EQ(vvc::test::RunCommand(worker + " --job x --progress-fd -1").exit_code, 2);
}

}  // namespace
