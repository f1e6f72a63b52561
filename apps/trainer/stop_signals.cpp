#include "stop_signals.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <thread>

namespace vvc::apps {
namespace {

std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the handler needs a lock-free flag");

// The first signal is recorded. A later SIGINT (Ctrl-C pressed again) ends
// the process at once; a later SIGTERM is the same request again and changes
// nothing: Slurm's time limit and scancel send SIGTERM to every process of
// the job, and the sweep driver passes its own on, so a trial gets two or
// three, and the second must not cut its checkpoint short (it did: status
// `running`, `checkpoint.bin.tmp.*` left, the days since the last
// checkpoint lost).
void Record(int signal) {
  int expected = 0;
  if (!g_signal.compare_exchange_strong(expected, signal) && signal == SIGINT) ::_exit(128 + signal);
}

extern "C" void OnStop(int signal) { Record(signal); }

sigset_t StopSet() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

struct sigaction g_old_int, g_old_term;

}  // namespace

StopSignals::StopSignals() {
  g_signal.store(0);
  struct sigaction action {};
  action.sa_handler = OnStop;
  action.sa_flags = SA_RESTART;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, &g_old_int);
  sigaction(SIGTERM, &action, &g_old_term);
  const sigset_t set = StopSet();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  // Lives as long as the process: it only ever waits in sigwait.
  std::thread([set] {
    for (;;) {
      int signal = 0;
      if (sigwait(&set, &signal) == 0) Record(signal);
    }
  }).detach();
}

StopSignals::~StopSignals() {
  const sigset_t set = StopSet();
  pthread_sigmask(SIG_UNBLOCK, &set, nullptr);
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

int StopSignal() { return g_signal.load(); }

}  // namespace vvc::apps
