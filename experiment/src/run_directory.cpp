#include "vvc/experiment/run_directory.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/grid/profiles.h"

namespace vvc::experiment {
namespace {

namespace fs = std::filesystem;
using core::InputError;
using core::IoError;

constexpr char kResolvedConfigHeader[] = "# Resolved configuration";
constexpr char kEventFilePrefix[] = "events.out.tfevents.";

bool Exists(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0;
}

bool IsRegularFile(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

std::string ReadIfThere(const std::string& path) {
  if (!IsRegularFile(path)) return "";
  try {
    return core::ReadFile(path);
  } catch (const IoError&) {
    return "";
  }
}

bool FileStartsWith(const std::string& path, const std::string& prefix) {
  std::ifstream in(path, std::ios::binary);
  std::string head(prefix.size(), '\0');
  return in.read(head.data(), static_cast<std::streamsize>(head.size())) && head == prefix;
}

bool IsVvcStatus(const std::string& status) {
  return status == "running" || status == "done" || status == "interrupted" || status.rfind("failed", 0) == 0;
}

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

// The manifest of a directory a vvc of before manifests wrote, from its files.
std::optional<core::Manifest> RecognisedManifest(const std::string& dir) {
  if (!FileStartsWith(dir + "/config.yaml", kResolvedConfigHeader)) return std::nullopt;
  core::Manifest m;
  if (IsVvcStatus(ReadStatusLine(dir))) {
    m = core::Manifest(kRunKind);
    for (const std::string& f : RunFileNames()) m.AddFile(f);
    m.AddDir("tb");
    std::error_code ec;
    for (fs::directory_iterator it(dir + "/tb", ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (name.rfind(kEventFilePrefix, 0) == 0 && name.find(".tmp.") == std::string::npos)
        m.AddFile("tb/" + name);
    }
    return m;
  }
  if (SummaryFile::Parse(ReadIfThere(dir + "/summary.yaml")).Get("evaluation_of")) {
    m = core::Manifest(kEvaluationKind);
    for (const std::string& f : EvaluationFileNames()) m.AddFile(f);
    return m;
  }
  return std::nullopt;
}

std::string Article(const std::string& kind) { return kind == kEvaluationKind ? "an " : "a "; }

// Everything that refuses the directory, before and again under the lock.
void CheckTakeable(const std::string& dir, const std::string& kind, RunDirectory::Mode mode,
                   const std::optional<core::Manifest>& m) {
  if (m && m->kind() != kind) {
    throw InputError(dir + " holds " + Article(m->kind()) + "vvc " + m->kind() + ", not " + Article(kind) +
                     kind + "; choose another directory");
  }
  if (mode == RunDirectory::Mode::kResume) {
    if (!m)
      throw InputError(dir + ": not a vvc " + kind + " directory (no " + core::Manifest::kFileName + ")");
    return;
  }
  const std::vector<std::string> foreign = core::ForeignEntries(dir, m ? &*m : nullptr);
  if (!foreign.empty()) {
    throw InputError(dir + " holds files that vvc did not write (" + core::NameList(foreign) +
                     "); vvc never deletes or replaces those: choose another directory, or move them away");
  }
}

}  // namespace

const std::vector<std::string>& RunFileNames() {
  static const std::vector<std::string> names = {"config.yaml",  "log.txt",    "metrics.csv",    "days.csv",
                                                 "summary.yaml", "status.txt", "checkpoint.bin", "policy.pt"};
  return names;
}

const std::vector<std::string>& EvaluationFileNames() {
  static const std::vector<std::string> names = {"config.yaml", "log.txt", "days.csv", "summary.yaml"};
  return names;
}

// ---------------------------------------------------------------------------
// Formats.

std::string FormatCell(double v) {
  if (!std::isfinite(v)) return "";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.9g", v);
  return buffer;
}

DaysCsvColumns DaysCsvColumns::OfHeader(const std::string& header) {
  const std::vector<std::string> names = SplitCsvLine(header);
  auto has = [&names](const char* name) {
    return std::find(names.begin(), names.end(), name) != names.end();
  };
  return {has(LocalBaselineDayColumns().front().first), has(SafetyDayColumns().front().first)};
}

std::string DaysCsvHeader(const DaysCsvColumns& columns) {
  std::string h = "day";
  for (const auto& [name, field] : DayColumns()) h += std::string(",") + name;
  h += ",pf_failures";
  if (columns.local_baselines) {
    for (const auto& [name, field] : LocalBaselineDayColumns()) h += std::string(",") + name;
  }
  if (columns.safety) {
    for (const auto& [name, field] : SafetyDayColumns()) h += std::string(",") + name;
  }
  return h + "\n";
}

std::string DaysCsvRow(const Day& d, const DaysCsvColumns& columns) {
  std::string s = std::to_string(d.day);
  for (const auto& [name, field] : DayColumns()) s += "," + FormatCell(d.*field);
  s += "," + std::to_string(d.pf_failures);
  if (columns.local_baselines) {
    for (const auto& [name, field] : LocalBaselineDayColumns()) s += "," + FormatCell(d.*field);
  }
  if (columns.safety) {
    for (const auto& [name, field] : SafetyDayColumns()) s += "," + FormatCell(d.*field);
  }
  return s + "\n";
}

std::vector<Day> ParseDaysCsv(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) return {};
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const std::vector<std::string> header = SplitCsvLine(line);
  auto column = [&](const std::string& name) {
    for (size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return static_cast<int>(i);
    }
    return -1;
  };
  const int day_col = column("day"), pf_col = column("pf_failures");
  if (day_col < 0) throw InputError(path + ": no column 'day' in the header");
  std::vector<std::pair<int, double Day::*>> fields;
  for (const auto& [name, field] : DayColumns()) fields.emplace_back(column(name), field);
  for (const auto& [name, field] : SafetyDayColumns()) fields.emplace_back(column(name), field);
  for (const auto& [name, field] : LocalBaselineDayColumns()) fields.emplace_back(column(name), field);
  std::vector<Day> days;
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> cells = SplitCsvLine(line);
    if (cells.size() != header.size()) {
      throw InputError(core::Located(
          path, number,
          "expected " + std::to_string(header.size()) + " cells, got " + std::to_string(cells.size())));
    }
    auto number_at = [&](int c) -> double {
      if (c < 0 || cells[static_cast<size_t>(c)].empty()) return NAN;
      const std::string& cell = cells[static_cast<size_t>(c)];
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (end == cell.c_str() || *end != '\0') {
        throw InputError(core::Located(path, number, "'" + cell + "' is not a number"));
      }
      return v;
    };
    Day d;
    d.day = static_cast<int>(number_at(day_col));
    for (const auto& [c, field] : fields) d.*field = number_at(c);
    const double pf = number_at(pf_col);
    d.pf_failures = std::isfinite(pf) ? static_cast<int>(pf) : 0;
    days.push_back(d);
  }
  return days;
}

std::string MetricsCsvHeader(bool with_safety) {
  std::string header =
      "step,day,train_reward,test_reward,loss_mw,test_loss_mw,violation,test_violation,violated,test_"
      "violated,"
      "vmin,vmax,test_vmin,test_vmax,critic_loss,actor_loss,alpha,update_ms,pf_ok,ref_fallback";
  if (with_safety) header += ",safety_status,test_safety_status,correction_mvar,test_correction_mvar";
  return header + "\n";
}

std::string MetricsCsvRows(const agents::TrainingRound& round, std::int64_t first_row, bool with_safety) {
  double critic = 0, actor = 0, alpha = 0;
  int critic_n = 0, actor_n = 0, alpha_n = 0;
  for (const auto& u : round.updates) {
    if (std::isfinite(u.critic_loss)) critic += u.critic_loss, ++critic_n;
    if (u.actor_updated && std::isfinite(u.actor_loss)) actor += u.actor_loss, ++actor_n;
    if (std::isfinite(u.alpha)) alpha += u.alpha, ++alpha_n;
  }
  const std::string learner = FormatCell(critic_n ? critic / critic_n : NAN) + ',' +
                              FormatCell(actor_n ? actor / actor_n : NAN) + ',' +
                              FormatCell(alpha_n ? alpha / alpha_n : NAN) + ',' +
                              (round.updates.empty() ? "" : FormatCell(round.update_ms));
  std::string rows;
  std::int64_t step = first_row;
  for (const agents::TrainingStep& st : round.steps) {
    const grid::StepInfo &tr = st.train, &te = st.test;
    std::ostringstream row;
    row << step << ',' << step / grid::kStepsPerDay << ',' << FormatCell(tr.reward) << ','
        << FormatCell(te.reward) << ',' << FormatCell(tr.loss_mw) << ',' << FormatCell(te.loss_mw) << ','
        << FormatCell(tr.violation_pu) << ',' << FormatCell(te.violation_pu) << ',' << (tr.violated ? 1 : 0)
        << ',' << (te.violated ? 1 : 0) << ',' << FormatCell(tr.vmin_pu) << ',' << FormatCell(tr.vmax_pu)
        << ',' << FormatCell(te.vmin_pu) << ',' << FormatCell(te.vmax_pu) << ',' << learner << ','
        << (tr.pf_ok() ? 1 : 0) << ',' << (st.reference_fallback ? 1 : 0);
    if (with_safety) {
      row << ',' << grid::ToString(tr.safety_status) << ',' << grid::ToString(te.safety_status) << ','
          << FormatCell(tr.correction_mvar) << ',' << FormatCell(te.correction_mvar);
    }
    row << '\n';
    rows += row.str();
    ++step;
  }
  return rows;
}

void SummaryFile::AddNumber(const std::string& key, double value) {
  Add(key, std::isfinite(value) ? FormatCell(value) : ".nan");
}

std::string SummaryFile::Text() const {
  std::string out;
  for (const auto& [key, value] : entries_) out += key + ": " + value + "\n";
  return out;
}

SummaryFile SummaryFile::Parse(const std::string& text) {
  SummaryFile s;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string value = line.substr(colon + 1);
    while (!value.empty() && std::isspace(static_cast<unsigned char>(value.front()))) value.erase(0, 1);
    while (!value.empty() && std::isspace(static_cast<unsigned char>(value.back()))) value.pop_back();
    s.Add(line.substr(0, colon), value);
  }
  return s;
}

std::optional<std::string> SummaryFile::Get(const std::string& key) const {
  for (const auto& [k, v] : entries_) {
    if (k == key) return v;
  }
  return std::nullopt;
}

std::optional<double> SummaryFile::Number(const std::string& key) const {
  const std::optional<std::string> v = Get(key);
  if (!v) return std::nullopt;
  if (*v == ".nan" || *v == "nan") return NAN;
  char* end = nullptr;
  const double d = std::strtod(v->c_str(), &end);
  if (end == v->c_str() || *end != '\0') return std::nullopt;
  return d;
}

// ---------------------------------------------------------------------------
// Reading.

const char* ToString(RunState state) {
  switch (state) {
    case RunState::kNone:
      return "none";
    case RunState::kRunning:
      return "running";
    case RunState::kDone:
      return "done";
    case RunState::kFailed:
      return "failed";
    case RunState::kInterrupted:
      return "interrupted";
  }
  return "?";
}

RunState StateOf(const std::string& status, bool held) {
  if (held) return RunState::kRunning;
  if (status.empty()) return RunState::kNone;
  if (status == "done") return RunState::kDone;
  if (status.rfind("failed", 0) == 0) return RunState::kFailed;
  return RunState::kInterrupted;  // "interrupted", or "running" with nobody holding it
}

std::string ReadStatusLine(const std::string& dir) {
  std::ifstream in(fs::path(dir) / "status.txt");
  std::string line;
  if (!in || !std::getline(in, line)) return "";
  while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
  return line;
}

RunRecord ReadRun(const std::string& dir, bool with_days) {
  RunRecord r;
  r.dir = dir;
  r.status = ReadStatusLine(dir);
  r.holder = core::DirectoryLock::Holder(dir);
  r.state = StateOf(r.status, r.holder.has_value());
  r.has_checkpoint = IsRegularFile(dir + "/checkpoint.bin");
  r.has_policy = IsRegularFile(dir + "/policy.pt");
  r.summary = SummaryFile::Parse(ReadIfThere(dir + "/summary.yaml"));
  if (with_days) r.days = ParseDaysCsv(ReadIfThere(dir + "/days.csv"), dir + "/days.csv");
  return r;
}

// ---------------------------------------------------------------------------
// Writing.

std::optional<core::Manifest> ReadOwnership(const std::string& dir) {
  std::optional<core::Manifest> m = core::Manifest::Read(dir);
  return m ? m : RecognisedManifest(dir);
}

RunDirectory RunDirectory::Take(const std::string& dir, const std::string& kind, Mode mode,
                                const std::string& what) {
  if (Exists(dir)) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw IoError("the " + what + " " + dir + " is not a directory");
  }
  CheckTakeable(dir, kind, mode, ReadOwnership(dir));
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw IoError("cannot create the " + what + " " + dir + ": " + (ec ? ec.message() : "not a directory"));
  }
  if (::access(dir.c_str(), W_OK) != 0) throw IoError("the " + what + " " + dir + " is not writable");
  core::DirectoryLock lock = core::DirectoryLock::Acquire(dir, what);
  std::optional<core::Manifest> m = ReadOwnership(dir);  // again: it may have changed before the lock
  CheckTakeable(dir, kind, mode, m);
  if (m) core::RemoveTemporaryFiles(dir, *m);

  core::Manifest next(kind);
  if (mode == Mode::kResume) {
    next = *m;
  } else if (m) {
    std::vector<std::string> present;
    for (const std::string& f : m->files()) {
      if (Exists(dir + "/" + f)) present.push_back(f);
    }
    if (!present.empty() && mode == Mode::kNew) {
      if (kind == kRunKind) {
        const std::string status = ReadStatusLine(dir);
        const std::string said =
            status == "running" ? status + ", but no process holds it: it was interrupted" : status;
        throw InputError(dir + " already holds a run" + (said.empty() ? "" : " (status: " + said + ")") +
                         "; continue it with --resume " + dir + ", or replace it with --overwrite");
      }
      throw InputError(dir + " already holds " + Article(kind) + kind + " (" + core::NameList(present) +
                       "); choose another --out, or --overwrite");
    }
    if (!present.empty()) core::RemoveOwned(dir, *m);  // kOverwrite
  }
  bool changed = false;
  for (const std::string& f : kind == kRunKind ? RunFileNames() : EvaluationFileNames()) {
    changed = next.AddFile(f) || changed;
  }
  if (kind == kRunKind) changed = next.AddDir("tb") || changed;
  // A resume rewrites nothing it does not have to: a run of before manifests
  // gets one, an unchanged manifest stays as it is.
  if (mode != Mode::kResume || changed || !core::Manifest::Read(dir)) next.Write(dir);
  return RunDirectory(dir, std::move(lock), std::move(next));
}

std::string RunDirectory::Claim(const std::string& relative) {
  const std::string path = dir_ + "/" + relative;
  if (!manifest_.HasFile(relative)) {
    if (Exists(path)) {
      throw IoError("cannot write " + path + ": a file of that name is there, and vvc did not write it");
    }
    manifest_.AddFile(relative);
    manifest_.Write(dir_);
  }
  return path;
}

std::string RunDirectory::ClaimDir(const std::string& relative) {
  const std::string path = dir_ + "/" + relative;
  core::RequireRealDirectory(path, /*may_be_missing=*/true);
  if (!manifest_.HasDir(relative)) {
    if (Exists(path)) {
      throw IoError("cannot use " + path + ": a directory of that name is there, and vvc did not make it");
    }
    manifest_.AddDir(relative);
    manifest_.Write(dir_);
  }
  if (::mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
    throw IoError("cannot create " + path + ": " + std::strerror(errno));
  }
  core::RequireRealDirectory(path, /*may_be_missing=*/false);
  return path;
}

void RunDirectory::Write(const std::string& relative, const std::string& contents) {
  core::WriteFileAtomically(Claim(relative), contents);
}

void RunDirectory::SetStatus(const std::string& status) { Write("status.txt", status + "\n"); }

void ClearRunDirectory(const std::string& dir) {
  if (!Exists(dir)) return;
  core::RequireRealDirectory(dir, /*may_be_missing=*/false);
  const std::optional<core::Manifest> m = ReadOwnership(dir);
  if (m && m->kind() == kRunKind) core::RemoveOwned(dir, *m);
}

}  // namespace vvc::experiment
