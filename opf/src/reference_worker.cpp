#include "vvc/opf/reference_worker.h"

#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <exception>
#include <limits>

#include "reference_internal.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"
#include "vvc/opf/records.h"

namespace vvc::opf {
namespace {

constexpr char kJobMagic[] = "VVCREFJ2";
constexpr char kPartMagic[] = "VVCREFP1";

void WriteHeader(core::RecordWriter& w, const char* magic) {
  for (int i = 0; i < 8; ++i) w.U8(static_cast<std::uint8_t>(magic[i]));
  w.U32(internal::kFormatVersion);
  w.U32(0);
}

void ReadHeader(core::RecordReader& r, const char* magic, const char* kind) {
  for (int i = 0; i < 8; ++i) {
    if (r.U8() != static_cast<std::uint8_t>(magic[i])) r.Fail(std::string("not a ") + kind + " (bad magic)");
  }
  const std::uint32_t version = r.U32();
  if (version != internal::kFormatVersion) {
    r.Fail(std::string(kind) + " format version " + std::to_string(version) + " is not supported");
  }
  r.U32();  // reserved
}

int ReadInt(core::RecordReader& r, const char* field) {
  const std::int64_t v = r.I64();
  if (v < 0 || v > std::numeric_limits<int>::max()) r.Fail(std::string(field) + " " + std::to_string(v));
  return static_cast<int>(v);
}

// Writes all of `text` to `fd` (EINTR retried); throws core::IoError.
void WriteAll(int fd, std::string_view text) {
  while (!text.empty()) {
    const ssize_t n = ::write(fd, text.data(), text.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw core::IoError(std::string("cannot report progress: ") + std::strerror(errno));
    text.remove_prefix(static_cast<std::size_t>(n));
  }
}

}  // namespace

std::string SerializeReferenceJob(const ReferenceJob& job) {
  core::RecordWriter w;
  WriteHeader(w, kJobMagic);
  w.Bytes(internal::kAlgorithmTag);
  w.U64(job.tag);
  w.Bytes(job.model.name);
  WriteNetwork(w, job.model);
  w.Bool(job.model.IsThreePhase());
  if (job.model.IsThreePhase()) WriteThreePhaseFeeder(w, *job.model.three_phase);
  WriteOpfOptions(w, job.opf);
  w.I64(job.opf.print_level);
  w.I64(job.block_steps);
  w.I64(job.first_step);
  WriteScenario(w, job.steps);
  WriteScenarioTopology(w, job.steps);
  w.Bytes(job.part_path);
  return w.Take();
}

ReferenceJob ParseReferenceJob(std::string_view bytes, const std::string& what) {
  core::RecordReader r(bytes, what);
  ReadHeader(r, kJobMagic, "reference job file");
  const std::string algorithm = r.Bytes();
  if (algorithm != internal::kAlgorithmTag) {
    r.Fail("written for the algorithm '" + algorithm + "', this worker runs '" + internal::kAlgorithmTag +
           "' (a worker of another build)");
  }
  ReferenceJob job;
  job.tag = r.U64();
  const std::string name = r.Bytes();
  job.model = ReadNetwork(r);
  job.model.name = name;
  if (r.Bool()) job.model.three_phase = ReadThreePhaseFeeder(r);
  job.opf = ReadOpfOptions(r);
  job.opf.print_level = ReadInt(r, "print_level");
  job.block_steps = ReadInt(r, "block_steps");
  job.first_step = ReadInt(r, "first step");
  job.steps = ReadScenario(r);
  ReadScenarioTopology(r, job.steps);
  job.part_path = r.Bytes();
  r.ExpectEnd();
  if (job.block_steps < 1 || job.first_step % job.block_steps != 0) {
    r.Fail("first step " + std::to_string(job.first_step) + " does not start a block of " +
           std::to_string(job.block_steps));
  }
  return job;
}

std::string SerializeReferencePart(const SolvedSteps& s, std::uint64_t tag) {
  core::RecordWriter w;
  WriteHeader(w, kPartMagic);
  w.U64(tag);
  w.I64(s.first_step);
  w.I64(s.num_steps);
  w.I64(s.num_devices);
  w.Vector(s.q_mvar);
  std::vector<std::uint8_t> status(s.status.size());
  for (std::size_t t = 0; t < status.size(); ++t) status[t] = static_cast<std::uint8_t>(s.status[t]);
  w.Vector(status);
  const std::uint64_t sum = internal::Fnv1a(w.bytes());
  w.U64(sum);
  return w.Take();
}

SolvedSteps ParseReferencePart(std::string_view bytes, const std::string& what, std::uint64_t* tag) {
  if (bytes.size() < 8) core::RecordReader(bytes, what).Fail("shorter than its checksum");
  const std::string_view body = bytes.substr(0, bytes.size() - 8);
  core::RecordReader tail(bytes.substr(body.size()), what);
  if (tail.U64() != internal::Fnv1a(body)) tail.Fail("checksum mismatch");
  core::RecordReader r(body, what);
  ReadHeader(r, kPartMagic, "reference part file");
  *tag = r.U64();
  SolvedSteps s;
  s.first_step = ReadInt(r, "first step");
  s.num_steps = ReadInt(r, "steps");
  s.num_devices = ReadInt(r, "devices");
  s.q_mvar = r.Vector<double>();
  const std::vector<std::uint8_t> status = r.Vector<std::uint8_t>();
  r.ExpectEnd();
  if (s.q_mvar.size() != static_cast<std::size_t>(s.num_steps) * s.num_devices ||
      status.size() != static_cast<std::size_t>(s.num_steps)) {
    r.Fail("arrays do not match " + std::to_string(s.num_steps) + " steps x " +
           std::to_string(s.num_devices) + " devices");
  }
  s.status.resize(status.size());
  for (std::size_t t = 0; t < status.size(); ++t) {
    if (status[t] > static_cast<std::uint8_t>(OpfStatus::kFailed)) r.Fail("invalid step status");
    s.status[t] = static_cast<OpfStatus>(status[t]);
  }
  return s;
}

std::string FormatWorkerEvent(const WorkerEvent& e) {
  switch (e.kind) {
    case WorkerEvent::Kind::kStep:
      return "step " + std::to_string(e.steps_done) + "\n";
    case WorkerEvent::Kind::kDone:
      return "done\n";
    case WorkerEvent::Kind::kError: {
      std::string text = e.message;
      for (char& c : text) c = c == '\n' || c == '\r' ? ' ' : c;
      return "error " + text + "\n";
    }
  }
  return "error unknown event\n";
}

bool ParseWorkerEvent(std::string_view line, WorkerEvent* e) {
  if (line == "done") {
    *e = WorkerEvent{WorkerEvent::Kind::kDone, 0, ""};
    return true;
  }
  if (line.substr(0, 6) == "error ") {
    *e = WorkerEvent{WorkerEvent::Kind::kError, 0, std::string(line.substr(6))};
    return true;
  }
  if (line.substr(0, 5) == "step ") {
    const std::string_view digits = line.substr(5);
    int n = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), n);
    if (ec != std::errc() || end != digits.data() + digits.size() || n < 0) return false;
    *e = WorkerEvent{WorkerEvent::Kind::kStep, n, ""};
    return true;
  }
  return false;
}

int RunReferenceWorker(const std::string& job_path, int progress_fd) {
  try {
    const ReferenceJob job = ParseReferenceJob(core::ReadFile(job_path), job_path);
    const SolvedSteps solved = SolveReferenceBlocks(
        job.model, job.steps, job.first_step, job.opf, job.block_steps, [progress_fd](int done) {
          WriteAll(progress_fd, FormatWorkerEvent({WorkerEvent::Kind::kStep, done, ""}));
        });
    core::WriteFileAtomically(job.part_path, SerializeReferencePart(solved, job.tag));
    WriteAll(progress_fd, FormatWorkerEvent({WorkerEvent::Kind::kDone, 0, ""}));
    return 0;
  } catch (const std::exception& e) {
    try {
      WriteAll(progress_fd, FormatWorkerEvent({WorkerEvent::Kind::kError, 0, e.what()}));
    } catch (const std::exception&) {
      // The parent is gone: nobody is left to tell.
    }
    return 1;
  }
}

}  // namespace vvc::opf
