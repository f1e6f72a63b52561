// `trainer --build-cache --config <yaml> [--set ...]`: builds the reference-
// action caches a run of the configuration reads (run.h PlanCaches) and
// exits, so that a cluster job step can build them once before the sweep's
// trials read them (docs/SWEEPS.md).
//
// Each cache that is already there and checksums is left as it is. Otherwise,
// under mpirun -np N the ranks split its steps (opf::ComputeReferencePart:
// whole warm-start blocks, each rank with algorithm.cache_jobs local worker
// processes), send their parts to rank 0, and rank 0 assembles them and
// writes the file atomically: the same file, byte for byte, as a local build
// with any cache_jobs. Without MPI it is opf::LoadOrComputeReferenceActions
// (with the cache's lock). Rank 0 prints what it did.
#pragma once

#include "config.h"
#include "sweep_mpi.h"
#include "vvc/core/error.h"

namespace vvc::apps {

// A build that failed on some rank, known to every rank (rank 0's message
// names the failed ranks and their reasons): each exits non-zero, cleanly.
struct BuildFailed : core::IoError {
  using core::IoError::IoError;
};

// Returns the exit code (0); bad input throws core::InputError on every rank
// before any solve; a failed solve or transfer on any rank throws BuildFailed
// on every rank.
int BuildCaches(const TrainerConfig& config, Cluster& cluster, bool quiet);

}  // namespace vvc::apps
