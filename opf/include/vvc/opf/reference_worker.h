// The OPF worker process of the parallel reference solve (reference_solver.h):
// its job file, its part file, its progress protocol and its main routine.
//
// Command line (the parent starts it with posix_spawn):
//   vvc-opf-worker --job <job file> --progress-fd <fd>
// The worker reads the job file, solves its steps with SolveReferenceBlocks,
// writes its part file atomically (core::WriteFileAtomically) at the path the
// job names, and exits 0. Exit status 1: the job failed (the reason was sent
// as an error line); 2: bad command line.
//
// Progress protocol: ASCII lines on <fd> (a pipe to the parent):
//   "step <n>\n"      n steps of the job are solved (n = 1, 2, ...)
//   "error <text>\n"  why the job failed (newlines in <text> become spaces)
//   "done\n"          the part file is written
//
// Job file (core::RecordWriter fields in this order):
//   "VVCREFJ2", u32 format version, u32 0, Bytes algorithm tag (the worker
//   refuses another build's), u64 tag, Bytes network name, network record
//   (records.h), OPF options record, i64 print_level, i64 block_steps,
//   i64 first step, scenario record of the job's steps, its topology record
//   (records.h), Bytes part path.
// Part file:
//   "VVCREFP1", u32 format version, u32 0, u64 tag, i64 first step,
//   i64 steps, i64 devices, vector<f64> q_mvar, vector<u8> status,
//   u64 FNV-1a 64 checksum of everything before it.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "vvc/grid/network.h"
#include "vvc/grid/scenario.h"
#include "vvc/opf/options.h"
#include "vvc/opf/reference_solver.h"

namespace vvc::opf {

struct ReferenceJob {
  std::uint64_t tag = 0;  // ReferenceSolverOptions::tag, echoed in the part
  grid::Network model;    // the network the OPF is solved on (name included)
  OpfOptions opf;         // print_level included
  int block_steps = kDefaultBlockSteps;
  int first_step = 0;     // global index of steps' step 0 (a multiple of block_steps)
  grid::Scenario steps;   // the job's steps only
  std::string part_path;  // where the worker writes its part
};

std::string SerializeReferenceJob(const ReferenceJob& job);
// Throws core::InputError naming `what` (the file) if `bytes` is not a whole
// job of this format version and algorithm.
ReferenceJob ParseReferenceJob(std::string_view bytes, const std::string& what);

std::string SerializeReferencePart(const SolvedSteps& steps, std::uint64_t tag);
// Throws core::InputError naming `what` if `bytes` is not a whole, intact part
// (checksum, statuses, array sizes); returns the part's tag in *tag.
SolvedSteps ParseReferencePart(std::string_view bytes, const std::string& what, std::uint64_t* tag);

// One line of the progress protocol.
struct WorkerEvent {
  enum class Kind { kStep, kError, kDone };
  Kind kind = Kind::kStep;
  int steps_done = 0;   // kStep
  std::string message;  // kError
};
std::string FormatWorkerEvent(const WorkerEvent& event);  // with the trailing newline
// `line` without its newline; false if it is not an event of the protocol.
bool ParseWorkerEvent(std::string_view line, WorkerEvent* event);

// The worker's whole run: job file in, part file and events out. Returns the
// exit status (0 or 1); never throws.
int RunReferenceWorker(const std::string& job_path, int progress_fd);

}  // namespace vvc::opf
