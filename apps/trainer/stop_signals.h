// Graceful stops on SIGINT and SIGTERM (Ctrl-C; Slurm's time limit and
// preemption, which send SIGKILL about 30 s later).
//
// While a StopSignals object lives, the first SIGINT or SIGTERM only records
// the signal (StopSignal() returns it): the trainer finishes its step,
// writes a checkpoint and exits with 128 + signal. A second SIGINT (Ctrl-C
// again) ends the process at once (_exit(130)); atomic checkpoint writes
// keep the last good one whole. Further SIGTERMs are ignored: a batch
// system sends one to every process of a job, a sweep driver another, and
// the stop they ask for is already under way (SIGKILL stays the hard stop).
//
// The signals are blocked in the constructing thread, so every thread it
// starts later (rollout workers, LibTorch's and oneDNN's OpenMP threads)
// inherits the block, and a watcher thread takes them with sigwait. No
// compute thread is ever interrupted: a handler running on a thread inside
// oneDNN's JIT kernels corrupted the heap (seen here: about one SIGTERM in
// six during training). Construct it before any thread is started; threads
// that already exist get a handler that records the signal the same way.
// Processes started meanwhile inherit the block (the reference cache's
// workers finish their share; their parent stops after its first step).
#pragma once

namespace vvc::apps {

class StopSignals {
 public:
  StopSignals();   // blocks the signals, starts the watcher, clears any recorded signal
  ~StopSignals();  // unblocks them in this thread and restores the previous handlers
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
};

// The first stop signal received while a StopSignals lives, or 0.
int StopSignal();

}  // namespace vvc::apps
