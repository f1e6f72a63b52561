#include "run.h"

#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>

#include "log_sink.h"
#include "owned_directory.h"
#include "progress.h"
#include "stop_signals.h"
#include "sweep_index.h"
#include "tensorboard.h"
#include "vvc/agents/evaluation.h"
#include "vvc/agents/learner.h"
#include "vvc/agents/scripted_policy.h"
#include "vvc/agents/training.h"
#include "vvc/core/append_file.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/blas_threads.h"
#include "vvc/core/dir_lock.h"
#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/matpower.h"
#include "vvc/grid/profiles.h"
#include "vvc/opf/reference_cache.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;
using core::InputError;

// checkpoint.bin: a core record of kCheckpointMagic, the run directory's
// counters (CSV rows, wall time) and the training library's state.
constexpr char kCheckpointMagic[] = "VVCCKPT3";
// Older checkpoints, refused with a message: 1 before the training library,
// 2 before the baselines (both 2026-12).
constexpr const char* kOldCheckpointMagics[] = {"VVCCKPT1", "VVCCKPT2"};
constexpr int kFinalDays = 50;  // the paper averages results over the final 50 days

// ---------------------------------------------------------------------------
// Building the pieces from the configuration.

grid::Network BuildNetwork(const NetworkConfig& c) {
  grid::Network net =
      c.case_file.empty() ? grid::BuiltinNetwork(c.feeder) : grid::ReadMatpowerCase(c.case_file);
  std::vector<int> ibers = c.iber_buses, svcs = c.svc_buses;
  if (ibers.empty() && svcs.empty()) {
    const grid::DevicePlacement p = grid::PaperPlacement(c.feeder);
    ibers = p.iber_buses;
    svcs = p.svc_buses;
  }
  grid::PlaceDevices(net, ibers, svcs, c.devices);
  if (net.DeviceCount() == 0)
    throw InputError("network.iber_buses / network.svc_buses: no devices to control");
  return net;
}

grid::Scenario BuildScenario(const ScenarioConfig& c, const grid::Network& net) {
  grid::ScenarioOptions o = c.options;
  o.num_days = c.train_days + c.test_days;
  o.noise_low = 1.0 - c.noise;
  o.noise_high = 1.0 + c.noise;
  if (c.source == "builtin") return grid::BuiltinScenario(net, o);
  grid::Profiles profiles =
      c.source == "npy" ? grid::ReadProfilesNpy(c.load_file, c.gen_file, net)
                        : grid::ReadProfilesCsv(c.load_file, {c.csv_load_column}, {c.csv_gen_column}, net);
  const int profile_days = profiles.num_steps / grid::kStepsPerDay;
  // A one-day profile is a daily shape meant to repeat; a longer one is a
  // record of real days that must cover the run.
  if (profile_days > 1 && profile_days < o.num_days) {
    throw InputError(
        "scenario: " + c.load_file + " holds " + std::to_string(profile_days) +
        " days, the run needs scenario.train_days + scenario.test_days = " + std::to_string(o.num_days));
  }
  return grid::BuildScenario(net, profiles, o);
}

// The reference model's R/X factor (WMBO's and the wm_* methods'). Throws
// for a case file without algorithm.rx_scale.
double ReferenceModelRxScale(const TrainerConfig& c) {
  if (c.algorithm.rx_scale > 0.0) return c.algorithm.rx_scale;
  if (!c.network.case_file.empty()) {
    throw InputError(c.source + ": algorithm.rx_scale: required for a network.case_file (no default)");
  }
  return opf::DefaultRxScale(c.network.feeder);
}

// A built-in feeder, or a case file with algorithm.rx_scale: there is a
// reference model (for WMBO and the wm_* methods).
bool HasReferenceModel(const TrainerConfig& c) {
  return c.algorithm.rx_scale > 0.0 || c.network.case_file.empty();
}

// The R/X factor of the run's own reference actions: 1 for MBO (the accurate model).
double ReferenceRxScale(const TrainerConfig& c) {
  return c.training.method == agents::Method::kMbo ? 1.0 : ReferenceModelRxScale(c);
}

}  // namespace

opf::ReferenceCacheOptions CacheOptions(const TrainerConfig& c, double rx_scale) {
  opf::ReferenceCacheOptions o;
  o.rx_scale = rx_scale;
  o.opf.mode = opf::ParseVoltageMode(c.algorithm.opf_mode, "algorithm.opf_mode");
  o.opf.cv = c.env.cv;
  o.opf.vmin_pu = c.env.v_min_pu;
  o.opf.vmax_pu = c.env.v_max_pu;
  o.jobs = c.algorithm.cache_jobs;
  o.cache_dir = c.algorithm.cache_dir.empty() ? opf::DefaultReferenceCacheDir() : c.algorithm.cache_dir;
  return o;
}

std::string CacheLabel(double rx_scale) {
  if (rx_scale == 1.0) return "OPF, accurate model";
  char text[64];
  std::snprintf(text, sizeof text, "OPF, reference model (R, X x %g)", rx_scale);
  return text;
}

namespace {

// The reference OPF's actions for every step of the scenario on the model
// with R and X times rx_scale (1: the accurate model), from the cache.
opf::ReferenceActions BuildReferenceActions(const TrainerConfig& c, const grid::Network& net,
                                            const grid::Scenario& scenario, double rx_scale, bool quiet,
                                            spdlog::logger& log) {
  opf::ReferenceCacheOptions o = CacheOptions(c, rx_scale);
  std::unique_ptr<Progress> bar;
  if (!quiet) {
    const std::string label = CacheLabel(rx_scale);
    bar = std::make_unique<Progress>(scenario.num_steps, label, scenario.num_steps / 10 + 1);
    o.progress = [&bar](int done, int /*total*/) { bar->Update(done, ""); };
  }
  const auto t0 = std::chrono::steady_clock::now();
  opf::ReferenceActions ref = opf::LoadOrComputeReferenceActions(net, scenario, o);
  if (bar) bar->Finish("");
  log.info("reference actions: {} steps x {} devices, rx_scale {}, {} ({:.1f} s), {} failed steps",
           ref.num_steps, ref.num_devices, o.rx_scale, ref.cache_note,
           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), ref.failed_steps);
  return ref;
}

// The baselines' actions (run.baselines): the accurate model's (MBO) and the
// reference model's (WMBO). The run's own reference actions stand in for the
// one they are. A case file without algorithm.rx_scale has no reference
// model: its WMBO baseline is left out, with a warning.
struct BaselineTables {
  std::optional<opf::ReferenceActions> mbo, wmbo;
  agents::BaselineActions Pointers() const { return {mbo ? &*mbo : nullptr, wmbo ? &*wmbo : nullptr}; }
};

BaselineTables BuildBaselines(const TrainerConfig& c, const grid::Network& net,
                              const grid::Scenario& scenario, const opf::ReferenceActions* own,
                              double own_rx_scale, bool quiet, spdlog::logger& log) {
  BaselineTables b;
  if (!c.run.baselines) return b;
  const bool has_reference_model = HasReferenceModel(c);
  if (!has_reference_model) {
    log.warn("baselines: no algorithm.rx_scale for this case file, so no WMBO baseline");
    if (!quiet) std::fprintf(stderr, "note: no algorithm.rx_scale for this case file: no WMBO baseline\n");
  }
  auto actions = [&](double rx_scale) {
    if (own != nullptr && own_rx_scale == rx_scale) return *own;
    return BuildReferenceActions(c, net, scenario, rx_scale, quiet, log);
  };
  b.mbo = actions(1.0);
  if (has_reference_model) b.wmbo = actions(ReferenceModelRxScale(c));
  return b;
}

// ---------------------------------------------------------------------------
// Results: the final days' means, of the run and of its baselines.

using Day = agents::TrainingDay;

// Mean of a field over days [first, end), non-finite values left out; NaN
// when none is finite.
double FinalMean(const std::vector<Day>& days, size_t first, double Day::*field) {
  double sum = 0;
  int n = 0;
  for (size_t i = first; i < days.size(); ++i) {
    if (std::isfinite(days[i].*field)) sum += days[i].*field, ++n;
  }
  return n ? sum / n : NAN;
}

// The share of the WMBO -> MBO reward gap a policy closed, in % (NaN when the
// two baselines are within 1e-9 of each other or missing).
double GapClosedPercent(double reward, double wmbo, double mbo) {
  if (!std::isfinite(reward) || !std::isfinite(wmbo) || !std::isfinite(mbo) || std::fabs(mbo - wmbo) < 1e-9)
    return NAN;
  return 100.0 * (reward - wmbo) / (mbo - wmbo);
}

// A CSV cell: 9 significant digits, empty when not finite.
std::string Num(double v) {
  if (!std::isfinite(v)) return "";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.9g", v);
  return buffer;
}

std::string YamlNumber(double v) { return std::isfinite(v) ? Num(v) : ".nan"; }

// summary.yaml's result keys over days [first, end) (docs/RUN_DIRECTORY.md).
std::string ResultKeys(const std::vector<Day>& days, size_t first) {
  const std::pair<const char*, double Day::*> fields[] = {
      {"final_train_reward", &Day::train_reward},
      {"final_test_reward", &Day::test_reward},
      {"final_critic_loss", &Day::critic_loss},
      {"final_loss_mw", &Day::loss_mw},
      {"final_test_loss_mw", &Day::test_loss_mw},
      {"final_violation_rate", &Day::violation_rate},
      {"final_test_violation_rate", &Day::test_violation_rate},
      {"mbo_test_reward", &Day::mbo_reward},
      {"mbo_test_loss_mw", &Day::mbo_loss_mw},
      {"mbo_test_violation_rate", &Day::mbo_violation_rate},
      {"wmbo_test_reward", &Day::wmbo_reward},
      {"wmbo_test_loss_mw", &Day::wmbo_loss_mw},
      {"wmbo_test_violation_rate", &Day::wmbo_violation_rate}};
  std::string y;
  for (const auto& [key, field] : fields)
    y += std::string(key) + ": " + YamlNumber(FinalMean(days, first, field)) + "\n";
  const double gap =
      GapClosedPercent(FinalMean(days, first, &Day::test_reward), FinalMean(days, first, &Day::wmbo_reward),
                       FinalMean(days, first, &Day::mbo_reward));
  return y + "gap_closed_percent: " + YamlNumber(gap) + "\n";
}

// The closing table: the policy's testing results and the baselines' over
// days [first, end).
// `over` names those days ("the final 50 days").
std::string ResultTable(const std::string& label, const std::vector<Day>& days, size_t first,
                        const std::string& over) {
  std::string out =
      "results over " + over + " (daily sums; violation: % of steps with a bus outside the band)\n";
  char line[160];
  std::snprintf(line, sizeof(line), "  %-22s %12s %12s %10s\n", "", "reward", "loss MW", "violation");
  out += line;
  auto row = [&](const std::string& name, double Day::*reward, double Day::*loss, double Day::*violation) {
    const double r = FinalMean(days, first, reward);
    if (!std::isfinite(r)) return;
    std::snprintf(line, sizeof(line), "  %-22s %12.4f %12.4f %9.2f%%\n", name.c_str(), r,
                  FinalMean(days, first, loss), 100.0 * FinalMean(days, first, violation));
    out += line;
  };
  row(label, &Day::test_reward, &Day::test_loss_mw, &Day::test_violation_rate);
  row("WMBO (reference model)", &Day::wmbo_reward, &Day::wmbo_loss_mw, &Day::wmbo_violation_rate);
  row("MBO (accurate model)", &Day::mbo_reward, &Day::mbo_loss_mw, &Day::mbo_violation_rate);
  const double gap =
      GapClosedPercent(FinalMean(days, first, &Day::test_reward), FinalMean(days, first, &Day::wmbo_reward),
                       FinalMean(days, first, &Day::mbo_reward));
  if (std::isfinite(gap)) {
    std::snprintf(line, sizeof(line), "  gap closed from WMBO to MBO: %.1f%% (%s)\n", gap,
                  gap >= 100.0 ? "at or beyond the accurate model's OPF"
                  : gap > 0.0  ? "better than the reference OPF alone"
                               : "not yet better than the reference OPF alone");
    out += line;
  }
  return out;
}

// Testing hook, never a configuration key: VVC_TEST_NAN_AT_UPDATE=<n> poisons
// the batch of learner update n (1-based) with NaN rewards
// (agents::TrainingOptions::test_nan_at_update), so that tests can exercise
// the NaN handling of the real binary end to end. Unset, empty or 0: off.
constexpr char kTestNanVariable[] = "VVC_TEST_NAN_AT_UPDATE";

std::int64_t TestNanAtUpdate() {
  const char* text = std::getenv(kTestNanVariable);
  if (text == nullptr || *text == '\0') return 0;
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(text, &end, 10);
  if (*end != '\0' || errno != 0 || n < 0) {
    throw InputError(std::string(kTestNanVariable) + "='" + text + "': expected an update number (>= 0)");
  }
  return n;
}

// The library's options: the configuration's, plus what a run decides.
agents::TrainingOptions TrainingOptionsOf(const TrainerConfig& c, const grid::DayRange& train_days) {
  agents::TrainingOptions o = c.training;
  o.total_steps = c.TotalSteps();
  o.seed = o.sac.seed = o.td3.seed = c.run.seed;
  o.train_days = train_days;
  o.test_nan_at_update = TestNanAtUpdate();
  return o;
}

// ---------------------------------------------------------------------------
// Metrics: the library's records as CSV rows.

const char kMetricsHeader[] =
    "step,day,train_reward,test_reward,loss_mw,test_loss_mw,violation,test_violation,violated,test_violated,"
    "vmin,vmax,test_vmin,test_vmax,critic_loss,actor_loss,alpha,update_ms,pf_ok,ref_fallback\n";
// days.csv: `day`, these columns (a TrainingDay field each, empty when not
// finite), then `pf_failures`. The one list behind the header, the rows, the
// reader of --resume and the TensorBoard tags (`day/<column>`).
const std::pair<const char*, double Day::*> kDayColumns[] = {
    {"train_reward", &Day::train_reward},
    {"test_reward", &Day::test_reward},
    {"loss_mw", &Day::loss_mw},
    {"test_loss_mw", &Day::test_loss_mw},
    {"violation_rate", &Day::violation_rate},
    {"test_violation_rate", &Day::test_violation_rate},
    {"vmin", &Day::vmin},
    {"vmax", &Day::vmax},
    {"test_vmin", &Day::test_vmin},
    {"test_vmax", &Day::test_vmax},
    {"critic_loss", &Day::critic_loss},
    {"actor_loss", &Day::actor_loss},
    {"alpha", &Day::alpha},
    {"mbo_reward", &Day::mbo_reward},
    {"mbo_loss_mw", &Day::mbo_loss_mw},
    {"mbo_violation_rate", &Day::mbo_violation_rate},
    {"wmbo_reward", &Day::wmbo_reward},
    {"wmbo_loss_mw", &Day::wmbo_loss_mw},
    {"wmbo_violation_rate", &Day::wmbo_violation_rate}};

std::string DaysHeader() {
  std::string h = "day";
  for (const auto& [name, field] : kDayColumns) h += std::string(",") + name;
  return h + ",pf_failures\n";
}
const std::string kDaysHeader = DaysHeader();

std::string DayCsv(const Day& d) {
  std::string s = std::to_string(d.day);
  for (const auto& [name, field] : kDayColumns) s += "," + Num(d.*field);
  return s + "," + std::to_string(d.pf_failures) + "\n";
}

// A days.csv row back into a TrainingDay; InputError naming the file otherwise.
Day ParseDayCsv(const std::string& line, const std::string& path) {
  std::vector<double> v;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) v.push_back(cell.empty() ? NAN : std::stod(cell));
  constexpr size_t kColumns = std::size(kDayColumns) + 2;
  if (v.size() < kColumns) throw InputError(path + ": malformed row '" + line + "'");
  Day d;
  d.day = static_cast<int>(v[0]);
  for (size_t i = 0; i < std::size(kDayColumns); ++i) d.*kDayColumns[i].second = v[i + 1];
  d.pf_failures = static_cast<int>(v[kColumns - 1]);
  return d;
}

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

// ---------------------------------------------------------------------------
// The run.

// What the run directory counts beyond the training library's state.
struct Counters {
  std::int64_t metrics_rows = 0;  // rows in metrics.csv
  double wall_seconds = 0.0;      // of previous sessions (resume)
};

class Run : private agents::TrainingObserver {
 public:
  explicit Run(const RunRequest& request) : request_(request), c_(request.config), dir_(request.out_dir) {}

  RunOutcome Execute();

 private:
  void Prepare();
  void Setup();
  RunOutcome Train();
  void WriteCheckpoint();
  void LoadCheckpoint();
  // agents::TrainingObserver: the CSV rows, the log, checkpoints, progress.
  void OnRound(const agents::TrainingRound& round) override;
  void OnDay(const agents::TrainingDay& day) override;
  void AddDayScalars(const agents::TrainingDay& day);
  void WriteSummary(const std::string& status, double wall_seconds);
  std::string Results() const;  // the closing table
  void SetStatus(const std::string& status) {
    core::WriteFileAtomically(dir_ + "/status.txt", status + "\n");
  }
  // On the way out after a failure (the disk may be full): never replaces the
  // error being reported.
  void TrySetStatus(const std::string& status) noexcept {
    try {
      SetStatus(status);
    } catch (const std::exception& e) {
      if (log_) log_->error("could not record the status: {}", e.what());
    }
  }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
  void TakeDirectory();
  double WallSeconds() const {
    return counters_.wall_seconds +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  }

  RunRequest request_;
  TrainerConfig c_;
  std::string dir_;
  std::shared_ptr<spdlog::logger> log_;
  std::optional<OwnedDirectory> owned_;  // held from before the first write to the end
  std::string stale_status_;             // resume: a "running" left by a process that died

  grid::Network network_;
  agents::TrainingOptions options_;
  std::unique_ptr<agents::Training> training_;

  Counters counters_;
  std::vector<agents::TrainingDay> days_;
  std::int64_t last_checkpoint_day_ = 0;
  std::unique_ptr<Progress> progress_;
  core::AppendFile metrics_;
  core::AppendFile days_csv_;
  std::unique_ptr<TensorBoardWriter> tb_;  // tb/: a new event file per session (docs/RUN_DIRECTORY.md)
  std::chrono::steady_clock::time_point started_;
  grid::Scenario pending_scenario_;  // built by Prepare, moved into the environment by Setup
};

// Holds the directory (owned_directory.h): a new run replaces nothing
// unasked and nothing that is not vvc's. Every check comes before the first
// write: a refused run changes nothing.
void Run::TakeDirectory() {
  const OwnedDirectory::Mode mode = request_.resume      ? OwnedDirectory::Mode::kResume
                                    : request_.overwrite ? OwnedDirectory::Mode::kOverwrite
                                                         : OwnedDirectory::Mode::kNew;
  owned_.emplace(OwnedDirectory::Take(dir_, kRunKind, mode, "run directory"));
  // We hold the lock, so a "running" left there was a process that died.
  if (request_.resume && ReadStatusLine(dir_) == "running") stale_status_ = "running";
}

// Everything that can reject the user's input, before anything is written.
void Run::Prepare() {
  network_ = BuildNetwork(c_.network);
  pending_scenario_ = BuildScenario(c_.scenario, network_);
  grid::ValidateScenario(pending_scenario_, network_, "scenario");
  const grid::DaySplit split = grid::SplitDays(pending_scenario_, c_.scenario.train_days);
  options_ = TrainingOptionsOf(c_, split.train);
  if (agents::UsesReference(options_.method)) ReferenceRxScale(c_);
  options_.Validate();
}

void Run::Setup() {
  grid::Scenario scenario = std::move(pending_scenario_);
  const grid::DaySplit split = grid::SplitDays(scenario, c_.scenario.train_days);
  log_->info("network {}: {} buses, {} devices; scenario {} days ({} train, {} test)", network_.name,
             network_.BusCount(), network_.DeviceCount(), scenario.NumDays(), split.train.num_days,
             split.test.num_days);
  if (options_.test_nan_at_update > 0) {
    log_->warn("{}={} is set (a testing hook): update {} gets NaN rewards and the run will fail",
               kTestNanVariable, options_.test_nan_at_update, options_.test_nan_at_update);
    std::fprintf(stderr, "warning: %s=%lld is set (a testing hook): the run will fail at that update\n",
                 kTestNanVariable, static_cast<long long>(options_.test_nan_at_update));
  }

  // Reference actions (from the cache, or solved by its worker processes).
  std::optional<opf::ReferenceActions> reference;
  if (agents::UsesReference(options_.method)) {
    reference = BuildReferenceActions(c_, network_, scenario, ReferenceRxScale(c_), request_.quiet, *log_);
  }
  const BaselineTables baselines =
      BuildBaselines(c_, network_, scenario, reference ? &*reference : nullptr,
                     reference ? ReferenceRxScale(c_) : 0.0, request_.quiet, *log_);

  const grid::Environment env(network_, std::make_shared<const grid::Scenario>(std::move(scenario)), c_.env);
  training_ = std::make_unique<agents::Training>(env, reference ? &*reference : nullptr, options_,
                                                 baselines.Pointers());
  if (const agents::Learner* learner = training_->learner()) {
    log_->info("learner {}: state {}, action {}, hidden {}x{}, GEMM {}, BLAS {}", learner->name(),
               env.StateDim(), env.ActionDim(), options_.sac.actor_hidden.size(),
               options_.sac.actor_hidden.front(), learner->gemm(), core::BlasDescription());
    log_->info("{}", agents::GemmCheckMessage());
  }
}

void Run::OnRound(const agents::TrainingRound& round) {
  double critic = 0, actor = 0, alpha = 0;
  int critic_n = 0, actor_n = 0, alpha_n = 0;
  for (const auto& u : round.updates) {
    if (std::isfinite(u.critic_loss)) critic += u.critic_loss, ++critic_n;
    if (u.actor_updated && std::isfinite(u.actor_loss)) actor += u.actor_loss, ++actor_n;
    if (std::isfinite(u.alpha)) alpha += u.alpha, ++alpha_n;
  }
  for (const agents::TrainingStep& st : round.steps) {
    const grid::StepInfo &tr = st.train, &te = st.test;
    const std::int64_t step = counters_.metrics_rows;
    std::ostringstream row;
    row << step << ',' << step / grid::kStepsPerDay << ',' << Num(tr.reward) << ',' << Num(te.reward) << ','
        << Num(tr.loss_mw) << ',' << Num(te.loss_mw) << ',' << Num(tr.violation_pu) << ','
        << Num(te.violation_pu) << ',' << (tr.violated ? 1 : 0) << ',' << (te.violated ? 1 : 0) << ','
        << Num(tr.vmin_pu) << ',' << Num(tr.vmax_pu) << ',' << Num(te.vmin_pu) << ',' << Num(te.vmax_pu)
        << ',' << Num(critic_n ? critic / critic_n : NAN) << ',' << Num(actor_n ? actor / actor_n : NAN)
        << ',' << Num(alpha_n ? alpha / alpha_n : NAN) << ','
        << (round.updates.empty() ? "" : Num(round.update_ms)) << ',' << (tr.pf_ok() ? 1 : 0) << ','
        << (st.reference_fallback ? 1 : 0) << '\n';
    metrics_.Append(row.str());
    ++counters_.metrics_rows;
  }
  if (!round.updates.empty()) {  // the round's means (as the metrics.csv rows), step = updates so far
    const std::int64_t updates = training_->counters().updates;
    const double now = UnixSeconds();
    if (critic_n) tb_->Add("update/critic_loss", updates, critic / critic_n, now);
    if (actor_n) tb_->Add("update/actor_loss", updates, actor / actor_n, now);
    if (alpha_n) tb_->Add("update/alpha", updates, alpha / alpha_n, now);
  }
  if (!round.failure.empty()) return;  // the run ends; its last good checkpoint stays
  const std::int64_t day_count = static_cast<std::int64_t>(days_.size());
  if (c_.run.checkpoint_every_days > 0 && day_count - last_checkpoint_day_ >= c_.run.checkpoint_every_days) {
    WriteCheckpoint();
    last_checkpoint_day_ = day_count;
  }
  if (progress_) {
    const agents::TrainingDay* last = days_.empty() ? nullptr : &days_.back();
    char extra[96] = "";
    if (last) std::snprintf(extra, sizeof(extra), "day %d test reward %.3f", last->day, last->test_reward);
    progress_->Update(training_->counters().steps, extra);
  }
}

void Run::OnDay(const agents::TrainingDay& row) {
  days_.push_back(row);
  days_csv_.Append(DayCsv(row));
  days_csv_.Flush();
  metrics_.Flush();
  AddDayScalars(row);
  tb_->Flush();
  log_->info(
      "day {}: train reward {:.4f}, test reward {:.4f}, loss {:.4f} MW-step, violation rate {:.3f}/{:.3f}",
      row.day, row.train_reward, row.test_reward, row.loss_mw, row.violation_rate, row.test_violation_rate);
}

// tb/: each days.csv column but `day` (the step) as `day/<column>`; empty
// cells (non-finite values) are left out, as in the CSV.
void Run::AddDayScalars(const agents::TrainingDay& d) {
  const double now = UnixSeconds();
  for (const auto& [name, field] : kDayColumns) {
    if (std::isfinite(d.*field)) tb_->Add(std::string("day/") + name, d.day, d.*field, now);
  }
  tb_->Add("day/pf_failures", d.day, d.pf_failures, now);
}

void Run::WriteCheckpoint() {
  core::RecordWriter w;
  w.Bytes(kCheckpointMagic);
  w.I64(counters_.metrics_rows);
  w.F64(WallSeconds());
  w.I64(static_cast<std::int64_t>(days_.size()));
  const std::size_t state_at = w.BeginBytes();  // w.Bytes(training_->SaveState()), without the copies
  training_->SaveState(w);
  w.EndBytes(state_at);
  // The CSVs are on disk first: the checkpoint never counts rows that are not.
  metrics_.Sync();
  days_csv_.Sync();
  if (tb_) tb_->Flush();
  core::WriteFileAtomically(Path("checkpoint.bin"), w.bytes());
}

void Run::LoadCheckpoint() {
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
  counters_.metrics_rows = r.I64();
  counters_.wall_seconds = r.F64();
  const std::int64_t day_rows = r.I64();
  training_->LoadState(r.BytesView());
  r.ExpectEnd();

  // Cut the CSVs back to what the checkpoint counted, and reload the days.
  TruncateCsv(Path("metrics.csv"), counters_.metrics_rows, kMetricsHeader);
  TruncateCsv(Path("days.csv"), day_rows, kDaysHeader);
  std::istringstream in(core::ReadFile(Path("days.csv")));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    days_.push_back(ParseDayCsv(line, Path("days.csv")));
  }
  if (static_cast<std::int64_t>(days_.size()) != day_rows) {
    throw InputError(Path("days.csv") + ": holds fewer days than the checkpoint counted");
  }
  last_checkpoint_day_ = day_rows;
}

void Run::WriteSummary(const std::string& status, double wall_seconds) {
  const agents::TrainingCounters counted = training_->counters();
  const size_t n = days_.size();
  const size_t first = n > static_cast<size_t>(kFinalDays) ? n - kFinalDays : 0;
  std::ostringstream y;
  y.precision(10);
  y << "status: " << status << "\nalgorithm: " << agents::ToString(options_.method)
    << "\nfeeder: " << (c_.network.feeder.empty() ? c_.network.case_file : c_.network.feeder)
    << "\nlambda: " << options_.lambda << "\nseed: " << c_.run.seed << "\nsteps: " << counted.steps
    << "\ndays: " << n << "\nupdates: " << counted.updates << "\npf_failures: " << counted.pf_failures
    << "\nref_fallbacks: " << counted.ref_fallbacks << "\nwall_seconds: " << wall_seconds
    << "\nfinal_days: " << (n - first) << "\n"
    << ResultKeys(days_, first);
  core::WriteFileAtomically(Path("summary.yaml"), y.str());
}

std::string Run::Results() const {
  const size_t n = days_.size();
  const size_t first = n > static_cast<size_t>(kFinalDays) ? n - kFinalDays : 0;
  return ResultTable(std::string("this run (") + agents::ToString(options_.method) + ")", days_, first,
                     "the final " + std::to_string(n - first) + " days");
}

RunOutcome Run::Execute() {
  Prepare();
  if (request_.resume && !fs::exists(Path("checkpoint.bin"))) {
    throw InputError(dir_ + ": no checkpoint.bin to resume from");
  }
  TakeDirectory();
  started_ = std::chrono::steady_clock::now();
  auto sink = std::make_shared<AppendFileSink>(Path("log.txt"));
  log_ = std::make_shared<spdlog::logger>("run", sink);
  log_->set_pattern("%Y-%m-%d %H:%M:%S.%e %l %v");
  log_->flush_on(spdlog::level::info);
  log_->info("{} {} (config {})", request_.resume ? "resuming" : "starting", dir_, c_.source);
  if (!stale_status_.empty()) {
    std::fprintf(stderr, "note: %s was interrupted (status.txt said '%s', no process held it); resuming\n",
                 dir_.c_str(), stale_status_.c_str());
    log_->warn(
        "status.txt said '{}' but no process held the directory: the previous run was interrupted "
        "(killed or crashed); continuing from its last checkpoint",
        stale_status_);
  }

  if (!request_.resume) {
    core::WriteFileAtomically(Path("config.yaml"), ToYaml(c_));
    core::WriteFileAtomically(Path("metrics.csv"), kMetricsHeader);
    core::WriteFileAtomically(Path("days.csv"), kDaysHeader);
  }
  SetStatus("running");
  try {
    return Train();
  } catch (const InputError&) {
    TrySetStatus("failed: bad input (see log.txt)");
    throw;
  } catch (const std::exception& e) {
    log_->error("{}", e.what());
    TrySetStatus(std::string("failed: ") + e.what());
    throw;
  }
}

RunOutcome Run::Train() {
  Setup();
  if (request_.resume) {
    LoadCheckpoint();
    log_->info("resumed at step {} (day {})", training_->counters().steps, days_.size());
    // tb/: what a session that died wrote after its last checkpoint comes again.
    const std::int64_t days = static_cast<std::int64_t>(days_.size()),
                       updates = training_->counters().updates;
    DropEvents(
        dir_,
        [&](const std::string& tag, std::int64_t step) {
          return tag.rfind("day/", 0) == 0 ? step < days : step <= updates;
        },
        [this](const std::string& relative) { return owned_->Owns(relative); });
  }
  metrics_ = core::AppendFile(Path("metrics.csv"));
  days_csv_ = core::AppendFile(Path("days.csv"));
  owned_->ClaimDir("tb");
  tb_ = std::make_unique<TensorBoardWriter>(
      dir_, [this](const std::string& relative) { return owned_->Claim(relative); });
  if (!request_.quiet) {
    progress_ = std::make_unique<Progress>(options_.total_steps, c_.run.name, c_.run.log_every_steps);
  }

  // Stop signals are acted on between rounds: the round in progress finishes.
  int stop_signal = 0;
  const agents::TrainingResult result = training_->Run(this, [&stop_signal] {
    stop_signal = StopSignal();
    return stop_signal != 0;
  });
  const agents::TrainingCounters counted = training_->counters();
  const double wall = WallSeconds();
  metrics_.Flush();
  days_csv_.Flush();
  tb_->Flush();
  switch (result.status) {
    case agents::TrainingStatus::kFailed: {
      const std::string failure =
          result.message + (result.update_failed ? "; the last good checkpoint is kept" : "");
      log_->error("{}", failure);
      WriteSummary("failed", wall);
      SetStatus("failed: " + failure);
      std::fprintf(stderr, "\nerror: %s\n", failure.c_str());
      return RunOutcome::kFailed;
    }
    case agents::TrainingStatus::kStopped:
      // Mid-day is fine: the checkpoint holds the day in progress.
      WriteCheckpoint();
      WriteSummary("interrupted", wall);
      SetStatus("interrupted");
      log_->warn(
          "interrupted by signal {} at step {} (day {}): checkpoint written; continue with --resume {}",
          stop_signal, counted.steps, days_.size(), dir_);
      if (progress_) progress_->Finish("interrupted");
      return RunOutcome::kInterrupted;
    case agents::TrainingStatus::kDone:
      break;
  }
  if (progress_) progress_->Finish("");
  WriteCheckpoint();
  if (training_->learner() && c_.run.export_policy) {
    training_->ExportPolicy(Path("policy.pt"));
    log_->info("exported {}", Path("policy.pt"));
  }
  WriteSummary("done", wall);
  SetStatus("done");
  log_->info("done: {} steps, {} updates, {:.1f} s", counted.steps, counted.updates, wall);
  const std::string results = Results();
  log_->info("{}", results);
  if (!request_.quiet) std::printf("%s", results.c_str());
  return RunOutcome::kDone;
}

}  // namespace

RunOutcome RunTraining(const RunRequest& request) {
  Run run(request);
  return run.Execute();
}

void RunEvaluation(const EvaluateRequest& request) {
  const std::string policy_path = request.run_dir + "/policy.pt";
  TrainerConfig c = LoadRunConfig(request.run_dir, request.overrides);
  if (!agents::UsesLearner(c.training.method)) {
    throw InputError(request.run_dir + " is a " + agents::ToString(c.training.method) +
                     " run: it has no policy to evaluate (its results are the baseline columns)");
  }
  if (!fs::exists(policy_path)) {
    throw InputError(policy_path + ": no policy in the run (it has not finished, or ran with " +
                     "run.export_policy: false)");
  }
  std::error_code same_ec;
  if (fs::equivalent(request.run_dir, request.out_dir, same_ec)) {
    throw InputError("--evaluate " + request.run_dir + " --out " + request.out_dir +
                     ": the evaluation would replace the run's own files; give it a directory of its own");
  }
  const agents::ScriptedPolicy policy = agents::ScriptedPolicy::Load(policy_path);
  const grid::Network network = BuildNetwork(c.network);
  grid::Scenario scenario = BuildScenario(c.scenario, network);
  grid::ValidateScenario(scenario, network, "scenario");
  const grid::DaySplit split = grid::SplitDays(scenario, c.scenario.train_days);
  if (split.test.num_days < 1) {
    throw InputError(c.source +
                     ": scenario.test_days is 0: no days to evaluate on (--set scenario.test_days=N)");
  }
  // The policy normalises its input itself (Training::ExportPolicy): it takes
  // the environment's physical state.
  grid::EnvironmentOptions env_options = c.env;
  env_options.normalize_state = false;
  const grid::Environment env(network, std::make_shared<const grid::Scenario>(scenario), env_options);
  const std::string feeder = c.network.feeder.empty() ? c.network.case_file : c.network.feeder;
  if (env.StateDim() != policy.state_dim() || env.ActionDim() != policy.action_dim()) {
    throw InputError(policy_path + " takes " + std::to_string(policy.state_dim()) +
                     " state values and sets " + std::to_string(policy.action_dim()) + " devices; feeder " +
                     feeder + " has " + std::to_string(env.StateDim()) + " state values (3 x " +
                     std::to_string(env.BusCount()) + " buses + devices) and " +
                     std::to_string(env.ActionDim()) + " devices");
  }

  const OwnedDirectory owned =
      OwnedDirectory::Take(request.out_dir, kEvaluationKind,
                           request.overwrite ? OwnedDirectory::Mode::kOverwrite : OwnedDirectory::Mode::kNew,
                           "evaluation directory");
  const std::string out = request.out_dir + "/";
  auto log = std::make_shared<spdlog::logger>("evaluate", std::make_shared<AppendFileSink>(out + "log.txt"));
  log->set_pattern("%Y-%m-%d %H:%M:%S.%e %l %v");
  log->flush_on(spdlog::level::info);
  log->info("evaluating {} on {} days from day {} of {} (config {})", policy_path, split.test.num_days,
            split.test.first_day, feeder, c.source);
  const auto t0 = std::chrono::steady_clock::now();

  std::optional<opf::ReferenceActions> reference;
  if (policy.residual()) {
    reference = BuildReferenceActions(c, network, scenario, ReferenceModelRxScale(c), request.quiet, *log);
  }
  const BaselineTables baselines = BuildBaselines(c, network, scenario, reference ? &*reference : nullptr,
                                                  ReferenceModelRxScale(c), request.quiet, *log);
  std::optional<agents::ReferenceTable> table;
  if (reference)
    table = agents::ReferenceTable::FromOpf(*reference, env.action_low_mvar(), env.action_high_mvar());
  agents::EvaluationOptions o;
  o.days = split.test;
  o.baselines = baselines.Pointers();
  const std::vector<Day> days = agents::EvaluateDays(
      env,
      [&](const grid::Environment& e, double* q) {
        policy.Act(e.state().data(), table ? table->Row(e.step()) : nullptr, q);
      },
      o);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  core::WriteFileAtomically(out + "config.yaml", ToYaml(c));
  std::string csv = kDaysHeader;
  for (const Day& d : days) csv += DayCsv(d);
  core::WriteFileAtomically(out + "days.csv", csv);
  std::ostringstream y;
  y.precision(10);
  y << "status: done\nevaluation_of: " << request.run_dir << "\npolicy: " << policy_path
    << "\nalgorithm: " << agents::ToString(c.training.method) << "\nfeeder: " << feeder
    << "\nlambda: " << c.training.lambda << "\nseed: " << c.run.seed
    << "\nscenario_seed: " << c.scenario.options.seed << "\nfirst_day: " << split.test.first_day
    << "\ndays: " << days.size() << "\nwall_seconds: " << wall << "\nfinal_days: " << days.size() << "\n"
    << ResultKeys(days, 0);
  core::WriteFileAtomically(out + "summary.yaml", y.str());
  const std::string results = ResultTable(
      std::string("policy (") + agents::ToString(c.training.method) + ")", days, 0,
      std::to_string(days.size()) + " test days (scenario days " + std::to_string(split.test.first_day) +
          " to " + std::to_string(split.test.first_day + split.test.num_days - 1) + ")");
  log->info("{}", results);
  if (!request.quiet) std::printf("%s", results.c_str());
}

CachePlan PlanCaches(const TrainerConfig& c) {
  CachePlan plan;
  plan.network = BuildNetwork(c.network);
  plan.scenario = BuildScenario(c.scenario, plan.network);
  grid::ValidateScenario(plan.scenario, plan.network, "scenario");
  std::vector<double> scales;
  if (agents::UsesReference(c.training.method)) scales.push_back(ReferenceRxScale(c));
  if (c.run.baselines) {
    scales.push_back(1.0);
    if (HasReferenceModel(c)) scales.push_back(ReferenceModelRxScale(c));
  }
  for (double rx : scales) {
    bool seen = false;
    for (const auto& [label, o] : plan.caches) seen = seen || o.rx_scale == rx;
    if (!seen) plan.caches.emplace_back(CacheLabel(rx), CacheOptions(c, rx));
  }
  return plan;
}

TrainerConfig LoadRunConfig(const std::string& run_dir, const std::vector<std::string>& overrides) {
  if (!fs::exists(run_dir + "/config.yaml"))
    throw InputError(run_dir + ": not a run directory (no config.yaml)");
  YamlReader reader = YamlReader::FromFile(run_dir + "/config.yaml");
  for (const auto& o : overrides) reader.Override(o);
  return LoadTrainerConfig(reader);
}

TrainerConfig LoadResumeConfig(const std::string& run_dir, const std::vector<std::string>& overrides) {
  for (const std::string& o : overrides) {
    if (o.rfind("run.", 0) != 0) {
      throw InputError("override " + o + ": a resumed run takes only run.* keys (e.g. run.max_steps)");
    }
  }
  return LoadRunConfig(run_dir, overrides);
}

}  // namespace vvc::apps
