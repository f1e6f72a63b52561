#include "sweep_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <thread>

#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"

namespace vvc::apps {
namespace {

bool HasPrefix(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

std::string ShellQuote(const std::string& s) {
  if (!s.empty() &&
      s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.,/=:+@%[]") ==
          std::string::npos) {
    return s;
  }
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Writes a whole C string with write(2) (async-signal-safe, for the child before exec).
void WriteAll(int fd, const char* s) {
  size_t n = std::strlen(s);
  while (n > 0) {
    const ssize_t w = ::write(fd, s, n);
    if (w <= 0) return;
    s += w;
    n -= static_cast<size_t>(w);
  }
}

}  // namespace

std::vector<std::string> TrialEnvironment(char** environ_in, int threads) {
  std::vector<std::string> env;
  for (char** e = environ_in; e && *e; ++e) {
    const std::string var = *e;
    if (HasPrefix(var, "OMPI_") || HasPrefix(var, "PMIX_") || HasPrefix(var, "PMI_") ||
        HasPrefix(var, "OMP_NUM_THREADS=") || HasPrefix(var, "OPENBLAS_NUM_THREADS=")) {
      continue;
    }
    env.push_back(var);
  }
  env.push_back("OMP_NUM_THREADS=" + std::to_string(threads));
  env.push_back("OPENBLAS_NUM_THREADS=" + std::to_string(threads));
  return env;
}

std::string CommandLine(const ProcessSpec& spec) {
  std::string out = ShellQuote(spec.exe);
  for (const auto& a : spec.args) out += " " + ShellQuote(a);
  return out;
}

ChildProcess ChildProcess::Launch(const ProcessSpec& spec) {
  // Everything the child needs is prepared before fork: after it only
  // async-signal-safe calls are allowed.
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(spec.exe.c_str()));
  for (const auto& a : spec.args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<char*> envp;
  for (const auto& e : spec.env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);

  const int log_fd = core::OpenForWriting(spec.log_path, O_WRONLY | O_CREAT | O_APPEND);
  const pid_t parent = ::getpid();
  const std::string exec_failed = "sweep: cannot execute " + spec.exe + ": ";

  ChildProcess child;
  child.start_ = std::chrono::steady_clock::now();
  child.pid_ = ::fork();
  if (child.pid_ < 0) {
    const int err = errno;
    ::close(log_fd);
    throw core::IoError("fork failed for " + spec.exe + ": " + std::strerror(err));
  }
  if (child.pid_ == 0) {
    ::setpgid(0, 0);  // out of the terminal's foreground group: the driver forwards stops
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(126);  // the driver died before prctl
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    ::dup2(log_fd, STDOUT_FILENO);
    ::dup2(log_fd, STDERR_FILENO);
    ::execve(spec.exe.c_str(), argv.data(), envp.data());
    WriteAll(STDERR_FILENO, exec_failed.c_str());
    WriteAll(STDERR_FILENO, std::strerror(errno));
    WriteAll(STDERR_FILENO, "\n");
    ::_exit(127);
  }
  ::close(log_fd);
  return child;
}

bool ChildProcess::Poll(int* exit_code) {
  if (!ended_) {
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      ended_ = true;
      exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    } else if (r < 0 && errno != EINTR) {
      ended_ = true;  // not our child any more (should not happen)
      exit_code_ = 255;
    }
  }
  if (ended_ && exit_code) *exit_code = exit_code_;
  return ended_;
}

void ChildProcess::Signal(int signal) const {
  if (!ended_ && pid_ > 0) ::kill(pid_, signal);
  if (signal == SIGTERM) terminated_ = true;
}

int ChildProcess::Stop(std::chrono::milliseconds grace) {
  int code = -1;
  if (Poll(&code)) return code;
  if (!terminated_) Signal(SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (!Poll(&code)) {
    if (std::chrono::steady_clock::now() > deadline) {
      Signal(SIGKILL);
      while (!Poll(&code)) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return code;
}

double ChildProcess::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

int RunToCompletion(const ProcessSpec& spec, const volatile std::sig_atomic_t* stop) {
  ChildProcess child = ChildProcess::Launch(spec);
  int code = -1;
  while (!child.Poll(&code)) {
    if (stop && *stop) return child.Stop(std::chrono::seconds(30));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return code;
}

}  // namespace vvc::apps
