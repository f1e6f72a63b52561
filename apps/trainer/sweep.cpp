#include "sweep.h"

#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "config.h"
#include "sweep_eta.h"
#include "sweep_index.h"
#include "sweep_mpi.h"
#include "sweep_process.h"
#include "sweep_spec.h"
#include "vvc/core/append_file.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/dir_lock.h"
#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"
#include "vvc/experiment/run_directory.h"

extern char** environ;

namespace vvc::apps {
namespace {

// One line on stderr, written whole by a single write(2): under mpirun the
// ranks' lines are forwarded as they are written, so a line written piece by
// piece (std::cerr is unbuffered) came out cut into by another rank's.
class StderrLine {
 public:
  StderrLine() = default;
  StderrLine(const StderrLine&) = delete;
  StderrLine& operator=(const StderrLine&) = delete;
  template <typename T>
  StderrLine& operator<<(const T& value) {
    text_ << value;
    return *this;
  }
  ~StderrLine() {
    text_ << '\n';
    const std::string line = text_.str();
    for (size_t done = 0; done < line.size();) {
      const ssize_t n = ::write(STDERR_FILENO, line.data() + done, line.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;  // stderr gone: nothing else to tell
      done += static_cast<size_t>(n);
    }
  }

 private:
  std::ostringstream text_;
};

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void OnStopSignal(int signal) { g_stop_signal = signal; }

// Installs the driver's stop handlers for the lifetime of the object. The
// driver runs no compute threads, so a plain handler on any thread is safe
// here (the trainer's, stop_signals.h, must keep signals off its compute
// threads); a second signal does not skip the trials' graceful stop.
class SweepStopSignals {
 public:
  SweepStopSignals() {
    g_stop_signal = 0;
    struct sigaction action {};
    action.sa_handler = OnStopSignal;
    sigemptyset(&action.sa_mask);
    for (int i = 0; i < 3; ++i) sigaction(kSignals[i], &action, &old_[i]);
  }
  ~SweepStopSignals() {
    for (int i = 0; i < 3; ++i) sigaction(kSignals[i], &old_[i], nullptr);
  }

 private:
  static constexpr int kSignals[3] = {SIGINT, SIGTERM, SIGHUP};
  struct sigaction old_[3];
};

std::string FormatDuration(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s / 60) % 60);
  } else if (s >= 60) {
    std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lds", s);
  }
  return buf;
}

std::string Timestamp() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&now));
  return buf;
}

// One line appended to a log of the sweep's own (never through a link).
void AppendToLog(const std::string& path, const std::string& text) {
  core::AppendFile log(path);
  log.Append(text);
  log.Flush();
}

constexpr char kSweepKind[] = "sweep";
constexpr int kMaxCacheJobs = 256;  // algorithm.cache_jobs' range (experiment/options.cpp)
constexpr const char* kSweepDirs[] = {"trials", "logs", "warmup", "refcache"};

// Takes the sweep directory: refuses one that vvc did not make (anything in
// it but a lock file) or that is another kind's, lists index.csv, the
// subdirectories and every log the trials and warm-ups will append to in its
// manifest, creates the subdirectories, and holds its lock. A sweep
// directory of a vvc of before manifests (an index.csv of a sweep) is taken
// with the logs it holds.
core::DirectoryLock TakeSweepDirectory(const fs::path& out, const std::vector<Trial>& trials) {
  const std::string dir = out.string();
  std::optional<core::Manifest> m = core::Manifest::Read(dir);
  if (m && m->kind() != kSweepKind) {
    throw core::InputError(dir + " holds a vvc " + m->kind() + ", not a sweep; choose another --out");
  }
  std::error_code ec;
  if (!m) {
    // Not a sweep of this version: one of before manifests (a sweep's
    // index.csv), or a directory laid out as one (scripts/reproduction_runs.sh
    // seeds trials/ and refcache/ before the first launch), or new. Anything
    // else in it is not vvc's, and refused.
    std::ifstream index(out / "index.csv");
    std::string header;
    const bool has_index = std::getline(index, header) && header.rfind("trial,status,run_dir", 0) == 0;
    std::vector<std::string> foreign;
    for (const std::string& entry : core::ForeignEntries(dir, nullptr)) {
      bool ours = has_index && entry == "index.csv";
      for (const char* d : kSweepDirs) ours = ours || entry == std::string(d) + "/";
      if (!ours) foreign.push_back(entry);
    }
    if (!foreign.empty()) {
      throw core::InputError("the sweep directory " + dir + " holds files that vvc did not write (" +
                             core::NameList(foreign) +
                             "); vvc never deletes or replaces those: give --out a new or empty directory");
    }
    m = core::Manifest(kSweepKind);
    if (has_index) {  // its logs are the sweep's own
      for (fs::directory_iterator it(out / "logs", ec), end; !ec && it != end; it.increment(ec)) {
        if (it->symlink_status().type() == fs::file_type::regular) {
          m->AddFile("logs/" + it->path().filename().string());
        }
      }
    }
  }
  m->AddFile("index.csv");
  for (const char* d : kSweepDirs) {
    core::RequireRealDirectory((out / d).string(), /*may_be_missing=*/true);
    m->AddDir(d);
  }
  for (const Trial& t : trials) {
    for (const std::string& log : {"logs/" + t.name + ".txt", "logs/warmup-" + t.name + ".txt"}) {
      if (!m->HasFile(log) && fs::exists(fs::symlink_status(out / log, ec))) {
        throw core::InputError("cannot use the sweep directory " + dir + ": " + (out / log).string() +
                               " is there, and vvc did not write it");
      }
      m->AddFile(log);
    }
  }
  fs::create_directories(out);
  core::DirectoryLock lock = core::DirectoryLock::Acquire(dir, "sweep directory");
  for (const char* d : kSweepDirs) fs::create_directories(out / d);
  m->Write(dir);
  return lock;
}

std::string ExitDescription(int code) {
  if (code > 128 && code < 128 + 65) return "killed by signal " + std::to_string(code - 128);
  return "exit code " + std::to_string(code);
}

// Days in <run_dir>/days.csv (0 while it cannot be read).
int DaysDone(const fs::path& run_dir) {
  try {
    return static_cast<int>(experiment::ReadRun(run_dir.string()).days.size());
  } catch (const std::exception&) {
    return 0;
  }
}

class SweepRunner {
 public:
  SweepRunner(const SweepArgs& args, Cluster& cluster) : args_(args), cluster_(cluster) {}
  ~SweepRunner() {
    // Only reached with running children after an exception.
    for (auto& r : running_) r.child.Stop(std::chrono::seconds(15));
  }

  int Run();

 private:
  struct Running {
    int trial;
    bool resumed;
    ChildProcess child;
    double steps_at_start = 0;  // a resumed attempt's: the steps its days.csv held when it started
  };

  void CheckArgs() const;
  std::vector<std::string> TrialArgs(const Trial& t, const fs::path& out, bool resume) const;
  std::string CacheDir(const Trial& t) const;
  void PrintPlan() const;
  void WarmUpCaches();
  void Start(int i);
  void Finish(const Running& run, int exit_code, bool interrupted);
  void Update(int i) {
    if (cluster_.rank() == 0) {
      dirty_ = true;
    } else {
      cluster_.SendUpdate(i, states_[i]);
    }
  }
  void WriteIndex();
  void PrintProgress(bool force);
  void EstimateTrialSteps();
  std::string Eta() const;
  std::string Prefix() const {
    return cluster_.size() > 1 ? "[sweep rank " + std::to_string(cluster_.rank()) + "] " : "[sweep] ";
  }

  const SweepArgs& args_;
  Cluster& cluster_;
  SweepSpec spec_;
  std::vector<Trial> trials_;
  std::vector<TrialState> states_;
  std::vector<double> trial_steps_;       // training steps of each trial (0: unknown)
  std::vector<double> trial_free_steps_;  // its random-action steps (cheap: no updates)
  std::vector<std::string> trial_kind_;   // its algorithm: trials of one algorithm run at one speed
  // Trials with equal non-empty groups read the same reference-action caches
  // (CacheGroup); empty for trials that read none.
  std::vector<std::string> trial_cache_group_;
  fs::path out_, trials_dir_, logs_dir_, warmup_dir_, cache_dir_;
  std::string exe_;
  std::vector<std::string> env_;
  std::vector<Running> running_;
  bool dirty_ = false;
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_progress_ = Clock::now();
  std::string last_counts_;
};

void SweepRunner::CheckArgs() const {
  if (args_.jobs < 1 || args_.jobs > 1024) {
    throw core::InputError("--jobs " + std::to_string(args_.jobs) + ": must be in [1, 1024]");
  }
  if (args_.out_dir.empty()) throw core::InputError("--sweep needs --out <sweep directory>");
  if (args_.trainer_exe.empty() || ::access(args_.trainer_exe.c_str(), X_OK) != 0) {
    throw core::InputError("trainer executable '" + args_.trainer_exe + "' cannot be executed");
  }
}

std::string SweepRunner::CacheDir(const Trial& t) const {
  const std::string* user = FindOverride(t.overrides, "algorithm.cache_dir");
  return user && !user->empty() ? *user : cache_dir_.string();
}

std::vector<std::string> SweepRunner::TrialArgs(const Trial& t, const fs::path& out, bool resume) const {
  // A resumed run reads its own config.yaml (the trainer takes no --set with --resume).
  if (resume) return {"--resume", out.string()};
  std::vector<std::string> a = {"--config", spec_.base_config};
  for (const auto& [key, value] : TrialOverrides(t, cache_dir_.string())) {
    a.push_back("--set");
    a.push_back(key + "=" + value);
  }
  a.push_back("--out");
  a.push_back(out.string());
  return a;
}

void SweepRunner::PrintPlan() const {
  std::cout << "sweep " << spec_.source << ": " << trials_.size() << " trials, base " << spec_.base_config
            << ", out " << out_.string() << ", " << args_.jobs << " job(s) per rank, " << cluster_.size()
            << " rank(s)\n";
  std::map<std::string, bool> groups;
  for (size_t i = 0; i < trials_.size(); ++i) {
    const Trial& t = trials_[i];
    const TrialState& s = states_[i];
    const char* what = s.status == TrialStatus::kDone ? "done (skip)" : s.resume ? "resume" : "start";
    std::cout << "  [" << i << "] " << t.name << ": " << what << " on rank " << s.rank << "\n";
    if (s.status == TrialStatus::kDone) continue;
    ProcessSpec p{exe_, TrialArgs(t, trials_dir_ / t.name, s.resume), {}, ""};
    std::cout << "      " << CommandLine(p) << "\n";
    if (!trial_cache_group_[i].empty()) groups.emplace(trial_cache_group_[i], false);
  }
  for (const auto& [group, unused] : groups) {
    std::cout << "  cache warm-up (one-step run before the trials): " << group << "\n";
  }
}

void SweepRunner::WarmUpCaches() {
  // One warm-up per cache group with a trial still to run, in trial order.
  std::map<std::string, bool> seen;
  for (size_t i = 0; i < trials_.size() && !g_stop_signal; ++i) {
    const Trial& t = trials_[i];
    if (trial_cache_group_[i].empty() || states_[i].status == TrialStatus::kDone) continue;
    if (!seen.emplace(trial_cache_group_[i], true).second) continue;
    const fs::path dir = warmup_dir_ / t.name;
    try {
      experiment::ClearRunDirectory(dir.string());
    } catch (const std::exception& e) {
      StderrLine() << Prefix() << "warning: no cache warm-up (" << e.what()
                   << "); the trials will build what they need";
      continue;
    }
    ProcessSpec p{exe_, TrialArgs(t, dir, false), env_, (logs_dir_ / ("warmup-" + t.name + ".txt")).string()};
    for (const char* extra : {"run.max_steps=1", "run.export_policy=false"}) {
      p.args.insert(p.args.end() - 2, {"--set", extra});
    }
    // As many OPF worker processes as the sweep has slots, within the cache's limit.
    p.args.insert(p.args.end() - 2,
                  {"--set", "algorithm.cache_jobs=" + std::to_string(std::min(args_.jobs, kMaxCacheJobs))});
    const std::string cache = CacheDir(t);
    StderrLine() << Prefix() << "building the reference-action cache in " << cache << " (one-step run like "
                 << t.name << ", log " << p.log_path << ")";
    AppendToLog(p.log_path, "=== " + Timestamp() + " sweep warm-up\n" + CommandLine(p) + "\n");
    const auto t0 = Clock::now();
    const int code = RunToCompletion(p, &g_stop_signal);
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    int cache_files = 0;
    std::error_code ec;
    for (fs::directory_iterator it(cache, ec), end; !ec && it != end; it.increment(ec)) {
      cache_files += it->path().extension() == ".refcache";
    }
    if (code != 0) {
      StderrLine() << Prefix() << "warning: the cache warm-up ended with " << ExitDescription(code)
                   << "; the trials will build what they need (see " << p.log_path << ")";
    } else if (cache_files == 0) {
      StderrLine() << Prefix() << "warning: the warm-up left no *.refcache file in " << cache
                   << "; each trial will build its own";
    } else {
      StderrLine() << Prefix() << "cache ready in " << FormatDuration(wall) << " (" << cache_files
                   << " file(s))";
    }
  }
}

void SweepRunner::Start(int i) {
  const Trial& t = trials_[i];
  TrialState& s = states_[i];
  const fs::path dir = trials_dir_ / t.name;
  // A stale start without checkpoint is cleared (its own files only: a
  // trainer then refuses what is left), unless a process holds the directory
  // (the trial's trainer then refuses it, and the trial fails).
  ProcessSpec p{exe_, TrialArgs(t, dir, s.resume), env_, (logs_dir_ / (t.name + ".txt")).string()};
  try {
    if (!s.resume && !core::DirectoryLock::Holder(dir.string())) experiment::ClearRunDirectory(dir.string());
    AppendToLog(p.log_path, "=== " + Timestamp() + " sweep: " + (s.resume ? "resume" : "start") + " (rank " +
                                std::to_string(cluster_.rank()) + ")\n" + CommandLine(p) + "\n");
    const double steps_at_start = s.resume ? 96.0 * DaysDone(dir) : 0.0;
    running_.push_back({i, s.resume, ChildProcess::Launch(p), steps_at_start});
  } catch (const std::exception& e) {
    s.status = TrialStatus::kFailed;
    s.attempts += 1;
    s.message = e.what();
    StderrLine() << Prefix() << "FAILED " << t.name << ": " << s.message;
    Update(i);
    return;
  }
  s.status = TrialStatus::kRunning;
  s.attempts += 1;
  s.exit_code = -1;
  s.wall_seconds = -1;
  s.message = s.resume ? "resumed from checkpoint" : "";
  StderrLine() << Prefix() << (s.resume ? "resume " : "start ") << t.name << " (pid "
               << running_.back().child.pid() << ", log " << p.log_path << ")";
  Update(i);
}

void SweepRunner::Finish(const Running& run, int exit_code, bool interrupted) {
  const int i = run.trial;
  const double wall_seconds = run.child.ElapsedSeconds();
  const Trial& t = trials_[i];
  TrialState& s = states_[i];
  const fs::path dir = trials_dir_ / t.name;
  const experiment::RunRecord record = experiment::ReadRun(dir.string(), /*with_days=*/false);
  const std::string& status_line = record.status;
  s.exit_code = exit_code;
  s.wall_seconds = wall_seconds;
  s.resume = record.has_checkpoint && record.state != experiment::RunState::kDone;
  const std::string log = (logs_dir_ / (t.name + ".txt")).string();
  if (interrupted || status_line == "interrupted") {
    // Stopped by the sweep, or by a signal sent to the trial itself. A clean
    // stop wrote its checkpoint (status `interrupted`); a trial killed before
    // it (SIGKILL, a batch system's kill after its grace period) left status
    // `running`: the next sweep still takes it up, from its last checkpoint
    // or from step 0, and index.csv says which.
    s.status = TrialStatus::kInterrupted;
    if (status_line == "interrupted") {
      s.message = interrupted
                      ? "stopped by the sweep; resumes from its checkpoint"
                      : "interrupted (" + ExitDescription(exit_code) + "); resumes from its checkpoint";
    } else {
      s.message = std::string(interrupted ? "stopped by the sweep, but " : "") + "ended (" +
                  ExitDescription(exit_code) + ") before writing its stop checkpoint; " +
                  (record.has_checkpoint ? "resumes from its last checkpoint" : "starts again from step 0");
    }
    StderrLine() << Prefix() << "stopped " << t.name
                 << (status_line == "interrupted" ? "" : " (" + s.message + ")");
  } else if (exit_code == 0 && status_line == "done") {
    s.status = TrialStatus::kDone;
    s.message = run.resumed ? "resumed from checkpoint" : "";
    StderrLine() << Prefix() << "done " << t.name << " in " << FormatDuration(wall_seconds);
  } else {
    s.status = TrialStatus::kFailed;
    if (status_line.rfind("failed", 0) == 0) {
      s.message = status_line + " (" + ExitDescription(exit_code) + ")";
    } else if (exit_code == 0) {
      s.message = "exit code 0 but status.txt says '" + status_line + "'";
    } else {
      s.message = ExitDescription(exit_code);
    }
    StderrLine() << Prefix() << "FAILED " << t.name << ": " << s.message << " (log " << log << ")";
  }
  Update(i);
}

void SweepRunner::WriteIndex() {
  core::WriteFileAtomically((out_ / "index.csv").string(), FormatIndex(spec_, trials_, states_));
  dirty_ = false;
}

void SweepRunner::EstimateTrialSteps() {
  trial_steps_.assign(trials_.size(), 0.0);
  trial_free_steps_.assign(trials_.size(), 0.0);
  trial_kind_.assign(trials_.size(), spec_.base_algorithm);
  trial_cache_group_.assign(trials_.size(), "");
  for (size_t i = 0; i < trials_.size(); ++i) {
    if (const std::string* name = FindOverride(trials_[i].overrides, "algorithm.name"))
      trial_kind_[i] = *name;
    try {
      const TrainerConfig config = TrialConfig(spec_, trials_[i], cache_dir_.string());
      trial_steps_[i] = static_cast<double>(config.experiment.TotalSteps());
      if (agents::UsesLearner(config.experiment.training.method))
        trial_free_steps_[i] = static_cast<double>(config.experiment.training.initial_random_steps);
      trial_cache_group_[i] = CacheGroup(config);
    } catch (const std::exception&) {
      // The trial itself will report its configuration error; no estimate.
    }
  }
}

// Progress of every trial not failed, from index states and days.csv.
std::string SweepRunner::Eta() const {
  std::vector<TrialProgress> progress;
  for (size_t i = 0; i < trials_.size(); ++i) {
    const TrialState& s = states_[i];
    TrialProgress p{trial_kind_[i], trial_steps_[i], 0, -1, trial_free_steps_[i]};
    if (s.status == TrialStatus::kFailed) continue;
    if (s.status == TrialStatus::kDone) {
      p.steps_done = p.steps;
      // A trial resumed in this session ran only part of its steps in wall_seconds.
      if (s.message != "resumed from checkpoint") p.seconds = s.wall_seconds;
    } else if (s.status == TrialStatus::kRunning) {
      p.steps_done = std::min(p.steps, 96.0 * DaysDone(trials_dir_ / trials_[i].name));
      for (const Running& r : running_) {
        if (r.trial != static_cast<int>(i)) continue;
        p.seconds = r.child.ElapsedSeconds();
        p.steps_before = r.steps_at_start;  // a resumed attempt is timed from its checkpoint on
      }
    }
    progress.push_back(p);
  }
  const double left = EstimateSecondsLeft(progress, static_cast<double>(args_.jobs) * cluster_.size());
  return left < 0 ? "ETA after a trial's first day" : "ETA " + FormatDuration(left);
}

void SweepRunner::PrintProgress(bool force) {
  int count[5] = {0, 0, 0, 0, 0};
  for (const auto& s : states_) count[static_cast<int>(s.status)] += 1;
  const int pending = count[0], running = count[1], done = count[2], failed = count[3], stopped = count[4];
  char counts[160];
  std::snprintf(counts, sizeof counts, "%d/%zu done, %d running, %d failed, %d pending", done, trials_.size(),
                running, failed, pending + stopped);
  const auto now = Clock::now();
  if (!force && counts == last_counts_ && now - last_progress_ < std::chrono::seconds(60)) return;
  last_counts_ = counts;
  last_progress_ = now;
  const std::string eta = pending + running == 0 ? "" : Eta();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  StderrLine() << "[sweep] " << counts << " | " << FormatDuration(elapsed) << " elapsed"
               << (eta.empty() ? "" : " | ") << eta;
}

int SweepRunner::Run() {
  CheckArgs();
  spec_ = LoadSweepSpec(args_.spec_path);
  trials_ = ExpandTrials(spec_);
  out_ = fs::absolute(args_.out_dir).lexically_normal();
  trials_dir_ = out_ / "trials";
  logs_dir_ = out_ / "logs";
  warmup_dir_ = out_ / "warmup";
  cache_dir_ = out_ / "refcache";
  char resolved[4096];
  const ssize_t n = ::readlink(args_.trainer_exe.c_str(), resolved, sizeof resolved - 1);
  exe_ = n > 0 && args_.trainer_exe.rfind("/proc/", 0) == 0 ? std::string(resolved, static_cast<size_t>(n))
                                                            : fs::absolute(args_.trainer_exe).string();
  env_ = TrialEnvironment(environ, /*threads=*/1);

  states_.resize(trials_.size());
  EstimateTrialSteps();
  for (size_t i = 0; i < trials_.size(); ++i) {
    TrialState& s = states_[i];
    s.rank = static_cast<int>(i % static_cast<size_t>(cluster_.size()));
    const std::string dir = (trials_dir_ / trials_[i].name).string();
    const experiment::RunRecord record = experiment::ReadRun(dir, /*with_days=*/false);
    if (record.state == experiment::RunState::kDone) {
      s.status = TrialStatus::kDone;
      s.message = "found done";
      s.wall_seconds = record.summary.Number("wall_seconds").value_or(-1.0);
    } else if (record.has_checkpoint) {
      s.resume = true;
      if (record.state == experiment::RunState::kInterrupted) {
        s.status = TrialStatus::kInterrupted;
        s.message =
            record.status == "interrupted"
                ? "interrupted; resumes from its checkpoint"
                : "interrupted (status said running, no process held it); resumes from its checkpoint";
      }
    }
  }
  if (args_.dry_run) {
    if (cluster_.rank() == 0) PrintPlan();
    return 0;
  }

  // A launcher that binds this rank to fewer cores than --jobs (mpirun binds
  // ranks to cores by default) would squeeze every trial onto them.
  cpu_set_t cpus;
  if (sched_getaffinity(0, sizeof cpus, &cpus) == 0 && CPU_COUNT(&cpus) < args_.jobs) {
    StderrLine() << Prefix() << "warning: this process may run on " << CPU_COUNT(&cpus)
                 << " core(s) only, fewer than --jobs " << args_.jobs
                 << " (under mpirun add --bind-to none, see docs/SWEEPS.md)";
  }
  SweepStopSignals signals;
  // One sweep at a time in a directory (rank 0 holds it for all ranks);
  // each trial's trainer holds its own trial directory.
  // The other ranks touch it only after the barrier, once rank 0 made it.
  std::optional<core::DirectoryLock> lock;
  if (cluster_.rank() == 0) {
    lock = TakeSweepDirectory(out_, trials_);
    WriteIndex();
    StderrLine() << "[sweep] " << trials_.size() << " trials in " << out_.string() << ", " << args_.jobs
                 << " at a time"
                 << (cluster_.size() > 1 ? " on each of " + std::to_string(cluster_.size()) + " ranks" : "");
    PrintProgress(/*force=*/true);
    WarmUpCaches();
  }
  cluster_.Barrier();

  std::deque<int> queue;
  for (size_t i = 0; i < trials_.size(); ++i) {
    if (states_[i].rank == cluster_.rank() && states_[i].status != TrialStatus::kDone) {
      queue.push_back(static_cast<int>(i));
    }
  }
  int finished_ranks = 0;
  bool sent_finished = false;
  while (true) {
    if (g_stop_signal) {
      for (auto& r : running_) r.child.Signal(SIGTERM);
      for (auto& r : running_) {
        const int code = r.child.Stop(std::chrono::seconds(15));
        Finish(r, code, /*interrupted=*/true);
      }
      running_.clear();
      queue.clear();
    }
    while (!g_stop_signal && running_.size() < static_cast<size_t>(args_.jobs) && !queue.empty()) {
      Start(queue.front());
      queue.pop_front();
    }
    for (size_t k = 0; k < running_.size();) {
      int code = -1;
      if (running_[k].child.Poll(&code)) {
        Finish(running_[k], code, /*interrupted=*/false);
        running_.erase(running_.begin() + static_cast<std::ptrdiff_t>(k));
      } else {
        ++k;
      }
    }
    int trial = -1;
    TrialState state;
    while (cluster_.PollMessage(&trial, &state)) {
      if (trial < 0) {
        finished_ranks += 1;
      } else if (trial < static_cast<int>(states_.size())) {
        states_[trial] = state;
        dirty_ = true;
      }
    }
    const bool local_done = queue.empty() && running_.empty();
    if (cluster_.rank() == 0) {
      if (dirty_) WriteIndex();
      PrintProgress(/*force=*/false);
    } else if (local_done && !sent_finished) {
      cluster_.SendFinished();
      sent_finished = true;
    }
    if (local_done && (cluster_.rank() != 0 || finished_ranks == cluster_.size() - 1)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }

  bool any_failed = false;
  for (size_t i = 0; i < states_.size(); ++i) {
    const bool mine = cluster_.rank() == 0 || states_[i].rank == cluster_.rank();
    any_failed = any_failed || (mine && states_[i].status == TrialStatus::kFailed);
  }
  if (cluster_.rank() == 0) {
    WriteIndex();
    PrintProgress(/*force=*/false);
    StderrLine() << "[sweep] index: " << (out_ / "index.csv").string();
  }
  if (g_stop_signal) return 128 + g_stop_signal;
  return any_failed ? 1 : 0;
}

}  // namespace

int RunSweep(const SweepArgs& args) {
  std::unique_ptr<Cluster> cluster;
  int code = 0;
  try {
    cluster = std::make_unique<Cluster>();
    SweepRunner runner(args, *cluster);
    return runner.Run();
  } catch (const core::InputError& e) {
    StderrLine() << "sweep: error: " << e.what();
    code = 2;
  } catch (const std::exception& e) {
    StderrLine() << "sweep: " << e.what();
    code = 1;
  }
  // Other ranks may wait for this one: end the whole job.
  if (cluster && cluster->size() > 1) cluster->Abort(code);
  return code;
}

}  // namespace vvc::apps
