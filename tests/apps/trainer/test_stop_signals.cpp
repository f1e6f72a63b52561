// The trainer's stop signals: the first SIGTERM or SIGINT is recorded; a
// repeated SIGTERM (Slurm's time limit or scancel reaches every process of a
// job, and the sweep driver passes its own on) must not end the process
// before its stop checkpoint is written; a second SIGINT (Ctrl-C again)
// ends it at once. Each case runs in a forked child, whose exit code says
// what the signals did.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "stop_signals.h"

namespace {

constexpr int kSurvived = 42;  // the child's code when the second signal did not end it

// Forks a child that records `first`, then receives `second` and, unless that
// ends it, waits a while and exits with kSurvived. Returns the child's exit code.
int ChildExitCode(int first, int second) {
  const pid_t child = ::fork();
  if (child == 0) {
    vvc::apps::StopSignals signals;
    ::kill(::getpid(), first);  // process-directed, as kill(1), Slurm and the driver send it
    for (int i = 0; i < 2000 && vvc::apps::StopSignal() == 0; ++i) ::usleep(1000);
    if (vvc::apps::StopSignal() != first) ::_exit(1);
    ::kill(::getpid(), second);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the stop checkpoint is written meanwhile
    ::_exit(vvc::apps::StopSignal() == first ? kSurvived : 2);
  }
  int status = 0;
  if (::waitpid(child, &status, 0) != child) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
}

TEST(StopSignals, ARepeatedSigtermDoesNotCutTheStopShort) {
  EXPECT_EQ(ChildExitCode(SIGTERM, SIGTERM), kSurvived);
}

TEST(StopSignals, ASigtermAfterCtrlCDoesNotCutTheStopShort) {
  EXPECT_EQ(ChildExitCode(SIGINT, SIGTERM), kSurvived);
}

TEST(StopSignals, CtrlCAgainEndsTheProcessAtOnce) {
  EXPECT_EQ(ChildExitCode(SIGINT, SIGINT), 128 + SIGINT);
  EXPECT_EQ(ChildExitCode(SIGTERM, SIGINT), 128 + SIGINT);
}

}  // namespace
