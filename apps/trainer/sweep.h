// `trainer --sweep <spec.yaml> --jobs N --out <dir>`: runs the trials of a
// sweep (the product of its axes) as separate trainer processes, N at a time,
// and keeps <dir>/index.csv up to date. docs/SWEEPS.md is the user guide.
//
// Layout of <dir>:
//   index.csv          trial,status,run_dir,<swept keys>,exit_code,attempts,wall_seconds,rank,message
//                      (run_dir relative to <dir>); rewritten atomically on every change
//   trials/<name>/     one run directory per trial (docs/RUN_DIRECTORY.md)
//   logs/<name>.txt    the trial process's stdout and stderr (appended across attempts)
//   refcache/          the reference-action cache shared by every trial
//   warmup/<name>/     the one-step runs that build the cache before the trials start
//
// Resumable: a trial whose status.txt says `done` is skipped, one with a
// checkpoint (checkpoint.bin) is restarted with
// `trainer --resume <dir>`, any other is started afresh (its
// stale directory removed). Under Open MPI (`mpirun -np K trainer --sweep`),
// rank r runs trials i with i % K == r, each rank with N local slots, and
// rank 0 writes the index from the statuses the others send it.
#pragma once

#include <string>

namespace vvc::apps {

struct SweepArgs {
  std::string spec_path;    // the sweep spec (YAML)
  int jobs = 1;             // trials run at once by this process (per MPI rank)
  std::string out_dir;      // the sweep directory
  std::string trainer_exe;  // binary launched per trial, e.g. /proc/self/exe
  bool dry_run = false;     // print the trials, their state and commands; launch and write nothing
};

// Returns 0 when every trial is done, 1 when some failed (or an I/O error
// stopped the sweep), 2 on bad input (spec, arguments), 128 + signal when
// interrupted by SIGINT/SIGTERM/SIGHUP (running trials are stopped with
// SIGTERM and resume on the next launch). Never throws.
int RunSweep(const SweepArgs& args);

}  // namespace vvc::apps
