// Reference actions for a whole scenario, and their on-disk cache.
//
// The reference action of step t is the soft-mode OPF optimum (by default) on
// the *reference model*: the accurate network with every branch's R and X
// multiplied by rx_scale, after grid::ApplyScenarioStep(t). It depends only on
// the network, its devices, rx_scale, the OPF options and the scenario, so it
// is computed once per scenario and reused by every run that shares them.
//
// Failed steps (OPF not optimal) take the last good action before them (or
// zero, clamped into the device limits, if there is none) and are counted;
// `status` keeps what the solver reported.
//
// Cache file <cache_dir>/<key>.refcache, little-endian binary:
//   "VVCREFC1", u32 format version, u32 0, u64 key, u64 steps, u64 devices,
//   u64 failed steps, f64 q_mvar[steps * devices], u8 status[steps],
//   u64 FNV-1a 64 checksum of everything before it.
// It is written with core::WriteFileAtomically (a partial file never has the
// final name) and loading checks magic, version, key, dimensions, size and
// checksum; any mismatch means "recompute and overwrite".
//
// Parallel build: with jobs > 1 the steps are split into `jobs` contiguous
// chunks, each solved (warm-started within the chunk) by a forked worker
// PROCESS that writes its part to a temporary file; the parent merges the
// parts. A worker that fails makes the whole build fail (core::IoError);
// results never have gaps. Forking copies only the calling thread: call it
// from a process whose other threads hold no locks that the OPF needs (the
// OPF's own Ipopt lock is handled, see ipopt_solver.h).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "vvc/grid/network.h"
#include "vvc/grid/scenario.h"
#include "vvc/opf/options.h"

namespace vvc::opf {

// The paper's reference-model impedance factor of a built-in feeder: 1.5 for
// ieee33 and ieee69 (also MATPOWER names case33bw, case69), 1.3 for ieee118
// (case118zh). Throws core::InputError for any other name.
double DefaultRxScale(const std::string& feeder_name);

struct ReferenceCacheOptions {
  double rx_scale = 1.5;  // R and X factor of the reference model (> 0)
  OpfOptions opf;         // soft mode by default
  int jobs = 1;           // worker processes (1: solve in this process)
  // Directory of the cache files (created if missing) and of the workers'
  // temporary part files; empty: no disk cache, parts in the system temp dir.
  std::string cache_dir;
  // Called with (steps done, total steps) as the build progresses, from the
  // calling thread. May be empty.
  std::function<void(int done, int total)> progress;

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

struct ReferenceActions {
  int num_steps = 0;
  int num_devices = 0;
  std::vector<double> q_mvar;     // [t * num_devices + d], fallbacks applied
  std::vector<OpfStatus> status;  // per step, as the solver reported
  int failed_steps = 0;           // steps whose status is not kOptimal
  std::uint64_t key = 0;
  bool loaded_from_disk = false;
  std::string cache_note;  // how LoadOrComputeReferenceActions got it (for logs)

  double Q(int t, int d) const { return q_mvar[static_cast<size_t>(t) * num_devices + d]; }
};

// FNV-1a 64 of a canonical serialisation of everything the actions depend on
// (not of jobs, cache_dir, progress or print_level).
std::uint64_t ReferenceCacheKey(const grid::Network& network, const grid::Scenario& scenario,
                                const ReferenceCacheOptions& options);
std::string ReferenceCachePath(const std::string& cache_dir, std::uint64_t key);

// Solves every step (no disk cache). Throws core::InputError when the
// scenario does not fit the network, core::IoError when a worker fails.
ReferenceActions ComputeReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                         const ReferenceCacheOptions& options);

// Returns the cached actions if <cache_dir>/<key>.refcache is valid, otherwise
// computes them and writes the file. Requires a non-empty cache_dir. Holds an
// exclusive flock on <cache_dir>/<key>.lock meanwhile, so processes sharing a
// cache (the runs of a sweep) build it once: the others wait, then load it.
ReferenceActions LoadOrComputeReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                               const ReferenceCacheOptions& options);

// The file format above.
std::string SerializeReferenceActions(const ReferenceActions& actions);
// Returns false (and why, in *reason) if `bytes` is not a whole, intact cache
// of `expected_key` with these dimensions.
bool ParseReferenceActions(std::string_view bytes, std::uint64_t expected_key, int num_steps, int num_devices,
                           ReferenceActions* out, std::string* reason);

}  // namespace vvc::opf
