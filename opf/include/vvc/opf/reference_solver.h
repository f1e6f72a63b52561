// Solving the reference OPF of every step of a scenario, in this process or
// in parallel worker processes.
//
// Warm-start blocks: the steps are cut into blocks of `block_steps` (the last
// one may be shorter). Each block starts cold with a fresh OpfSolver; within
// a block each solve starts from the previous optimum (OpfOptions::warm_start).
// The blocks, never the number of processes, decide the warm starts, so the
// result is bit-identical for any `jobs` (a worker runs the same library code
// on the same bits: its job file carries the network and the steps exactly).
//
// Processes: Debian's Ipopt uses the sequential MUMPS, which is not
// thread-safe, so one process never runs two solves at once (ipopt_solver.h).
// jobs = 1 solves in the calling thread. jobs > 1 starts min(jobs, blocks)
// worker processes, each given a contiguous run of whole blocks: every worker
// is a separate program (the vvc-opf-worker executable, see
// ResolveWorkerExecutable) started with posix_spawn, which execs at once, so
// the caller may run any threads (a Python host, an embedding program): no
// lock, allocator or Ipopt state of the caller is ever copied into a child.
// The protocol with a worker is in reference_worker.h.
//
// Workers inherit the caller's environment, stdout and stderr (Ipopt's log
// when opf.print_level > 0), its process group and the calling thread's
// signal mask (a caller that blocks SIGINT/SIGTERM blocks them in its workers
// too); stdin is /dev/null and no other descriptor is passed on. Their job
// and part files live in `scratch_dir` and are removed when the call returns,
// also when it throws; those of a process that no longer exists (killed
// mid-call) are removed by the next call with that `scratch_dir`.
//
// Thread-safety: the functions may run in several threads at once (solves in
// this process are serialised by the Ipopt lock; workers are per call).
//
// Failure: a worker that fails (exit status, signal, an error it reports, a
// missing or corrupt part file) makes the whole call throw core::IoError
// naming the worker, its steps and why; the other workers are killed at once
// (SIGKILL, reaped). An exception thrown by `progress` does the same and is
// rethrown. Results never have gaps. OPF outcomes (infeasible, failed) are
// statuses, never errors.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vvc/grid/network.h"
#include "vvc/grid/scenario.h"
#include "vvc/opf/options.h"

namespace vvc::opf {

// One day of 15-minute steps.
inline constexpr int kDefaultBlockSteps = grid::kStepsPerDay;

// File name of the worker program (built into the build's bin directory).
inline constexpr char kWorkerExecutableName[] = "vvc-opf-worker";

// Raw solver output of steps [first_step, first_step + num_steps): no
// fallbacks applied (reference_cache.h applies them).
struct SolvedSteps {
  int first_step = 0;
  int num_steps = 0;
  int num_devices = 0;
  std::vector<double> q_mvar;     // [(t - first_step) * num_devices + d]
  std::vector<OpfStatus> status;  // per step
};

// Solves the steps of `steps` in this thread: local step j is global step
// first_step + j, and a new block (cold start) begins at every global step
// that is a multiple of block_steps. `model` is the network the OPF is solved
// on (impedances already scaled); `step_done(j + 1)` is called after local
// step j (may be empty). Throws core::InputError if the scenario does not fit
// the network or block_steps < 1.
SolvedSteps SolveReferenceBlocks(const grid::Network& model, const grid::Scenario& steps, int first_step,
                                 const OpfOptions& options, int block_steps,
                                 const std::function<void(int done)>& step_done);

struct ReferenceSolverOptions {
  OpfOptions opf;
  int block_steps = kDefaultBlockSteps;  // >= 1; see "Warm-start blocks" above
  int jobs = 1;                          // >= 1; processes (1: this thread)
  // The worker program for jobs > 1; see ResolveWorkerExecutable.
  std::string worker_executable;
  // Directory of the workers' job and part files (must exist); empty: the
  // system temp dir.
  std::string scratch_dir;
  // Labels the scratch files (the cache key); a worker's part must carry it.
  std::uint64_t tag = 0;
  // Called with (steps done, total steps) as the solve progresses, from the
  // calling thread; the counts never decrease. May be empty.
  std::function<void(int done, int total)> progress;

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// Solves every step of `scenario` on `model` as described above. Throws
// core::InputError for bad options or a scenario that does not fit, and
// core::IoError when the worker program is missing or a worker fails.
SolvedSteps SolveReferenceSteps(const grid::Network& model, const grid::Scenario& scenario,
                                const ReferenceSolverOptions& options);

// The worker program, resolved in this order:
//  1. `configured`, if not empty (an absolute path, or relative to the
//     current directory); it must exist and be executable.
//  2. vvc-opf-worker in the directory of the running executable
//     (/proc/self/exe): the apps and tests of a build, or an installation
//     that keeps the worker beside its programs.
//  3. vvc-opf-worker in ../bin from the directory of the library itself
//     (dladdr): <build>/lib -> <build>/bin in a build tree, <prefix>/lib ->
//     <prefix>/bin in an installation (`cmake --install`): a Python host or
//     another program linking the library.
// Throws core::IoError naming every path tried and how to fix it (build the
// vvc_opf_worker target, or set ReferenceCacheOptions::worker_executable).
std::string ResolveWorkerExecutable(const std::string& configured);

}  // namespace vvc::opf
