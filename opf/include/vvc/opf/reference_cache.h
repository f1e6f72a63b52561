// Reference actions for a whole scenario, and their on-disk cache.
//
// The reference action of step t is the soft-mode OPF optimum (by default) on
// the *reference model*: the accurate network with a grid::ModelError applied
// (the paper's: every branch's R and X multiplied by one factor), after
// grid::ApplyScenarioStep(t). It depends only on
// the network, its devices, the model error, the OPF options, the warm-start blocks
// and the scenario, so it is computed once per scenario and reused by every
// run that shares them.
//
// Failed steps (OPF not optimal) take the last good action before them (or
// zero, clamped into the device limits, if there is none) and are counted;
// `status` keeps what the solver reported.
//
// The pieces: the cache file format (reference_format.h), the solve of every
// step in this process or in worker processes (reference_solver.h; safe to
// call from a process that runs other threads, and bit-identical for any
// `jobs`), and the cache itself (this header: key, file path, lock,
// load-or-compute). Cache file <cache_dir>/<key>.refcache is written with
// core::WriteFileAtomically (a partial file never has the final name);
// loading checks magic, version, key, dimensions, size and checksum, and any
// mismatch means "recompute and overwrite".
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "vvc/grid/model_error.h"
#include "vvc/grid/network.h"
#include "vvc/grid/scenario.h"
#include "vvc/opf/options.h"
#include "vvc/opf/reference_format.h"
#include "vvc/opf/reference_solver.h"

namespace vvc::opf {

// The paper's reference-model impedance factor of a built-in feeder: 1.5 for
// ieee33 and ieee69 (also MATPOWER names case33bw, case69), 1.3 for ieee118
// (case118zh); vvc's 1.5 for the three-phase ieee13, ieee34, ieee37 and
// ieee123 (the paper's factor for its smaller feeders). Throws
// core::InputError for any other name.
double DefaultRxScale(const std::string& feeder_name);

// A user's default cache directory: $XDG_CACHE_HOME/vvc/refcache, else
// $HOME/.cache/vvc/refcache, else /tmp/vvc-refcache (the trainer's default
// for algorithm.cache_dir, so that programs share one cache).
std::string DefaultReferenceCacheDir();

struct ReferenceCacheOptions {
  // How the reference model differs from the network (grid/model_error.h);
  // the paper's 33-bus error by default. Exact: the accurate model's OPF.
  grid::ModelError model = grid::ModelError::Uniform(1.5);
  OpfOptions opf;  // soft mode by default
  int jobs = 1;    // worker processes (1: solve in this thread)
  // Directory of the cache files (created if missing) and of the workers'
  // temporary job and part files; empty: no disk cache, those files in the
  // system temp dir.
  std::string cache_dir;
  // Called with (steps done, total steps) as the build progresses, from the
  // calling thread. May be empty.
  std::function<void(int done, int total)> progress;
  // Steps per warm-start block (>= 1): each block starts cold, so the actions
  // do not depend on `jobs` (reference_solver.h). Part of the cache key.
  int block_steps = kDefaultBlockSteps;
  // The worker program used when jobs > 1. Empty: vvc-opf-worker beside the
  // running executable, else the one in this build's bin directory (see
  // ResolveWorkerExecutable for the exact order). A missing worker is a
  // core::IoError naming the paths tried.
  std::string worker_executable;

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// FNV-1a 64 of the records (records.h) of everything the actions depend on:
// the algorithm, the network (not its name), the model error's rx_scale, the
// OPF options (not print_level), block_steps and the scenario, and for any
// error but a uniform factor, the model network itself (so a uniform
// factor's key is the one of every vvc version before other errors); not of
// jobs, cache_dir, progress or worker_executable.
std::uint64_t ReferenceCacheKey(const grid::Network& network, const grid::Scenario& scenario,
                                const ReferenceCacheOptions& options);
std::string ReferenceCachePath(const std::string& cache_dir, std::uint64_t key);

// The lock every build of a cache file holds (an exclusive flock on
// <cache_dir>/<key>.lock, released by the kernel when the process ends in
// any way), so that builds started together wait for the first one. The lock
// file stays: removing one that another build may be waiting on would let
// two builds run at once. So a cache directory holds <key>.refcache and
// <key>.lock whichever way the cache was built (here, or by trainer
// --build-cache under MPI). Throws core::IoError.
std::string ReferenceCacheLockPath(const std::string& cache_dir, std::uint64_t key);
class ReferenceCacheLock {
 public:
  ReferenceCacheLock(const std::string& cache_dir, std::uint64_t key);
  ~ReferenceCacheLock();
  ReferenceCacheLock(const ReferenceCacheLock&) = delete;
  ReferenceCacheLock& operator=(const ReferenceCacheLock&) = delete;

 private:
  int fd_ = -1;
};

// Solves every step (no disk cache). Throws core::InputError when the
// scenario does not fit the network, core::IoError when the worker program is
// missing or a worker fails.
ReferenceActions ComputeReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                         const ReferenceCacheOptions& options);

// Builds split across processes or machines (trainer --build-cache under
// mpirun): the steps are cut into `parts` contiguous runs of whole warm-start
// blocks (the same cut for every caller); part p (0-based) is solved by
// ComputeReferencePart, with options.jobs local worker processes, and
// AssembleReferenceActions puts all the parts, in order, back into exactly
// what ComputeReferenceActions returns, bit for bit (fallbacks applied, key
// set). A part may be empty when there are more parts than blocks. Both throw
// as ComputeReferenceActions does; Assemble throws core::InputError for parts
// that do not tile the scenario.
SolvedSteps ComputeReferencePart(const grid::Network& network, const grid::Scenario& scenario,
                                 const ReferenceCacheOptions& options, int part, int parts);
ReferenceActions AssembleReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                          const ReferenceCacheOptions& options,
                                          const std::vector<SolvedSteps>& parts);

// The actions of <cache_dir>/<key>.refcache if that file is valid (no lock, no
// solve); false otherwise, with why in *note ("no cache file", "invalid cache
// file (...)").
bool LoadCachedReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                const ReferenceCacheOptions& options, ReferenceActions* out,
                                std::string* note);
// Writes `actions` (of this network, scenario and options) to
// <cache_dir>/<key>.refcache atomically (the directory is created). Throws
// core::IoError.
void WriteCachedReferenceActions(const ReferenceCacheOptions& options, const ReferenceActions& actions);

// Returns the cached actions if <cache_dir>/<key>.refcache is valid, otherwise
// computes them and writes the file. Requires a non-empty cache_dir. Holds an
// exclusive flock on <cache_dir>/<key>.lock meanwhile, so processes sharing a
// cache (the runs of a sweep) build it once: the others wait, then load it.
ReferenceActions LoadOrComputeReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                               const ReferenceCacheOptions& options);

}  // namespace vvc::opf
