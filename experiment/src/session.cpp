#include "vvc/experiment/session.h"

#include <sys/stat.h>
#include <sys/time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>

#include "vvc/agents/learner.h"
#include "vvc/core/append_file.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/blas_threads.h"
#include "vvc/core/error.h"

namespace vvc::experiment {
namespace {

namespace fs = std::filesystem;
using core::InputError;
using Clock = std::chrono::steady_clock;

// checkpoint.bin: a core record of kCheckpointMagic, the run directory's
// counters (CSV rows, wall time) and the training library's state.
constexpr char kCheckpointMagic[] = "VVCCKPT3";
// Older checkpoints, refused with a message: 1 before the training library,
// 2 before the baselines (both 2026-12).
constexpr const char* kOldCheckpointMagics[] = {"VVCCKPT1", "VVCCKPT2"};

bool IsRegularFile(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// A number as summary.yaml has always written its plain fields.
std::string Plain(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// log.txt: "2026-12-17 09:00:00.123 info <message>" lines, each written out
// at once (core::AppendFile: never through a link).
class RunLog {
 public:
  explicit RunLog(const std::string& path) : file_(path) {}
  void Info(const std::string& m) { Line("info", m); }
  void Warn(const std::string& m) { Line("warning", m); }
  void Error(const std::string& m) { Line("error", m); }

 private:
  void Line(const char* level, const std::string& message) {
    timeval now{};
    ::gettimeofday(&now, nullptr);
    std::tm local{};
    ::localtime_r(&now.tv_sec, &local);
    char stamp[40];
    std::strftime(stamp, sizeof stamp, "%Y-%m-%d %H:%M:%S", &local);
    char millis[8];
    std::snprintf(millis, sizeof millis, ".%03d", static_cast<int>(now.tv_usec / 1000));
    file_.Append(std::string(stamp) + millis + " " + level + " " + message + "\n");
    file_.Flush();
  }
  core::AppendFile file_;
};

// Keeps the header and the first `rows` data rows of a CSV file (atomically):
// rows written after the checkpoint are dropped. A file holding fewer rows than
// the checkpoint counted has lost data, which is an error.
void TruncateCsv(const std::string& path, std::int64_t rows, const std::string& header) {
  std::string kept = header;
  std::istringstream in(core::ReadFile(path));
  std::string line;
  std::getline(in, line);  // header
  std::int64_t found = 0;
  while (found < rows && std::getline(in, line) && !in.eof()) {  // a last line without '\n' is partial
    kept += line + "\n";
    ++found;
  }
  if (found < rows) {
    throw InputError(path + ": holds " + std::to_string(found) +
                     " complete rows but the checkpoint counted " + std::to_string(rows));
  }
  core::WriteFileAtomically(path, kept);
}

// Build progress and log lines: into log.txt, and on to the hooks.
class LoggingObserver : public BuildObserver {
 public:
  LoggingObserver(RunLog& log, BuildObserver* next) : log_(log), next_(next) {}
  void OnCacheProgress(const std::string& label, int done, int total) override {
    if (next_) next_->OnCacheProgress(label, done, total);
  }
  void OnCacheDone(const std::string& label) override {
    if (next_) next_->OnCacheDone(label);
  }
  void OnLog(const std::string& line) override {
    log_.Info(line);
    if (next_) next_->OnLog(line);
  }
  void OnWarning(const std::string& line) override {
    log_.Warn(line);
    if (next_) next_->OnWarning(line);
  }

 private:
  RunLog& log_;
  BuildObserver* next_;
};

class Session : private agents::TrainingObserver {
 public:
  explicit Session(const SessionRequest& request)
      : r_(request), hooks_(request.hooks ? request.hooks : &no_hooks_) {}
  ExperimentSummary Execute();

 private:
  ExperimentSummary Train();
  void WriteCheckpoint();
  void LoadCheckpoint();
  void WriteSummary(const ExperimentSummary& s, const std::string& status);
  void OnRound(const agents::TrainingRound& round) override;
  void OnDay(const agents::TrainingDay& day) override;
  std::string Path(const std::string& name) const { return r_.dir + "/" + name; }
  double WallSeconds() const {
    return wall_before_ + std::chrono::duration<double>(Clock::now() - started_).count();
  }
  // On the way out after a failure (the disk may be full): never replaces the
  // error being reported.
  void TrySetStatus(const std::string& status) noexcept {
    try {
      dir_->SetStatus(status);
    } catch (const std::exception& e) {
      if (log_) log_->Error(std::string("could not record the status: ") + e.what());
    }
  }

  const SessionRequest& r_;
  SessionHooks no_hooks_;
  SessionHooks* hooks_;
  bool resume_ = false;
  std::optional<RunDirectory> dir_;  // held from before the first write to the end
  std::unique_ptr<RunLog> log_;
  std::unique_ptr<Experiment> experiment_;
  std::int64_t metrics_rows_ = 0;  // rows in metrics.csv
  double wall_before_ = 0.0;       // of previous sessions (resume)
  std::int64_t last_checkpoint_day_ = 0;
  core::AppendFile metrics_;
  core::AppendFile days_csv_;
  Clock::time_point started_;
};

ExperimentSummary Session::Execute() {
  resume_ = r_.mode == RunDirectory::Mode::kResume;
  // Everything that can reject the user's input, before anything is written.
  r_.experiment.Validate();
  {
    const grid::Network network = BuildNetwork(r_.experiment);
    BuildScenario(r_.experiment, network);
  }
  if (resume_ && !IsRegularFile(Path("checkpoint.bin"))) {
    throw InputError(r_.dir + ": no checkpoint.bin to resume from");
  }
  dir_.emplace(RunDirectory::Take(r_.dir, kRunKind, r_.mode, "run directory"));
  // We hold the lock, so a "running" left there was a process that died.
  const bool stale = resume_ && ReadStatusLine(r_.dir) == "running";
  started_ = Clock::now();
  log_ = std::make_unique<RunLog>(Path("log.txt"));
  log_->Info(std::string(resume_ ? "resuming " : "starting ") + r_.dir + " (config " + r_.config_source +
             ")");
  if (stale) {
    hooks_->OnNote("note: " + r_.dir +
                   " was interrupted (status.txt said 'running', no process held it); resuming");
    log_->Warn(
        "status.txt said 'running' but no process held the directory: the previous run was interrupted "
        "(killed or crashed); continuing from its last checkpoint");
  }
  if (!resume_) {
    dir_->Write("config.yaml", r_.config_text);
    dir_->Write("metrics.csv", MetricsCsvHeader());
    dir_->Write("days.csv", DaysCsvHeader());
  }
  dir_->SetStatus("running");
  try {
    return Train();
  } catch (const InputError&) {
    TrySetStatus("failed: bad input (see log.txt)");
    throw;
  } catch (const std::exception& e) {
    log_->Error(e.what());
    TrySetStatus(std::string("failed: ") + e.what());
    throw;
  }
}

ExperimentSummary Session::Train() {
  const agents::TrainingOptions& t = r_.experiment.training;
  if (t.test_nan_at_update > 0) {
    log_->Warn("a testing hook is set: update " + std::to_string(t.test_nan_at_update) +
               " gets NaN rewards and the run will fail");
  }
  LoggingObserver build(*log_, hooks_);
  experiment_ = std::make_unique<Experiment>(r_.experiment, &build);
  if (const agents::Learner* learner = experiment_->training().learner()) {
    const grid::Environment& env = experiment_->training().environment();
    log_->Info(std::string("learner ") + learner->name() + ": state " + std::to_string(env.StateDim()) +
               ", action " + std::to_string(env.ActionDim()) + ", hidden " +
               std::to_string(t.sac.actor_hidden.size()) + "x" + std::to_string(t.sac.actor_hidden.front()) +
               ", GEMM " + learner->gemm() + ", BLAS " + core::BlasDescription());
    log_->Info(agents::GemmCheckMessage());
  }
  if (resume_) {
    LoadCheckpoint();
    log_->Info("resumed at step " + std::to_string(experiment_->counters().steps) + " (day " +
               std::to_string(experiment_->days().size()) + ")");
  }
  hooks_->OnStart(*dir_, resume_, static_cast<std::int64_t>(experiment_->days().size()),
                  experiment_->counters().updates);
  metrics_ = core::AppendFile(Path("metrics.csv"));
  days_csv_ = core::AppendFile(Path("days.csv"));

  ExperimentSummary s = experiment_->Run(this, r_.stop);
  s.seconds = WallSeconds();
  metrics_.Flush();
  days_csv_.Flush();
  hooks_->OnFlush();
  const std::string table = ResultTable(std::string("this run (") + agents::ToString(t.method) + ")", s.final,
                                        "the final " + std::to_string(s.final.days) + " days");
  switch (s.status) {
    case ExperimentStatus::kFailed: {
      const std::string failure = s.message + (s.update_failed ? "; the last good checkpoint is kept" : "");
      log_->Error(failure);
      WriteSummary(s, "failed");
      dir_->SetStatus("failed: " + failure);
      s.message = failure;
      hooks_->OnEnd(s, "");
      return s;
    }
    case ExperimentStatus::kStopped:
      // Mid-day is fine: the checkpoint holds the day in progress.
      WriteCheckpoint();
      WriteSummary(s, "interrupted");
      dir_->SetStatus("interrupted");
      log_->Warn("interrupted at step " + std::to_string(s.counters.steps) + " (day " +
                 std::to_string(s.days.size()) + "): checkpoint written; continue with --resume " + r_.dir);
      hooks_->OnEnd(s, "");
      return s;
    case ExperimentStatus::kDone:
      break;
  }
  WriteCheckpoint();
  if (experiment_->training().learner() && r_.session.export_policy) {
    experiment_->ExportPolicy(dir_->Claim("policy.pt"));
    log_->Info("exported " + Path("policy.pt"));
  }
  WriteSummary(s, "done");
  dir_->SetStatus("done");
  char done[160];
  std::snprintf(done, sizeof done, "done: %lld steps, %lld updates, %.1f s",
                static_cast<long long>(s.counters.steps), static_cast<long long>(s.counters.updates),
                s.seconds);
  log_->Info(done);
  log_->Info(table);
  hooks_->OnEnd(s, table);
  return s;
}

void Session::OnRound(const agents::TrainingRound& round) {
  metrics_.Append(MetricsCsvRows(round, metrics_rows_));
  metrics_rows_ += static_cast<std::int64_t>(round.steps.size());
  hooks_->OnRound(round, experiment_->counters(), experiment_->days());
  if (!round.failure.empty()) return;  // the run ends; its last good checkpoint stays
  const std::int64_t day_count = static_cast<std::int64_t>(experiment_->days().size());
  const int every = r_.session.checkpoint_every_days;
  if (every > 0 && day_count - last_checkpoint_day_ >= every) {
    WriteCheckpoint();
    last_checkpoint_day_ = day_count;
  }
}

void Session::OnDay(const agents::TrainingDay& d) {
  days_csv_.Append(DaysCsvRow(d));
  days_csv_.Flush();
  metrics_.Flush();
  hooks_->OnDay(d);
  char line[200];
  std::snprintf(line, sizeof line,
                "day %d: train reward %.4f, test reward %.4f, loss %.4f MW-step, violation rate %.3f/%.3f",
                d.day, d.train_reward, d.test_reward, d.loss_mw, d.violation_rate, d.test_violation_rate);
  log_->Info(line);
}

void Session::WriteCheckpoint() {
  core::RecordWriter w;
  w.Bytes(kCheckpointMagic);
  w.I64(metrics_rows_);
  w.F64(WallSeconds());
  w.I64(static_cast<std::int64_t>(experiment_->days().size()));
  const std::size_t state_at = w.BeginBytes();  // w.Bytes(SaveState()), without the copies
  experiment_->SaveState(w);
  w.EndBytes(state_at);
  // The CSVs are on disk first: the checkpoint never counts rows that are not.
  metrics_.Sync();
  days_csv_.Sync();
  hooks_->OnFlush();
  core::WriteFileAtomically(Path("checkpoint.bin"), w.bytes());
}

void Session::LoadCheckpoint() {
  const std::string path = Path("checkpoint.bin");
  const std::string bytes = core::ReadFile(path);
  core::RecordReader r(bytes, path);
  const std::string magic = r.Bytes();
  for (const char* old : kOldCheckpointMagics) {
    if (magic == old) {
      throw InputError(path + ": a checkpoint of an older vvc version (" + magic +
                       "), which this one cannot continue; start the run again with --overwrite");
    }
  }
  if (magic != kCheckpointMagic) throw InputError(path + ": not a vvc checkpoint");
  metrics_rows_ = r.I64();
  wall_before_ = r.F64();
  const std::int64_t day_rows = r.I64();
  const std::string_view state = r.BytesView();
  r.ExpectEnd();

  // Cut the CSVs back to what the checkpoint counted, and reload the days.
  TruncateCsv(Path("metrics.csv"), metrics_rows_, MetricsCsvHeader());
  TruncateCsv(Path("days.csv"), day_rows, DaysCsvHeader());
  std::vector<Day> days = ParseDaysCsv(core::ReadFile(Path("days.csv")), Path("days.csv"));
  if (static_cast<std::int64_t>(days.size()) != day_rows) {
    throw InputError(Path("days.csv") + ": holds fewer days than the checkpoint counted");
  }
  experiment_->LoadState(state, std::move(days), wall_before_);
  last_checkpoint_day_ = day_rows;
}

void Session::WriteSummary(const ExperimentSummary& s, const std::string& status) {
  dir_->Write("summary.yaml", SummaryOf(r_.experiment, s, status).Text());
}

}  // namespace

ExperimentSummary RunSession(const SessionRequest& request) {
  Session session(request);
  return session.Execute();
}

SummaryFile SummaryOf(const ExperimentOptions& o, const ExperimentSummary& s, const std::string& status) {
  SummaryFile f;
  f.Add("status", status);
  f.Add("algorithm", agents::ToString(o.training.method));
  f.Add("feeder", o.FeederLabel());
  f.Add("lambda", Plain(o.training.lambda));
  f.AddInteger("seed", static_cast<std::int64_t>(o.seed));
  f.AddInteger("steps", s.counters.steps);
  f.AddInteger("days", static_cast<std::int64_t>(s.days.size()));
  f.AddInteger("updates", s.counters.updates);
  f.AddInteger("pf_failures", s.counters.pf_failures);
  f.AddInteger("ref_fallbacks", s.counters.ref_fallbacks);
  f.Add("wall_seconds", Plain(s.seconds));
  f.AddInteger("final_days", s.final.days);
  for (const auto& [key, value] : ResultKeys(s.final)) f.AddNumber(key, value);
  return f;
}

EvaluationSummary EvaluateIntoDirectory(const EvaluationRequest& request) {
  std::error_code same_ec;
  if (fs::equivalent(request.run_dir, request.out_dir, same_ec)) {
    throw InputError("--evaluate " + request.run_dir + " --out " + request.out_dir +
                     ": the evaluation would replace the run's own files; give it a directory of its own");
  }
  const std::string policy_path = request.run_dir + "/policy.pt";
  const ExperimentOptions& o = request.experiment;
  o.Validate();
  if (!agents::UsesLearner(o.training.method)) {
    throw InputError(request.run_dir + " is a " + agents::ToString(o.training.method) +
                     " run: it has no policy to evaluate (its results are the baseline columns)");
  }
  if (!IsRegularFile(policy_path)) {
    throw InputError(policy_path + ": no policy in the run (it has not finished, or ran with " +
                     "run.export_policy: false)");
  }
  {  // Every input error before the directory is taken.
    const grid::Network network = BuildNetwork(o);
    const grid::Scenario scenario = BuildScenario(o, network);
    if (grid::SplitDays(scenario, o.scenario.train_days).test.num_days < 1) {
      throw InputError(request.config_source +
                       ": scenario.test_days is 0: no days to evaluate on (--set scenario.test_days=N)");
    }
  }
  RunDirectory dir = RunDirectory::Take(
      request.out_dir, kEvaluationKind,
      request.overwrite ? RunDirectory::Mode::kOverwrite : RunDirectory::Mode::kNew, "evaluation directory");
  RunLog log(dir.Claim("log.txt"));
  log.Info("evaluation of " + request.run_dir + " (config " + request.config_source + ")");
  LoggingObserver build(log, request.observer);
  const EvaluationSummary e = Evaluate(o, policy_path, &build);

  dir.Write("config.yaml", request.config_text);
  std::string csv = DaysCsvHeader();
  for (const Day& d : e.records) csv += DaysCsvRow(d);
  dir.Write("days.csv", csv);
  SummaryFile f;
  f.Add("status", "done");
  f.Add("evaluation_of", request.run_dir);
  f.Add("policy", policy_path);
  f.Add("algorithm", agents::ToString(o.training.method));
  f.Add("feeder", o.FeederLabel());
  f.Add("lambda", Plain(o.training.lambda));
  f.AddInteger("seed", static_cast<std::int64_t>(o.seed));
  f.AddInteger("scenario_seed", static_cast<std::int64_t>(o.scenario.options.seed));
  f.AddInteger("first_day", e.days.first_day);
  f.AddInteger("days", static_cast<std::int64_t>(e.records.size()));
  f.Add("wall_seconds", Plain(e.seconds));
  f.AddInteger("final_days", static_cast<std::int64_t>(e.records.size()));
  for (const auto& [key, value] : ResultKeys(e.means)) f.AddNumber(key, value);
  dir.Write("summary.yaml", f.Text());
  log.Info(ResultTable(std::string("policy (") + agents::ToString(o.training.method) + ")", e.means,
                       std::to_string(e.records.size()) + " test days (scenario days " +
                           std::to_string(e.days.first_day) + " to " +
                           std::to_string(e.days.first_day + e.days.num_days - 1) + ")"));
  return e;
}

}  // namespace vvc::experiment
