#include "vvc/opf/reference_solver.h"

#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "reference_internal.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/opf/ipopt_solver.h"
#include "vvc/opf/reference_worker.h"

extern char** environ;

namespace vvc::opf {
namespace {

// The descriptor a worker reports on (see reference_worker.h).
constexpr int kChildProgressFd = 3;

std::string SystemError(const std::string& what) { return what + ": " + std::strerror(errno); }

bool IsExecutableFile(const std::string& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
}

std::string StepRange(int first, int count) {
  return "steps " + std::to_string(first) + ".." + std::to_string(first + count - 1);
}

// One worker process and its files. The destructor kills a live worker
// (SIGKILL), reaps it and removes the files, so no exit path leaves either.
class WorkerProcess {
 public:
  WorkerProcess(int index, int first, int count, std::string job_path, std::string part_path)
      : index_(index), first_(first), count_(count), job_(std::move(job_path)), part_(std::move(part_path)) {}
  ~WorkerProcess() { Kill(); }
  WorkerProcess(const WorkerProcess&) = delete;
  WorkerProcess& operator=(const WorkerProcess&) = delete;

  int first() const { return first_; }
  int count() const { return count_; }
  int fd() const { return fd_; }
  int done() const { return done_; }
  const std::string& job_path() const { return job_; }
  const std::string& part_path() const { return part_; }
  std::string Name() const {
    return "worker " + std::to_string(index_) + " (" + StepRange(first_, count_) + ")";
  }

  void Start(const std::string& executable) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0)
      throw core::IoError(SystemError("reference actions: cannot create a pipe"));
    fd_ = fds[0];
    int write_end = fds[1];
    if (write_end == kChildProgressFd) {
      // dup2 onto itself would keep close-on-exec: move it out of the way.
      write_end = ::fcntl(fds[1], F_DUPFD_CLOEXEC, kChildProgressFd + 1);
      ::close(fds[1]);
      if (write_end < 0) throw core::IoError(SystemError("reference actions: cannot duplicate a pipe"));
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, write_end, kChildProgressFd);
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 34))
    posix_spawn_file_actions_addclosefrom_np(&actions, kChildProgressFd + 1);
#endif
    const std::string fd_text = std::to_string(kChildProgressFd);
    std::vector<char*> argv = {const_cast<char*>(executable.c_str()), const_cast<char*>("--job"),
                               const_cast<char*>(job_.c_str()),       const_cast<char*>("--progress-fd"),
                               const_cast<char*>(fd_text.c_str()),    nullptr};
    pid_t pid = -1;
    const int rc = ::posix_spawn(&pid, executable.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(write_end);
    if (rc != 0) {
      throw core::IoError("reference actions: cannot start the OPF worker " + executable + ": " +
                          std::strerror(rc));
    }
    pid_ = pid;
  }

  // Reads what is available; returns false at end of file (the worker has
  // exited or closed its end). Progress lines update done().
  bool ReadEvents() {
    char buffer[4096];
    ssize_t n;
    do {
      n = ::read(fd_, buffer, sizeof buffer);
    } while (n < 0 && errno == EINTR);
    if (n <= 0) {
      ::close(fd_);
      fd_ = -1;
      return false;
    }
    pending_.append(buffer, static_cast<std::size_t>(n));
    std::size_t end;
    while ((end = pending_.find('\n')) != std::string::npos) {
      WorkerEvent e;
      if (!ParseWorkerEvent(std::string_view(pending_).substr(0, end), &e)) {
        message_ =
            "sent a line outside the protocol: '" + pending_.substr(0, std::min<std::size_t>(end, 80)) + "'";
        bad_protocol_ = true;
      } else if (e.kind == WorkerEvent::Kind::kStep) {
        done_ = std::clamp(e.steps_done, done_, count_);
      } else if (e.kind == WorkerEvent::Kind::kError) {
        message_ = e.message;
      } else {
        finished_ = true;
      }
      pending_.erase(0, end + 1);
    }
    return true;
  }

  // After end of file: reaps the worker and returns its part, or throws
  // core::IoError saying why it has none.
  SolvedSteps Finish(std::uint64_t tag, int num_devices) {
    int status = 0;
    pid_t r;
    do {
      r = ::waitpid(pid_, &status, 0);
    } while (r < 0 && errno == EINTR);
    // ECHILD: the caller reaps children itself (SIGCHLD ignored); then the
    // "done" line and the part decide.
    const bool status_known = r == pid_;
    pid_ = -1;
    const std::string why = message_.empty() ? "" : ": " + message_;
    if (status_known && WIFSIGNALED(status)) {
      Fail("was killed by signal " + std::to_string(WTERMSIG(status)) + why);
    }
    if (status_known && (!WIFEXITED(status) || WEXITSTATUS(status) != 0)) {
      Fail("failed (exit status " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")" +
           (why.empty() ? " without a message" : why));
    }
    if (bad_protocol_) Fail(message_);
    if (!finished_) Fail("exited without reporting its part" + why);
    std::string bytes;
    try {
      bytes = core::ReadFile(part_);
    } catch (const core::IoError& e) {
      Fail(std::string("left no part: ") + e.what());
    }
    std::uint64_t part_tag = 0;
    SolvedSteps s;
    try {
      s = ParseReferencePart(bytes, part_, &part_tag);
    } catch (const core::InputError& e) {
      Fail(std::string("wrote a corrupt part: ") + e.what());
    }
    if (part_tag != tag || s.first_step != first_ || s.num_steps != count_ || s.num_devices != num_devices) {
      Fail("wrote a part of other steps or another job (" + part_ + ")");
    }
    RemoveFiles();
    return s;
  }

  void Kill() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      while (::waitpid(pid_, nullptr, 0) < 0 && errno == EINTR) {
      }
      pid_ = -1;
    }
    RemoveFiles();
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw core::IoError("reference actions: " + Name() + " " + what);
  }
  void RemoveFiles() {
    std::error_code ec;
    std::filesystem::remove(job_, ec);
    std::filesystem::remove(part_, ec);
  }

  int index_;
  int first_, count_;
  std::string job_, part_;
  pid_t pid_ = -1;
  int fd_ = -1;  // read end of the progress pipe
  int done_ = 0;
  std::string pending_;  // an incomplete line
  std::string message_;  // the worker's error line
  bool finished_ = false;
  bool bad_protocol_ = false;
};

// Job and part files ("vvc-ref-<pid>-...") in `dir` of processes that no
// longer exist: a caller killed mid-build (SIGKILL, or a signal it does not
// handle) could not remove its own. Files of live processes are left alone.
void RemoveStaleScratchFiles(const std::string& dir) {
  const std::string prefix = "vvc-ref-";
  std::error_code ec;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const std::string ext = it->path().extension().string();
    if (name.rfind(prefix, 0) != 0 || (ext != ".job" && ext != ".part")) continue;
    const size_t dash = name.find('-', prefix.size());
    if (dash == std::string::npos || dash == prefix.size()) continue;
    const std::string digits = name.substr(prefix.size(), dash - prefix.size());
    if (digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 9) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid == ::getpid() || pid <= 0 || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code remove_ec;
    std::filesystem::remove(it->path(), remove_ec);
  }
}

SolvedSteps SolveInWorkers(const grid::Network& model, const grid::Scenario& scenario,
                           const ReferenceSolverOptions& options, const std::string& executable, int blocks,
                           int num_workers) {
  static std::atomic<unsigned> call_counter{0};
  const std::string dir =
      options.scratch_dir.empty() ? std::filesystem::temp_directory_path().string() : options.scratch_dir;
  RemoveStaleScratchFiles(dir);
  char tag_hex[17];
  std::snprintf(tag_hex, sizeof tag_hex, "%016llx", static_cast<unsigned long long>(options.tag));
  const std::string stem = dir + "/vvc-ref-" + std::to_string(::getpid()) + "-" +
                           std::to_string(call_counter.fetch_add(1)) + "-" + tag_hex + "-";
  const int total = scenario.num_steps;
  std::vector<std::unique_ptr<WorkerProcess>> workers;
  for (int j = 0; j < num_workers; ++j) {
    const long long first_block = static_cast<long long>(blocks) * j / num_workers;
    const long long last_block = static_cast<long long>(blocks) * (j + 1) / num_workers;
    const int first = static_cast<int>(first_block * options.block_steps);
    const int last = static_cast<int>(std::min<long long>(last_block * options.block_steps, total));
    workers.push_back(std::make_unique<WorkerProcess>(
        j, first, last - first, stem + std::to_string(j) + ".job", stem + std::to_string(j) + ".part"));
  }
  for (const auto& w : workers) {
    ReferenceJob job;
    job.tag = options.tag;
    job.model = model;
    job.opf = options.opf;
    job.block_steps = options.block_steps;
    job.first_step = w->first();
    job.steps = internal::SliceScenario(scenario, w->first(), w->count());
    job.part_path = w->part_path();
    core::WriteFileAtomically(w->job_path(), SerializeReferenceJob(job));
  }
  for (const auto& w : workers) w->Start(executable);

  std::vector<std::optional<SolvedSteps>> parts(workers.size());
  std::vector<pollfd> pfds;
  std::vector<int> polled;
  int reported = 0;
  for (;;) {
    pfds.clear();
    polled.clear();
    for (std::size_t j = 0; j < workers.size(); ++j) {
      if (workers[j]->fd() < 0) continue;
      pfds.push_back({workers[j]->fd(), POLLIN, 0});
      polled.push_back(static_cast<int>(j));
    }
    if (pfds.empty()) break;
    if (::poll(pfds.data(), pfds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      throw core::IoError(SystemError("reference actions: poll failed"));
    }
    for (std::size_t k = 0; k < pfds.size(); ++k) {
      if ((pfds[k].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      WorkerProcess& w = *workers[polled[k]];
      if (!w.ReadEvents()) parts[polled[k]] = w.Finish(options.tag, model.DeviceCount());
    }
    int done = 0;
    for (const auto& w : workers) done += w->done();
    if (done > reported && options.progress) {
      reported = done;
      options.progress(done, total);
    }
  }
  SolvedSteps all;
  all.first_step = 0;
  all.num_steps = total;
  all.num_devices = model.DeviceCount();
  for (const std::optional<SolvedSteps>& p : parts) {
    all.q_mvar.insert(all.q_mvar.end(), p->q_mvar.begin(), p->q_mvar.end());
    all.status.insert(all.status.end(), p->status.begin(), p->status.end());
  }
  return all;
}

}  // namespace

namespace internal {

// Rows [first, first + count) of `s`.
grid::Scenario SliceScenario(const grid::Scenario& s, int first, int count) {
  grid::Scenario out;
  out.num_steps = count;
  out.num_buses = s.num_buses;
  out.num_ibers = s.num_ibers;
  const auto rows = [&](const std::vector<double>& v, int columns) {
    const auto begin = v.begin() + static_cast<std::ptrdiff_t>(first) * columns;
    return std::vector<double>(begin, begin + static_cast<std::ptrdiff_t>(count) * columns);
  };
  out.load_multiplier = rows(s.load_multiplier, s.num_buses);
  out.iber_p_mw = rows(s.iber_p_mw, s.num_ibers);
  if (s.HasTopology()) {
    out.num_branches = s.num_branches;
    out.branch_status = s.branch_status;
    out.step_topology.assign(s.step_topology.begin() + first, s.step_topology.begin() + first + count);
  }
  return out;
}

}  // namespace internal

SolvedSteps SolveReferenceBlocks(const grid::Network& model, const grid::Scenario& steps, int first_step,
                                 const OpfOptions& options, int block_steps,
                                 const std::function<void(int done)>& step_done) {
  if (block_steps < 1) throw core::InputError("reference solve: block_steps must be >= 1");
  SolvedSteps out;
  out.first_step = first_step;
  out.num_steps = steps.num_steps;
  out.num_devices = model.DeviceCount();
  out.q_mvar.assign(static_cast<std::size_t>(out.num_steps) * out.num_devices, 0.0);
  out.status.assign(out.num_steps, OpfStatus::kFailed);
  std::optional<OpfSolver> solver;
  grid::Network step = model;
  for (int j = 0; j < out.num_steps; ++j) {
    // A fresh solver, not ResetWarmStart(): a reused Ipopt application
    // re-optimises, which would make a block's result depend on the last.
    if (!solver || (first_step + j) % block_steps == 0) solver.emplace(options);
    grid::ApplyScenarioStep(model, steps, j, step);
    const OpfSummary& s = solver->Solve(step);
    out.status[j] = s.status;
    std::copy(s.q_mvar.begin(), s.q_mvar.end(),
              out.q_mvar.begin() + static_cast<std::ptrdiff_t>(j) * out.num_devices);
    if (step_done) step_done(j + 1);
  }
  return out;
}

void ReferenceSolverOptions::Validate() const {
  if (jobs < 1)
    throw core::InputError("reference solver options: jobs must be >= 1, got " + std::to_string(jobs));
  if (block_steps < 1) {
    throw core::InputError("reference solver options: block_steps must be >= 1, got " +
                           std::to_string(block_steps));
  }
  opf.Validate();
}

std::string ResolveWorkerExecutable(const std::string& configured) {
  const std::string how =
      " (build the vvc_opf_worker target, or set ReferenceCacheOptions::worker_executable to the "
      "program's path)";
  if (!configured.empty()) {
    if (IsExecutableFile(configured)) return configured;
    throw core::IoError("reference actions: the OPF worker " + configured +
                        " (worker_executable) is not an executable file" + how);
  }
  std::vector<std::string> tried;
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::string beside = (self.parent_path() / kWorkerExecutableName).string();
    if (IsExecutableFile(beside)) return beside;
    tried.push_back(beside);
  }
  // The library's own place: <prefix>/lib/libvvc_opf.so and <prefix>/bin
  // (installed), build/lib and build/bin (the build tree).
  Dl_info info{};
  if (::dladdr(reinterpret_cast<const void*>(&ResolveWorkerExecutable), &info) != 0 && info.dli_fname) {
    const std::filesystem::path library = std::filesystem::absolute(info.dli_fname, ec);
    const std::string near = (library.parent_path().parent_path() / "bin" / kWorkerExecutableName).string();
    if (IsExecutableFile(near)) return near;
    tried.push_back(near);
  }
  std::string list;
  for (const std::string& p : tried) list += (list.empty() ? "" : ", ") + p;
  throw core::IoError("reference actions: the OPF worker program " + std::string(kWorkerExecutableName) +
                      " was not found (looked for " + list + ")" + how);
}

SolvedSteps SolveReferenceSteps(const grid::Network& model, const grid::Scenario& scenario,
                                const ReferenceSolverOptions& options) {
  options.Validate();
  const int total = scenario.num_steps;
  const int blocks = (total + options.block_steps - 1) / options.block_steps;
  const int num_workers = std::min(options.jobs, blocks);
  if (options.jobs > 1) {
    // Resolved even when the scenario is a single block, so that a missing
    // worker is found whatever the scenario's length.
    const std::string executable = ResolveWorkerExecutable(options.worker_executable);
    if (num_workers > 1) return SolveInWorkers(model, scenario, options, executable, blocks, num_workers);
  }
  return SolveReferenceBlocks(model, scenario, 0, options.opf, options.block_steps, [&](int done) {
    if (options.progress) options.progress(done, total);
  });
}

}  // namespace vvc::opf
