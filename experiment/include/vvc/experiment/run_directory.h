// The run directory (docs/RUN_DIRECTORY.md) written and read in one place:
// its files' formats (days.csv, metrics.csv, summary.yaml, status.txt), the
// reader every tool uses (the trainer's --resume, the sweep, `report` through
// Python, vvc.read_run), and the directory taken by a writer: its lock held,
// its manifest (core/owned_files.h) kept, every file claimed before it is
// written, nothing vvc did not write ever deleted, truncated or replaced.
//
// config.yaml is written and read by the caller (YAML stays in the apps,
// STYLE.md principle 5); here it is text.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vvc/agents/training.h"
#include "vvc/core/dir_lock.h"
#include "vvc/core/owned_files.h"
#include "vvc/experiment/options.h"
#include "vvc/experiment/summary.h"

namespace vvc::experiment {

// Manifest kinds of the directories this header writes.
inline constexpr char kRunKind[] = "run";
inline constexpr char kEvaluationKind[] = "evaluation";

// The files of each kind (besides the lock, the manifest and tb/'s event files).
const std::vector<std::string>& RunFileNames();
const std::vector<std::string>& EvaluationFileNames();

// ---------------------------------------------------------------------------
// Formats.

// A CSV cell or summary value: 9 significant digits; "" when not finite.
std::string FormatCell(double v);
// days.csv: `day`, DayColumns(), `pf_failures`, and SafetyDayColumns() for
// a run with the safety layer.
// Which optional columns a days.csv holds.
struct DaysCsvColumns {
  bool local_baselines = false;  // LocalBaselineDayColumns()
  bool safety = false;           // SafetyDayColumns()
  static DaysCsvColumns Of(const ExperimentOptions& options) {
    return {options.RecordsLocalBaselines(), options.RecordsSafety()};
  }
  // The columns of a days.csv whose header line is `header`.
  static DaysCsvColumns OfHeader(const std::string& header);
};
std::string DaysCsvHeader(const DaysCsvColumns& columns = {});
std::string DaysCsvRow(const Day& day, const DaysCsvColumns& columns = {});
// A whole days.csv back into days, columns found by name (any order, extra
// columns ignored; an empty cell is NaN); InputError naming `path` and the
// line for a missing column or a malformed row.
std::vector<Day> ParseDaysCsv(const std::string& text, const std::string& path);
// metrics.csv: one row per environment step (docs/RUN_DIRECTORY.md).
// With the safety layer's columns for a run with safety.mode projection or
// lagrangian (safety_status as grid::ToString names it: safe, corrected, ...).
std::string MetricsCsvHeader(bool with_safety = false);
// The round's rows, the first numbered `first_row` (the run's step count before it).
std::string MetricsCsvRows(const agents::TrainingRound& round, std::int64_t first_row,
                           bool with_safety = false);

// summary.yaml: flat "key: value" lines, numbers as FormatCell (".nan" when
// not finite), in the order added.
class SummaryFile {
 public:
  void Add(const std::string& key, const std::string& text) { entries_.emplace_back(key, text); }
  void AddNumber(const std::string& key, double value);
  void AddInteger(const std::string& key, std::int64_t value) { Add(key, std::to_string(value)); }
  std::string Text() const;
  // Lines "key: value" ('#' comments and blank lines skipped).
  static SummaryFile Parse(const std::string& text);
  const std::vector<std::pair<std::string, std::string>>& entries() const { return entries_; }
  std::optional<std::string> Get(const std::string& key) const;
  // The value as a number (".nan" is NaN); nullopt when missing or not a number.
  std::optional<double> Number(const std::string& key) const;

 private:
  std::vector<std::pair<std::string, std::string>> entries_;
};

// ---------------------------------------------------------------------------
// Reading.

// What a run directory's status and lock say, by one rule: a "running" that
// no process holds was killed (SIGKILL, a crash, a power cut), so it is
// interrupted like a stopped one.
enum class RunState {
  kNone,         // no status.txt: no run, or one before its first write
  kRunning,      // a process holds the directory
  kDone,         // status.txt "done"
  kFailed,       // "failed: <reason>"
  kInterrupted,  // "interrupted" (a graceful stop), or "running" with nobody holding it
};
const char* ToString(RunState state);
RunState StateOf(const std::string& status_line, bool held);

// First line of <dir>/status.txt without trailing blanks ("" when missing).
std::string ReadStatusLine(const std::string& dir);

struct RunRecord {
  std::string dir;
  std::string status;  // status.txt's first line
  std::optional<pid_t> holder;
  RunState state = RunState::kNone;
  bool has_checkpoint = false;
  bool has_policy = false;
  SummaryFile summary;    // summary.yaml (empty when none)
  std::vector<Day> days;  // days.csv (when read)
  // A run that --resume continues: a checkpoint, not done, nobody holding it.
  bool Resumable() const { return has_checkpoint && state != RunState::kDone && state != RunState::kRunning; }
};
// Reads what is there (missing files are empty fields); InputError for a
// malformed days.csv.
RunRecord ReadRun(const std::string& dir, bool with_days = true);

// ---------------------------------------------------------------------------
// Writing.

// The manifest of `dir`: its own, or for a directory a vvc of before
// manifests (2026-12-17) wrote, one recognised from its files (a resolved
// config.yaml beside a vvc status.txt for a run, beside an evaluation's
// summary.yaml for an evaluation); nullopt when the directory is not vvc's.
std::optional<core::Manifest> ReadOwnership(const std::string& dir);

class RunDirectory {
 public:
  enum class Mode {
    kNew,        // refuse a directory that holds a run (or evaluation) already
    kOverwrite,  // replace it: its listed files are removed first
    kResume,     // continue it: it must be vvc's, of this kind
  };

  // Checks, creates and locks `dir` for a `kind` directory. InputError,
  // before anything in it changes, when: it holds entries vvc did not write
  // (kNew, kOverwrite: named in the message; they are never removed), it is
  // another kind's, it holds one of this kind and mode is kNew, it is not
  // vvc's (kResume), or another process holds it. IoError when it cannot be
  // created or written. Removes temporary files of atomic writes cut short.
  // `what` names the directory in messages ("run directory").
  static RunDirectory Take(const std::string& dir, const std::string& kind, Mode mode,
                           const std::string& what);

  const std::string& dir() const { return dir_; }
  // `<dir>/<relative>`, listed in the manifest (written before this returns)
  // when it was not yet. IoError when an unlisted file of that name exists:
  // vvc writes only its own files.
  std::string Claim(const std::string& relative);
  // A subdirectory of the directory's own (listed, created, never a link).
  std::string ClaimDir(const std::string& relative);
  // True when `relative` is one of the directory's own files.
  bool Owns(const std::string& relative) const { return manifest_.HasFile(relative); }
  // Writes a claimed file atomically.
  void Write(const std::string& relative, const std::string& contents);
  // status.txt: one line.
  void SetStatus(const std::string& status);

 private:
  RunDirectory(std::string dir, core::DirectoryLock lock, core::Manifest manifest)
      : dir_(std::move(dir)), lock_(std::move(lock)), manifest_(std::move(manifest)) {}

  std::string dir_;
  core::DirectoryLock lock_;
  core::Manifest manifest_;
};

// Removes a run directory's own files (its manifest's, or a recognised one's:
// ReadOwnership) so that a new run can start there, leaving anything else;
// nothing when `dir` is missing or not vvc's. The sweep's, for a trial that
// starts afresh. IoError when a removal fails.
void ClearRunDirectory(const std::string& dir);

}  // namespace vvc::experiment
