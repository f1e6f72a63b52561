// Child processes of the sweep driver (POSIX: fork + execve).
//
// Not thread-safe: one driver thread launches, polls and signals its children.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <csignal>
#include <string>
#include <vector>

namespace vvc::apps {

struct ProcessSpec {
  std::string exe;                // path of the program
  std::vector<std::string> args;  // argv[1..]
  std::vector<std::string> env;   // the whole environment, "NAME=value"
  std::string log_path;           // stdout and stderr are appended here; stdin is /dev/null
};

// The environment of a trial: the driver's own minus the MPI launcher's
// variables (OMPI_*, PMIX_*, PMI_*: a trial is not an MPI rank), with
// OMP_NUM_THREADS and OPENBLAS_NUM_THREADS set to `threads`.
std::vector<std::string> TrialEnvironment(char** environ_in, int threads);

// The command line as a shell would take it (for logs and --dry-run).
std::string CommandLine(const ProcessSpec& spec);

class ChildProcess {
 public:
  // Starts the process; throws core::IoError when the log cannot be opened or
  // fork fails. The child gets SIGTERM if the driver dies (PR_SET_PDEATHSIG);
  // if execve fails the child exits with 127 after writing why to the log.
  // The child runs in a process group of its own, so a terminal's Ctrl-C
  // reaches the driver only, which passes one SIGTERM on (a trainer takes a
  // second stop signal as "exit at once").
  static ChildProcess Launch(const ProcessSpec& spec);

  // Non-blocking: true once the process has ended; *exit_code is its exit
  // status, or 128 + n when killed by signal n.
  bool Poll(int* exit_code);
  // Sends `signal` (no-op after the process ended).
  void Signal(int signal) const;
  // SIGTERM (once: not again if Signal(SIGTERM) was sent already), then
  // SIGKILL after `grace`; returns the exit code.
  int Stop(std::chrono::milliseconds grace);

  pid_t pid() const { return pid_; }
  double ElapsedSeconds() const;

 private:
  pid_t pid_ = -1;
  bool ended_ = false;
  mutable bool terminated_ = false;  // SIGTERM sent
  int exit_code_ = -1;
  std::chrono::steady_clock::time_point start_;
};

// Runs to completion (blocking), polling `stop` every 100 ms: when *stop
// becomes non-zero the child is stopped. Returns the exit code.
int RunToCompletion(const ProcessSpec& spec, const volatile std::sig_atomic_t* stop);

}  // namespace vvc::apps
