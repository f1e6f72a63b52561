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

// checkpoint.bin: a core record of kCheckpointMagic, the identity of the run
// that wrote it (the FNV-1a 64 of its config.yaml as written at its start,
// its method and seed), the run directory's counters (CSV rows, wall time,
// day rows), the training library's state, and the FNV-1a 64 of everything
// before it.
constexpr char kCheckpointMagic[] = "VVCCKPT4";
// Without identity or checksum (2026-12-15 to 17): resumed as they are.
constexpr char kUncheckedCheckpointMagic[] = "VVCCKPT3";
// Older checkpoints, refused with a message: 1 before the training library,
// 2 before the baselines (both 2026-12).
constexpr const char* kOldCheckpointMagics[] = {"VVCCKPT1", "VVCCKPT2"};

std::string Hex(std::uint64_t v) {
  char text[24];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(v));
  return text;
}

// `config` (config.yaml's text) with the provenance as comments after its
// first line (which says what it is, run_directory.h's recognition).
std::string WithProvenance(const std::string& config, const core::Provenance& p) {
  const size_t first = config.find('\n');
  std::string out = first == std::string::npos ? config + "\n" : config.substr(0, first + 1);
  out += "# Made by:";
  for (size_t i = 0; i < p.size(); ++i) out += (i ? "; " : " ") + p[i].first + "=" + p[i].second;
  out += "\n";
  if (first != std::string::npos) out += config.substr(first + 1);
  return out;
}

// A status.txt line: the first line of `text`, at most 300 bytes.
std::string OneLine(const std::string& text) {
  std::string line = text.substr(0, text.find('\n'));
  if (line.size() > 300) line = line.substr(0, 297) + "...";
  return line;
}

// What checkpoint.bin says before its training state is loaded; the whole
// file checked (magic, checksum). InputError naming the file otherwise.
struct CheckpointHeader {
  bool checked = false;  // VVCCKPT4: identity and checksum present
  std::uint64_t config_hash = 0;
  std::string method;
  std::uint64_t seed = 0;
  std::int64_t metrics_rows = 0;
  double wall_seconds = 0;
  std::int64_t day_rows = 0;
  std::string state;  // the training library's state
};

CheckpointHeader ReadCheckpoint(const std::string& path) {
  const std::string bytes = core::ReadInputFile(path, core::kMaxStateBytes, "checkpoint");
  core::RecordReader r(bytes, path);
  const std::string magic = r.Bytes();
  for (const char* old : kOldCheckpointMagics) {
    if (magic == old) {
      throw InputError(path + ": a checkpoint of an older vvc version (" + magic +
                       "), which this one cannot continue; start the run again with --overwrite");
    }
  }
  CheckpointHeader h;
  if (magic == kCheckpointMagic) {
    h.checked = true;
    if (bytes.size() < 8 ||
        core::Fnv1a64(std::string_view(bytes).substr(0, bytes.size() - 8)) !=
            core::RecordReader(std::string_view(bytes).substr(bytes.size() - 8), path).U64()) {
      throw InputError(
          path +
          ": corrupt (its checksum does not match its contents); it cannot be resumed: restore a "
          "copy of the run directory, or start the run again with --overwrite");
    }
    h.config_hash = r.U64();
    h.method = r.Bytes();
    h.seed = r.U64();
  } else if (magic != kUncheckedCheckpointMagic) {
    throw InputError(path + ": not a vvc checkpoint");
  }
  h.metrics_rows = r.I64();
  h.wall_seconds = r.F64();
  h.day_rows = r.I64();
  h.state = r.Bytes();
  if (h.checked) r.U64();  // the checksum
  r.ExpectEnd();
  return h;
}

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
  void CheckResumable(const CheckpointHeader& h) const;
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
  // The request's options; a resume of a run whose days.csv has no local
  // baseline columns (made before vvc had them) turns those baselines off, so
  // that its records and checkpoint go on in their own format.
  ExperimentOptions options_;
  DaysCsvColumns columns_;
  SessionHooks no_hooks_;
  SessionHooks* hooks_;
  bool resume_ = false;
  bool from_start_ = false;                     // a resume of a run killed before its first checkpoint
  std::uint64_t config_hash_ = 0;               // of config.yaml's bytes (the run's identity)
  std::string config_text_;                     // a new run's config.yaml: the request's, with its provenance
  std::optional<CheckpointHeader> checkpoint_;  // a resume's, read and checked before anything is written
  std::optional<RunDirectory> dir_;             // held from before the first write to the end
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
  options_ = r_.experiment;
  // Everything that can reject the user's input, before anything is written.
  options_.Validate();
  {
    const grid::Network network = BuildNetwork(options_);
    CheckMemory(options_, network);
    BuildScenario(options_, network);
  }
  dir_.emplace(RunDirectory::Take(r_.dir, kRunKind, r_.mode, "run directory"));
  // Held: a resume's checkpoint is checked before anything else is written.
  if (resume_) {
    config_hash_ = core::Fnv1a64(core::ReadFile(Path("config.yaml")));
    if (IsRegularFile(Path("checkpoint.bin"))) {
      checkpoint_ = ReadCheckpoint(Path("checkpoint.bin"));
      CheckResumable(*checkpoint_);
    } else {
      from_start_ = true;  // killed before its first checkpoint: again from step 0, the same bits
    }
  } else {
    config_text_ = WithProvenance(r_.config_text, Provenance(options_));
    config_hash_ = core::Fnv1a64(config_text_);
  }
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
  if (from_start_) {
    hooks_->OnNote("note: " + r_.dir +
                   " has no checkpoint yet (it stopped before its first): starting it "
                   "again from step 0");
    log_->Warn("no checkpoint.bin: the run stopped before its first checkpoint; starting again from step 0");
  }
  if (checkpoint_ && !checkpoint_->checked) {
    log_->Warn("checkpoint.bin is of vvc's format without a checksum (VVCCKPT3): resumed unchecked");
  }
  if (!resume_) dir_->Write("config.yaml", config_text_);
  columns_ = DaysCsvColumns::Of(options_);
  if (resume_ && !from_start_) {
    // The run's days.csv keeps its columns: a run made before vvc had the
    // local baselines resumes without them, one made with them keeps them.
    std::istringstream days(core::ReadFile(Path("days.csv")));
    std::string header;
    std::getline(days, header);
    const bool local = DaysCsvColumns::OfHeader(header).local_baselines;
    if (local != columns_.local_baselines) {
      log_->Info(std::string("days.csv ") + (local ? "has" : "has no") +
                 " volt-var and droop columns: resumed " + (local ? "with" : "without") + " those baselines");
    }
    columns_.local_baselines = options_.local_baselines = local;
  }
  if (!resume_ || from_start_) {
    dir_->Write("metrics.csv", MetricsCsvHeader(options_.RecordsSafety()));
    dir_->Write("days.csv", DaysCsvHeader(columns_));
  }
  dir_->SetStatus("running");
  try {
    return Train();
  } catch (const InputError&) {
    TrySetStatus("failed: bad input (see log.txt)");
    throw;
  } catch (const std::exception& e) {
    log_->Error(e.what());
    TrySetStatus("failed: " + OneLine(e.what()));
    throw;
  }
}

ExperimentSummary Session::Train() {
  const agents::TrainingOptions& t = options_.training;
  if (t.test_nan_at_update > 0) {
    log_->Warn("a testing hook is set: update " + std::to_string(t.test_nan_at_update) +
               " gets NaN rewards and the run will fail");
  }
  LoggingObserver build(*log_, hooks_);
  experiment_ = std::make_unique<Experiment>(options_, &build);
  if (const agents::Learner* learner = experiment_->training().learner()) {
    const grid::Environment& env = experiment_->training().environment();
    log_->Info(std::string("learner ") + learner->name() + ": state " + std::to_string(env.StateDim()) +
               ", action " + std::to_string(env.ActionDim()) + ", hidden " +
               std::to_string(t.sac.actor_hidden.size()) + "x" + std::to_string(t.sac.actor_hidden.front()) +
               ", GEMM " + learner->gemm() + ", BLAS " + core::BlasDescription());
    log_->Info(agents::GemmCheckMessage());
  }
  if (checkpoint_) {
    LoadCheckpoint();
    log_->Info("resumed at step " + std::to_string(experiment_->counters().steps) + " (day " +
               std::to_string(experiment_->days().size()) + ")");
  }
  // From step 0 again: what the session that died wrote goes (no day, no update).
  for (const std::string& repair :
       hooks_->OnStart(*dir_, resume_, static_cast<std::int64_t>(experiment_->days().size()),
                       experiment_->counters().updates)) {
    log_->Warn(repair);
  }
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
    experiment_->ExportPolicy(dir_->Claim("policy.pt"), "method=" + std::string(agents::ToString(t.method)) +
                                                            " seed=" + std::to_string(options_.seed) +
                                                            " config=" + Hex(config_hash_));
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
  metrics_.Append(MetricsCsvRows(round, metrics_rows_, options_.RecordsSafety()));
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
  days_csv_.Append(DaysCsvRow(d, columns_));
  days_csv_.Flush();
  metrics_.Flush();
  hooks_->OnDay(d);
  char line[200];
  std::snprintf(line, sizeof line,
                "day %d: train reward %.4f, test reward %.4f, loss %.4f MW-step, violation rate %.3f/%.3f",
                d.day, d.train_reward, d.test_reward, d.loss_mw, d.violation_rate, d.test_violation_rate);
  std::string text = line;
  if (std::isfinite(d.cost)) {
    std::snprintf(
        line, sizeof line, "; safety layer: moved %.1f%%/%.1f%% of the actions, %g/%g not into the band",
        100.0 * d.corrected_rate, 100.0 * d.test_corrected_rate, d.unsafe_steps, d.test_unsafe_steps);
    text += line;
  }
  log_->Info(text);
}

void Session::WriteCheckpoint() {
  core::RecordWriter w;
  w.Bytes(kCheckpointMagic);
  w.U64(config_hash_);
  w.Bytes(agents::ToString(options_.training.method));
  w.U64(options_.seed);
  w.I64(metrics_rows_);
  w.F64(WallSeconds());
  w.I64(static_cast<std::int64_t>(experiment_->days().size()));
  const std::size_t state_at = w.BeginBytes();  // w.Bytes(SaveState()), without the copies
  experiment_->SaveState(w);
  w.EndBytes(state_at);
  w.U64(core::Fnv1a64(w.bytes()));
  // The CSVs are on disk first: the checkpoint never counts rows that are not.
  metrics_.Sync();
  days_csv_.Sync();
  hooks_->OnFlush();
  core::WriteFileAtomically(Path("checkpoint.bin"), w.bytes());
}

// The identity of the run that wrote the checkpoint is this run's, and the
// length asked for is not shorter than what it did. InputError otherwise.
void Session::CheckResumable(const CheckpointHeader& h) const {
  const std::string path = Path("checkpoint.bin");
  if (h.checked && h.config_hash != config_hash_) {
    throw InputError(
        path + " was written by a " + h.method + " run with seed " + std::to_string(h.seed) +
        " and config.yaml hash " + Hex(h.config_hash) + "; " + Path("config.yaml") + " now hashes to " +
        Hex(config_hash_) +
        ": config.yaml was edited after the run started, or the checkpoint comes from another run. "
        "Restore the run's own config.yaml (change only run.* keys, with --set), or start a new run");
  }
  if (h.metrics_rows > options_.TotalSteps()) {
    throw InputError("run.max_steps = " + std::to_string(options_.max_steps) + ": below the " +
                     std::to_string(h.metrics_rows) + " steps " + r_.dir +
                     " has done; give a larger one (or 0: every training day)");
  }
}

void Session::LoadCheckpoint() {
  const CheckpointHeader& h = *checkpoint_;
  metrics_rows_ = h.metrics_rows;
  wall_before_ = h.wall_seconds;
  // Cut the CSVs back to what the checkpoint counted, and reload the days.
  TruncateCsv(Path("metrics.csv"), metrics_rows_, MetricsCsvHeader(options_.RecordsSafety()));
  TruncateCsv(Path("days.csv"), h.day_rows, DaysCsvHeader(columns_));
  std::vector<Day> days = ParseDaysCsv(core::ReadFile(Path("days.csv")), Path("days.csv"));
  if (static_cast<std::int64_t>(days.size()) != h.day_rows) {
    throw InputError(Path("days.csv") + ": holds fewer days than the checkpoint counted");
  }
  experiment_->LoadState(h.state, std::move(days), wall_before_);
  last_checkpoint_day_ = h.day_rows;
  checkpoint_.reset();  // its state (the replay buffer) is loaded: free the copy
}

void Session::WriteSummary(const ExperimentSummary& s, const std::string& status) {
  SummaryFile f = SummaryOf(options_, s, status);
  for (const auto& [key, value] : Provenance(options_)) f.Add(key, value);
  dir_->Write("summary.yaml", f.Text());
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

  dir.Write("config.yaml", WithProvenance(request.config_text, Provenance(o)));
  const DaysCsvColumns columns{o.RecordsLocalBaselines(), o.env.safety_projection};
  std::string csv = DaysCsvHeader(columns);
  for (const Day& d : e.records) csv += DaysCsvRow(d, columns);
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
  for (const auto& [key, value] : Provenance(o)) f.Add(key, value);
  dir.Write("summary.yaml", f.Text());
  log.Info(ResultTable(std::string("policy (") + agents::ToString(o.training.method) + ")", e.means,
                       std::to_string(e.records.size()) + " test days (scenario days " +
                           std::to_string(e.days.first_day) + " to " +
                           std::to_string(e.days.first_day + e.days.num_days - 1) + ")"));
  return e;
}

}  // namespace vvc::experiment
