#include "run.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>

#include "binary_io.h"
#include "progress.h"
#include "stop_signals.h"
#include "sweep_index.h"
#include "vvc/agents/action_map.h"
#include "vvc/agents/learner.h"
#include "vvc/core/append_file.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/dir_lock.h"
#include "vvc/core/error.h"
#include "vvc/core/replay_buffer.h"
#include "vvc/core/rng.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/matpower.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/rollout.h"
#include "vvc/opf/reference_cache.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;
using core::InputError;

constexpr char kCheckpointMagic[] = "VVCCKPT1";
constexpr int kFinalDays = 50;  // the paper averages results over the final 50 days

// ---------------------------------------------------------------------------
// Building the pieces from the configuration.

grid::Network BuildNetwork(const NetworkConfig& c) {
  grid::Network net =
      c.case_file.empty() ? grid::BuiltinNetwork(c.feeder) : grid::ReadMatpowerCase(c.case_file);
  grid::DeviceOptions d;
  d.iber_p_max_mw = c.iber_p_max_mw;
  d.iber_q_max_mvar = c.iber_q_max_mvar;
  d.svc_q_min_mvar = c.svc_q_min_mvar;
  d.svc_q_max_mvar = c.svc_q_max_mvar;
  d.q_limit = c.q_limit == "capability" ? grid::QLimitMode::kCapability : grid::QLimitMode::kBox;
  d.iber_s_rating_mva = c.iber_s_rating_mva;
  std::vector<int> ibers = c.iber_buses, svcs = c.svc_buses;
  if (ibers.empty() && svcs.empty()) {
    const grid::DevicePlacement p = grid::PaperPlacement(c.feeder);
    ibers = p.iber_buses;
    svcs = p.svc_buses;
  }
  grid::PlaceDevices(net, ibers, svcs, d);
  if (net.DeviceCount() == 0)
    throw InputError("network.iber_buses / network.svc_buses: no devices to control");
  return net;
}

grid::Scenario BuildScenario(const ScenarioConfig& c, const grid::Network& net) {
  grid::ScenarioOptions o;
  o.num_days = c.train_days + c.test_days;
  o.noise_low = 1.0 - c.noise;
  o.noise_high = 1.0 + c.noise;
  o.seed = c.seed;
  o.seasonal_load_amplitude = c.seasonal_amplitude;
  o.cloudiness = c.cloudiness;
  if (c.source == "builtin") return grid::BuiltinScenario(net, o);
  grid::Profiles profiles =
      c.source == "npy" ? grid::ReadProfilesNpy(c.load_file, c.gen_file, net)
                        : grid::ReadProfilesCsv(c.load_file, c.csv_load_columns, c.csv_gen_columns, net);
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

std::string DefaultCacheDir() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg != nullptr && *xdg != '\0') return std::string(xdg) + "/vvc/refcache";
  const char* home = std::getenv("HOME");
  if (home != nullptr && *home != '\0') return std::string(home) + "/.cache/vvc/refcache";
  return "/tmp/vvc-refcache";
}

// The reference model's R/X factor: 1 for MBO (the accurate model).
double ReferenceRxScale(const TrainerConfig& c) {
  if (c.algorithm.name == Algorithm::kMbo) return 1.0;
  if (c.algorithm.rx_scale > 0.0) return c.algorithm.rx_scale;
  if (!c.network.case_file.empty()) {
    throw InputError(c.source + ": algorithm.rx_scale: required for a network.case_file (no default)");
  }
  return opf::DefaultRxScale(c.network.feeder);
}

std::shared_ptr<grid::ReferenceActions> BuildReferenceActions(const TrainerConfig& c,
                                                              const grid::Network& net,
                                                              const grid::Scenario& scenario, bool quiet,
                                                              spdlog::logger& log) {
  opf::ReferenceCacheOptions o;
  o.rx_scale = ReferenceRxScale(c);
  o.opf.mode = opf::ParseVoltageMode(c.algorithm.opf_mode, "algorithm.opf_mode");
  o.opf.cv = c.env.cv;
  o.opf.vmin_pu = c.env.v_min_pu;
  o.opf.vmax_pu = c.env.v_max_pu;
  o.jobs = c.algorithm.cache_jobs;
  o.cache_dir = c.algorithm.cache_dir.empty() ? DefaultCacheDir() : c.algorithm.cache_dir;
  std::unique_ptr<Progress> bar;
  if (!quiet) {
    bar = std::make_unique<Progress>(scenario.num_steps, "reference OPF", scenario.num_steps / 10 + 1);
    o.progress = [&bar](int done, int /*total*/) { bar->Update(done, ""); };
  }
  const auto t0 = std::chrono::steady_clock::now();
  const opf::ReferenceActions ref = opf::LoadOrComputeReferenceActions(net, scenario, o);
  if (bar) bar->Finish("");
  log.info("reference actions: {} steps x {} devices, rx_scale {}, {} ({:.1f} s), {} failed steps",
           ref.num_steps, ref.num_devices, o.rx_scale, ref.cache_note,
           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), ref.failed_steps);
  auto table = std::make_shared<grid::ReferenceActions>();
  table->num_steps = ref.num_steps;
  table->num_devices = ref.num_devices;
  table->q_mvar = ref.q_mvar;
  table->ok.resize(ref.num_steps);
  for (int t = 0; t < ref.num_steps; ++t) table->ok[t] = ref.status[t] == opf::OpfStatus::kOptimal ? 1 : 0;
  return table;
}

agents::ActionMapKind MapKind(Algorithm a) {
  switch (a) {
    case Algorithm::kWmSac:
    case Algorithm::kWmTd3:
      return agents::ActionMapKind::kResidual;
    case Algorithm::kWmSacW:
      return agents::ActionMapKind::kResidualWide;
    default:
      return agents::ActionMapKind::kLinear;
  }
}

// The options SacOptions and Td3Options share.
template <typename Options>
Options CommonLearnerOptions(const TrainerConfig& c, int state_dim, int action_dim) {
  const AgentConfig& g = c.agent;
  Options o;
  o.state_dim = state_dim;
  o.action_dim = action_dim;
  o.actor_hidden = o.critic_hidden = g.hidden;
  o.batch_size = g.batch_size;
  o.actor_lr = g.actor_lr;
  o.critic_lr = g.critic_lr;
  o.gamma = g.gamma;
  o.tau = g.tau;
  o.seed = c.run.seed;
  o.threads = g.threads;
  o.gemm = agents::ParseGemmBackend(g.gemm);
  return o;
}

std::unique_ptr<agents::Learner> BuildLearner(const TrainerConfig& c, int state_dim, int action_dim) {
  if (IsTd3(c.algorithm.name)) {
    auto o = CommonLearnerOptions<agents::Td3Options>(c, state_dim, action_dim);
    o.policy_delay = c.agent.td3_policy_delay;
    o.exploration_noise = c.agent.td3_exploration_noise;
    return agents::MakeTd3(o);
  }
  auto o = CommonLearnerOptions<agents::SacOptions>(c, state_dim, action_dim);
  o.alpha_lr = c.agent.alpha_lr;
  o.initial_alpha = c.agent.initial_alpha;
  return agents::MakeSac(o);
}

// The state normalisation of the environment (environment.h) as the
// exported policy's input transform, so policy.pt takes physical states.
agents::StateTransform ExportTransform(const grid::Environment& env, const EnvConfig& c) {
  agents::StateTransform t;
  if (!c.normalize_state) return t;
  const int n = env.BusCount();
  const int m = env.ActionDim();
  t.shift.assign(3 * n + m, 0.0);
  t.scale.assign(3 * n + m, c.state_power_scale_mva);
  for (int i = 0; i < n; ++i) {
    t.shift[2 * n + i] = 1.0;
    t.scale[2 * n + i] = 0.05;
  }
  for (int d = 0; d < m; ++d) {
    const double s = std::max(std::fabs(env.action_map().lo()[d]), std::fabs(env.action_map().hi()[d]));
    t.scale[3 * n + d] = s > 0.0 ? s : 1.0;
  }
  return t;
}

// ---------------------------------------------------------------------------
// The policy as the rollout workers see it.

class TrainerPolicy : public grid::ActionSource {
 public:
  TrainerPolicy(agents::Learner* learner, const agents::ActionMap* map, int initial_random_steps)
      : learner_(learner), map_(map), initial_random_steps_(initial_random_steps) {}

  // Steps taken before the current round (decides random vs learned actions).
  void set_steps_done(std::int64_t steps) { steps_done_ = steps; }

  void Act(const grid::ActInput& in, grid::ActOutput& out, core::Rng& rng) override {
    const int m = in.action_map->size();
    if (learner_ == nullptr) {  // MBO / WMBO: the OPF's action itself
      in.action_map->Clip(in.reference_mvar, out.applied_mvar);
      in.action_map->MvarToPre(out.applied_mvar, out.stored_action);
      out.evaluate = false;
      return;
    }
    if (steps_done_ < initial_random_steps_) {
      for (int d = 0; d < m; ++d) out.stored_action[d] = rng.Uniform(-1.0, 1.0);
    } else {
      learner_->Act(1, in.state, /*deterministic=*/false, out.stored_action);
    }
    map_->Map(out.stored_action, in.reference_mvar, out.applied_mvar);
    deterministic_.resize(m);
    learner_->Act(1, in.state, /*deterministic=*/true, deterministic_.data());
    map_->Map(deterministic_.data(), in.reference_mvar, out.eval_mvar);
    out.evaluate = true;
  }

 private:
  agents::Learner* learner_;
  const agents::ActionMap* map_;
  std::int64_t initial_random_steps_;
  std::int64_t steps_done_ = 0;
  std::vector<double> deterministic_;
};

// ---------------------------------------------------------------------------
// Metrics.

struct DayRow {
  int day = 0;
  double train_reward = 0, test_reward = 0, loss_mw = 0, test_loss_mw = 0;
  double violation_rate = 0, test_violation_rate = 0;
  double vmin = 0, vmax = 0, test_vmin = 0, test_vmax = 0;
  double critic_loss = NAN, actor_loss = NAN, alpha = NAN;
  int pf_failures = 0;
};

// Accumulates one day's steps.
struct DayAccumulator {
  int steps = 0, violated = 0, test_violated = 0, pf_failures = 0;
  double train_reward = 0, test_reward = 0, loss = 0, test_loss = 0;
  double vmin = INFINITY, vmax = -INFINITY, test_vmin = INFINITY, test_vmax = -INFINITY;
  double critic = 0, actor = 0, alpha = 0;
  int critic_n = 0, actor_n = 0, alpha_n = 0;

  void Serialize(BinaryWriter& w) const {
    for (int v : {steps, violated, test_violated, pf_failures, critic_n, actor_n, alpha_n}) w.I64(v);
    for (double v :
         {train_reward, test_reward, loss, test_loss, vmin, vmax, test_vmin, test_vmax, critic, actor, alpha})
      w.F64(v);
  }
  void Deserialize(BinaryReader& r) {
    for (int* v : {&steps, &violated, &test_violated, &pf_failures, &critic_n, &actor_n, &alpha_n})
      *v = static_cast<int>(r.I64());
    for (double* v : {&train_reward, &test_reward, &loss, &test_loss, &vmin, &vmax, &test_vmin, &test_vmax,
                      &critic, &actor, &alpha})
      *v = r.F64();
  }
  DayRow Row(int day) const {
    DayRow d;
    d.day = day;
    d.train_reward = train_reward;
    d.test_reward = test_reward;
    d.loss_mw = loss;
    d.test_loss_mw = test_loss;
    d.violation_rate = steps ? static_cast<double>(violated) / steps : 0.0;
    d.test_violation_rate = steps ? static_cast<double>(test_violated) / steps : 0.0;
    d.vmin = vmin;
    d.vmax = vmax;
    d.test_vmin = test_vmin;
    d.test_vmax = test_vmax;
    d.critic_loss = critic_n ? critic / critic_n : NAN;
    d.actor_loss = actor_n ? actor / actor_n : NAN;
    d.alpha = alpha_n ? alpha / alpha_n : NAN;
    d.pf_failures = pf_failures;
    return d;
  }
};

std::string Num(double v) {
  if (!std::isfinite(v)) return "";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.9g", v);
  return buffer;
}

const char kMetricsHeader[] =
    "step,day,train_reward,test_reward,loss_mw,test_loss_mw,violation,test_violation,violated,test_violated,"
    "vmin,vmax,test_vmin,test_vmax,critic_loss,actor_loss,alpha,update_ms,pf_ok,ref_fallback\n";
const char kDaysHeader[] =
    "day,train_reward,test_reward,loss_mw,test_loss_mw,violation_rate,test_violation_rate,vmin,vmax,test_"
    "vmin,"
    "test_vmax,critic_loss,actor_loss,alpha,pf_failures\n";

std::string DayCsv(const DayRow& d) {
  std::ostringstream s;
  s << d.day << ',' << Num(d.train_reward) << ',' << Num(d.test_reward) << ',' << Num(d.loss_mw) << ','
    << Num(d.test_loss_mw) << ',' << Num(d.violation_rate) << ',' << Num(d.test_violation_rate) << ','
    << Num(d.vmin) << ',' << Num(d.vmax) << ',' << Num(d.test_vmin) << ',' << Num(d.test_vmax) << ','
    << Num(d.critic_loss) << ',' << Num(d.actor_loss) << ',' << Num(d.alpha) << ',' << d.pf_failures << '\n';
  return s.str();
}

// Keeps the header and the first `rows` data rows of a CSV file (atomically):
// rows written after the checkpoint are dropped. A file holding fewer rows than
// the checkpoint counted has lost data, which is an error.
void TruncateCsv(const std::string& path, std::int64_t rows, const char* header) {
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

struct Counters {
  std::int64_t steps = 0;         // environment steps done
  std::int64_t metrics_rows = 0;  // rows in metrics.csv
  std::int64_t updates = 0;
  std::int64_t pf_failures = 0;
  std::int64_t ref_fallbacks = 0;
  double wall_seconds = 0.0;  // of previous sessions (resume)
};

class Run {
 public:
  explicit Run(const RunRequest& request) : request_(request), c_(request.config), dir_(request.out_dir) {}

  RunOutcome Execute();

 private:
  void Prepare();
  void Setup();
  RunOutcome Train();
  void WriteCheckpoint();
  void LoadCheckpoint();
  void RecordStep(const grid::StepRecord& record, const std::vector<agents::UpdateStats>& updates,
                  double update_ms);
  void EndDay();
  void WriteSummary(const std::string& status, double wall_seconds);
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

  RunRequest request_;
  TrainerConfig c_;
  std::string dir_;
  std::shared_ptr<spdlog::logger> log_;
  std::optional<core::DirectoryLock> lock_;  // held from before the first write to the end
  std::string stale_status_;                 // resume: a "running" left by a process that died

  grid::Network network_;
  std::shared_ptr<const grid::Scenario> scenario_;
  std::unique_ptr<grid::Environment> env_;
  std::unique_ptr<agents::ActionMap> map_;
  std::unique_ptr<agents::Learner> learner_;
  std::unique_ptr<core::ReplayBuffer> buffer_;
  std::unique_ptr<TrainerPolicy> policy_;
  std::unique_ptr<grid::RolloutPool> pool_;
  core::Rng sample_rng_;

  Counters counters_;
  DayAccumulator day_;
  std::vector<DayRow> days_;
  core::AppendFile metrics_;
  core::AppendFile days_csv_;
  std::chrono::steady_clock::time_point started_;
  grid::Scenario pending_scenario_;  // built by Prepare, moved into scenario_ by Setup
};

// The files of a run directory (docs/RUN_DIRECTORY.md) besides the lock:
// what --overwrite removes, and what makes a directory "hold a run".
const char* const kRunFiles[] = {"config.yaml", "log.txt",        "metrics.csv", "days.csv", "summary.yaml",
                                 "status.txt",  "checkpoint.bin", "policy.pt",   nullptr};

// Holds the directory, then makes sure a new run replaces nothing unasked.
// Both checks come before the first write: a refused run changes nothing.
void Run::TakeDirectory() {
  lock_ = core::DirectoryLock::Acquire(dir_, "run directory");
  // Temporary files of atomic writes cut short by a kill (core::WriteFileAtomically's
  // "<file>.tmp.<pid>"): with the lock held, no live process owns them.
  for (const auto& entry : fs::directory_iterator(dir_)) {
    const std::string name = entry.path().filename().string();
    const size_t tmp = name.find(".tmp.");
    if (tmp == std::string::npos) continue;
    for (const char* const* f = kRunFiles; *f; ++f) {
      if (name.compare(0, tmp, *f) == 0) fs::remove(entry.path());
    }
  }
  const std::string status = ReadStatusLine(dir_);
  if (request_.resume) {
    if (status == "running") stale_status_ = status;  // we hold the lock, so nobody else runs it
    return;
  }
  std::vector<std::string> present;
  for (const char* const* f = kRunFiles; *f; ++f) {
    if (fs::exists(Path(*f))) present.push_back(*f);
  }
  if (present.empty()) return;
  if (!request_.overwrite) {
    const std::string said =
        status == "running" ? status + ", but no process holds it: it was interrupted" : status;
    throw InputError(dir_ + " already holds a run" + (said.empty() ? "" : " (status: " + said + ")") +
                     "; continue it with --resume " + dir_ + ", or replace it with --overwrite");
  }
  for (const std::string& f : present) fs::remove(Path(f));
}

// Everything that can reject the user's input, before anything is written.
void Run::Prepare() {
  network_ = BuildNetwork(c_.network);
  pending_scenario_ = BuildScenario(c_.scenario, network_);
  grid::ValidateScenario(pending_scenario_, network_, "scenario");
  grid::SplitDays(pending_scenario_, c_.scenario.train_days);
  if (UsesReference(c_.algorithm.name)) ReferenceRxScale(c_);
  if (UsesLearner(c_.algorithm.name)) BuildLearner(c_, 1, 1);  // validates the agent options
}

void Run::Setup() {
  grid::Scenario scenario = std::move(pending_scenario_);
  const grid::DaySplit split = grid::SplitDays(scenario, c_.scenario.train_days);
  log_->info("network {}: {} buses, {} devices; scenario {} days ({} train, {} test)", network_.name,
             network_.BusCount(), network_.DeviceCount(), scenario.NumDays(), split.train.num_days,
             split.test.num_days);

  // Reference actions first: the cache may fork worker processes, which must
  // happen before any thread (rollout pool, LibTorch) exists.
  std::shared_ptr<grid::ReferenceActions> reference;
  if (UsesReference(c_.algorithm.name)) {
    reference = BuildReferenceActions(c_, network_, scenario, request_.quiet, *log_);
  }
  scenario_ = std::make_shared<const grid::Scenario>(std::move(scenario));

  grid::EnvironmentOptions eo;
  eo.cv = c_.env.cv;
  eo.v_min_pu = c_.env.v_min_pu;
  eo.v_max_pu = c_.env.v_max_pu;
  eo.normalize_state = c_.env.normalize_state;
  eo.state_power_scale_mva = c_.env.state_power_scale_mva;
  env_ = std::make_unique<grid::Environment>(network_, scenario_, eo);
  if (reference) env_->SetReferenceActions(reference);

  agents::ActionMapOptions mo;
  mo.kind = MapKind(c_.algorithm.name);
  mo.lambda = c_.algorithm.lambda;
  map_ = std::make_unique<agents::ActionMap>(env_->action_map().lo(), env_->action_map().hi(), mo);
  if (UsesLearner(c_.algorithm.name)) {
    learner_ = BuildLearner(c_, env_->StateDim(), env_->ActionDim());
    log_->info("learner {}: state {}, action {}, hidden {}x{}, GEMM {}, BLAS {}", learner_->name(),
               env_->StateDim(), env_->ActionDim(), c_.agent.hidden.size(), c_.agent.hidden.front(),
               learner_->gemm(), agents::BlasDescription());
    log_->info("{}", agents::GemmCheckMessage());
  }
  core::ReplayBufferOptions bo;
  bo.capacity = c_.agent.buffer_size;
  bo.obs_dim = env_->StateDim();
  bo.action_dim = env_->ActionDim();
  buffer_ = std::make_unique<core::ReplayBuffer>(bo);
  policy_ = std::make_unique<TrainerPolicy>(learner_.get(), map_.get(), c_.agent.initial_random_steps);

  grid::RolloutOptions ro;
  ro.num_envs = c_.workers.count;
  ro.num_threads = c_.workers.threads;
  ro.base_seed = c_.run.seed;
  ro.days = split.train;
  pool_ = std::make_unique<grid::RolloutPool>(*env_, *policy_, *buffer_, ro);
  // The learner's batches: its own stream, seeded from the run seed.
  sample_rng_ = core::Rng(c_.run.seed, /*stream=*/7);
}

void Run::RecordStep(const grid::StepRecord& rec, const std::vector<agents::UpdateStats>& updates,
                     double update_ms) {
  const grid::StepInfo& tr = rec.info;
  const grid::StepInfo& te = rec.evaluated ? rec.eval : rec.info;
  double critic = 0, actor = 0, alpha = 0;
  int critic_n = 0, actor_n = 0, alpha_n = 0;
  for (const auto& u : updates) {
    if (std::isfinite(u.critic_loss)) critic += u.critic_loss, ++critic_n;
    if (u.actor_updated && std::isfinite(u.actor_loss)) actor += u.actor_loss, ++actor_n;
    if (std::isfinite(u.alpha)) alpha += u.alpha, ++alpha_n;
  }
  const bool fallback = pool_->env(rec.env_id).ReferenceFallback(tr.step) && UsesReference(c_.algorithm.name);
  const std::int64_t step = counters_.metrics_rows;
  std::ostringstream row;
  row << step << ',' << step / grid::kStepsPerDay << ',' << Num(tr.reward) << ',' << Num(te.reward) << ','
      << Num(tr.loss_mw) << ',' << Num(te.loss_mw) << ',' << Num(tr.violation_pu) << ','
      << Num(te.violation_pu) << ',' << (tr.violated ? 1 : 0) << ',' << (te.violated ? 1 : 0) << ','
      << Num(tr.vmin_pu) << ',' << Num(tr.vmax_pu) << ',' << Num(te.vmin_pu) << ',' << Num(te.vmax_pu) << ','
      << Num(critic_n ? critic / critic_n : NAN) << ',' << Num(actor_n ? actor / actor_n : NAN) << ','
      << Num(alpha_n ? alpha / alpha_n : NAN) << ',' << (updates.empty() ? "" : Num(update_ms)) << ','
      << (tr.pf_ok() ? 1 : 0) << ',' << (fallback ? 1 : 0) << '\n';
  metrics_.Append(row.str());
  ++counters_.metrics_rows;
  if (!tr.pf_ok()) ++counters_.pf_failures;
  if (fallback) ++counters_.ref_fallbacks;

  DayAccumulator& d = day_;
  ++d.steps;
  d.train_reward += tr.reward;
  d.test_reward += te.reward;
  d.loss += tr.loss_mw;
  d.test_loss += te.loss_mw;
  d.violated += tr.violated ? 1 : 0;
  d.test_violated += te.violated ? 1 : 0;
  d.pf_failures += tr.pf_ok() ? 0 : 1;
  d.vmin = std::min(d.vmin, tr.vmin_pu);
  d.vmax = std::max(d.vmax, tr.vmax_pu);
  d.test_vmin = std::min(d.test_vmin, te.vmin_pu);
  d.test_vmax = std::max(d.test_vmax, te.vmax_pu);
  d.critic += critic;
  d.critic_n += critic_n;
  d.actor += actor;
  d.actor_n += actor_n;
  d.alpha += alpha;
  d.alpha_n += alpha_n;
  if (d.steps == grid::kStepsPerDay) EndDay();
}

void Run::EndDay() {
  const DayRow row = day_.Row(static_cast<int>(days_.size()));
  days_.push_back(row);
  days_csv_.Append(DayCsv(row));
  days_csv_.Flush();
  metrics_.Flush();
  day_ = DayAccumulator{};
  log_->info(
      "day {}: train reward {:.4f}, test reward {:.4f}, loss {:.4f} MW-step, violation rate {:.3f}/{:.3f}",
      row.day, row.train_reward, row.test_reward, row.loss_mw, row.violation_rate, row.test_violation_rate);
}

void Run::WriteCheckpoint() {
  BinaryWriter w;
  w.Bytes(kCheckpointMagic);
  w.I64(counters_.steps);
  w.I64(counters_.metrics_rows);
  w.I64(counters_.updates);
  w.I64(counters_.pf_failures);
  w.I64(counters_.ref_fallbacks);
  w.F64(counters_.wall_seconds +
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
  day_.Serialize(w);
  w.I64(static_cast<std::int64_t>(days_.size()));
  const core::Rng::State rng = sample_rng_.GetState();
  for (std::uint64_t word : rng) w.U64(word);
  w.Bytes(learner_ ? learner_->SaveState() : std::string());
  const core::ReplayBuffer::Snapshot snap = buffer_->Export();
  w.I64(snap.capacity);
  w.I64(snap.obs_dim);
  w.I64(snap.action_dim);
  w.U64(snap.next_ticket);
  w.Vector(snap.sequence);
  w.Vector(snap.obs);
  w.Vector(snap.action);
  w.Vector(snap.reward);
  w.Vector(snap.next_obs);
  w.Vector(snap.done);
  w.Bytes(pool_->SaveState());
  // The CSVs are on disk first: the checkpoint never counts rows that are not.
  metrics_.Sync();
  days_csv_.Sync();
  core::WriteFileAtomically(Path("checkpoint.bin"), w.str());
}

void Run::LoadCheckpoint() {
  const std::string path = Path("checkpoint.bin");
  const std::string bytes = core::ReadFile(path);
  BinaryReader r(bytes, path);
  if (r.Bytes() != kCheckpointMagic) throw InputError(path + ": not a vvc checkpoint");
  counters_.steps = r.I64();
  counters_.metrics_rows = r.I64();
  counters_.updates = r.I64();
  counters_.pf_failures = r.I64();
  counters_.ref_fallbacks = r.I64();
  counters_.wall_seconds = r.F64();
  day_.Deserialize(r);
  const std::int64_t day_rows = r.I64();
  core::Rng::State rng;
  for (std::uint64_t& word : rng) word = r.U64();
  sample_rng_.SetState(rng);
  const std::string learner_state = r.Bytes();
  if (learner_) learner_->LoadState(learner_state);
  core::ReplayBuffer::Snapshot snap;
  snap.capacity = r.I64();
  snap.obs_dim = static_cast<int>(r.I64());
  snap.action_dim = static_cast<int>(r.I64());
  snap.next_ticket = r.U64();
  snap.sequence = r.Vector<std::uint64_t>();
  snap.obs = r.Vector<float>();
  snap.action = r.Vector<float>();
  snap.reward = r.Vector<float>();
  snap.next_obs = r.Vector<float>();
  snap.done = r.Vector<float>();
  buffer_->Import(snap);
  pool_->LoadState(r.Bytes());
  if (!r.AtEnd()) throw InputError(path + ": trailing bytes (corrupt checkpoint)");

  // Cut the CSVs back to what the checkpoint counted, and reload the days.
  TruncateCsv(Path("metrics.csv"), counters_.metrics_rows, kMetricsHeader);
  TruncateCsv(Path("days.csv"), day_rows, kDaysHeader);
  std::istringstream in(core::ReadFile(Path("days.csv")));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) v.push_back(cell.empty() ? NAN : std::stod(cell));
    if (v.size() < 15) throw InputError(Path("days.csv") + ": malformed row '" + line + "'");
    DayRow d;
    d.day = static_cast<int>(v[0]);
    d.train_reward = v[1];
    d.test_reward = v[2];
    d.loss_mw = v[3];
    d.test_loss_mw = v[4];
    d.violation_rate = v[5];
    d.test_violation_rate = v[6];
    d.vmin = v[7];
    d.vmax = v[8];
    d.test_vmin = v[9];
    d.test_vmax = v[10];
    d.critic_loss = v[11];
    d.actor_loss = v[12];
    d.alpha = v[13];
    d.pf_failures = static_cast<int>(v[14]);
    days_.push_back(d);
  }
  if (static_cast<std::int64_t>(days_.size()) != day_rows) {
    throw InputError(Path("days.csv") + ": holds fewer days than the checkpoint counted");
  }
}

void Run::WriteSummary(const std::string& status, double wall_seconds) {
  const int n = static_cast<int>(days_.size());
  const int first = std::max(0, n - kFinalDays);
  auto mean = [&](double DayRow::*field) {
    double s = 0;
    int k = 0;
    for (int i = first; i < n; ++i) {
      if (std::isfinite(days_[i].*field)) s += days_[i].*field, ++k;
    }
    return k ? s / k : NAN;
  };
  std::ostringstream y;
  y.precision(10);
  y << "status: " << status << "\nalgorithm: " << ToString(c_.algorithm.name)
    << "\nfeeder: " << (c_.network.feeder.empty() ? c_.network.case_file : c_.network.feeder)
    << "\nlambda: " << c_.algorithm.lambda << "\nseed: " << c_.run.seed << "\nsteps: " << counters_.steps
    << "\ndays: " << n << "\nupdates: " << counters_.updates << "\npf_failures: " << counters_.pf_failures
    << "\nref_fallbacks: " << counters_.ref_fallbacks << "\nwall_seconds: " << wall_seconds
    << "\nfinal_days: " << (n - first);
  const std::pair<const char*, double DayRow::*> fields[] = {
      {"final_train_reward", &DayRow::train_reward},
      {"final_test_reward", &DayRow::test_reward},
      {"final_critic_loss", &DayRow::critic_loss},
      {"final_loss_mw", &DayRow::loss_mw},
      {"final_test_loss_mw", &DayRow::test_loss_mw},
      {"final_violation_rate", &DayRow::violation_rate},
      {"final_test_violation_rate", &DayRow::test_violation_rate}};
  for (const auto& [key, field] : fields) {
    const double v = mean(field);
    y << "\n" << key << ": " << (std::isfinite(v) ? Num(v) : std::string(".nan"));
  }
  y << "\n";
  core::WriteFileAtomically(Path("summary.yaml"), y.str());
}

RunOutcome Run::Execute() {
  Prepare();
  if (request_.resume && !fs::exists(Path("checkpoint.bin"))) {
    throw InputError(dir_ + ": no checkpoint.bin to resume from");
  }
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec || !fs::is_directory(dir_)) {
    throw core::IoError("cannot create the run directory " + dir_ + ": " +
                        (ec ? ec.message() : "not a directory"));
  }
  if (::access(dir_.c_str(), W_OK) != 0)
    throw core::IoError("the run directory " + dir_ + " is not writable");
  TakeDirectory();
  started_ = std::chrono::steady_clock::now();
  auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(Path("log.txt"), /*truncate=*/false);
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
    fs::remove(Path("checkpoint.bin"));
    fs::remove(Path("summary.yaml"));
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
    log_->info("resumed at step {} (day {})", counters_.steps, days_.size());
  }
  metrics_ = core::AppendFile(Path("metrics.csv"));
  days_csv_ = core::AppendFile(Path("days.csv"));

  const std::int64_t total = c_.TotalSteps();
  const int envs = pool_->num_envs();
  Progress progress(total, c_.run.name, c_.run.log_every_steps);
  std::vector<grid::StepRecord> records;
  std::vector<agents::UpdateStats> updates;
  const int batch = c_.agent.batch_size;
  std::vector<float> obs(static_cast<size_t>(batch) * env_->StateDim()),
      act(static_cast<size_t>(batch) * env_->ActionDim()), rew(batch), next_obs(obs.size()), done(batch);
  std::string failure;
  std::int64_t last_checkpoint_day = static_cast<std::int64_t>(days_.size());

  int stop_signal = 0;
  while (counters_.steps < total && failure.empty() && stop_signal == 0) {
    policy_->set_steps_done(counters_.steps);
    const grid::RolloutResult rr = pool_->RunRound(std::chrono::minutes(10), &records);
    if (!rr.ok()) {
      failure = "rollout failed: " + (rr.error.empty() ? std::string(core::ToString(rr.wait)) : rr.error);
      break;
    }
    counters_.steps += envs;
    // The paper's algorithm: after each environment step, N updates.
    updates.clear();
    double update_ms = 0.0;
    if (learner_ && counters_.steps >= c_.agent.initial_random_steps && buffer_->size() >= batch) {
      for (int u = 0; u < c_.agent.updates_per_step * envs; ++u) {
        core::BatchOut out{obs.data(), act.data(), rew.data(), next_obs.data(), done.data(), nullptr};
        buffer_->Sample(batch, sample_rng_, out);
        if (c_.run.fault_nan_at_update > 0 && counters_.updates + 1 == c_.run.fault_nan_at_update) {
          std::fill(rew.begin(), rew.end(), std::numeric_limits<float>::quiet_NaN());
        }
        agents::TransitionBatch<float> b{batch,      obs.data(),      act.data(),
                                         rew.data(), next_obs.data(), done.data()};
        const agents::UpdateStats stats = learner_->Update(b);
        ++counters_.updates;
        update_ms += stats.seconds * 1000.0;
        if (!stats.ok()) {
          failure = std::string("training stopped: ") + agents::ToString(stats.status) + ": " +
                    stats.message + " (update " + std::to_string(counters_.updates) + ", step " +
                    std::to_string(counters_.steps) + "); the last good checkpoint is kept";
          break;
        }
        updates.push_back(stats);
      }
    }
    for (const grid::StepRecord& rec : records) RecordStep(rec, updates, update_ms);
    if (!failure.empty()) break;
    const std::int64_t day_count = static_cast<std::int64_t>(days_.size());
    if (c_.run.checkpoint_every_days > 0 && day_count - last_checkpoint_day >= c_.run.checkpoint_every_days) {
      WriteCheckpoint();
      last_checkpoint_day = day_count;
    }
    if (!request_.quiet) {
      const DayRow* last = days_.empty() ? nullptr : &days_.back();
      char extra[96] = "";
      if (last) std::snprintf(extra, sizeof(extra), "day %d test reward %.3f", last->day, last->test_reward);
      progress.Update(counters_.steps, extra);
    }
    stop_signal = StopSignal();  // acted on between steps: the step in progress finishes
  }
  const double wall = counters_.wall_seconds +
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  metrics_.Flush();
  days_csv_.Flush();
  if (!failure.empty()) {
    log_->error("{}", failure);
    WriteSummary("failed", wall);
    SetStatus("failed: " + failure);
    std::fprintf(stderr, "\nerror: %s\n", failure.c_str());
    pool_->Close();
    return RunOutcome::kFailed;
  }
  if (stop_signal != 0 && counters_.steps < total) {
    // Mid-day is fine: the checkpoint holds the day's accumulator.
    WriteCheckpoint();
    WriteSummary("interrupted", wall);
    SetStatus("interrupted");
    log_->warn("interrupted by signal {} at step {} (day {}): checkpoint written; continue with --resume {}",
               stop_signal, counters_.steps, days_.size(), dir_);
    if (!request_.quiet) progress.Finish("interrupted");
    pool_->Close();
    return RunOutcome::kInterrupted;
  }
  if (!request_.quiet) progress.Finish("");
  if (day_.steps > 0) EndDay();  // a partial last day (run.max_steps)
  WriteCheckpoint();
  if (learner_ && c_.run.export_policy) {
    learner_->ExportPolicy(Path("policy.pt"), *map_, ExportTransform(*env_, c_.env));
    log_->info("exported {}", Path("policy.pt"));
  }
  WriteSummary("done", wall);
  SetStatus("done");
  log_->info("done: {} steps, {} updates, {:.1f} s", counters_.steps, counters_.updates, wall);
  pool_->Close();
  return RunOutcome::kDone;
}

}  // namespace

RunOutcome RunTraining(const RunRequest& request) {
  Run run(request);
  return run.Execute();
}

TrainerConfig LoadRunConfig(const std::string& run_dir, const std::vector<std::string>& overrides) {
  if (!fs::exists(run_dir + "/config.yaml"))
    throw InputError(run_dir + ": not a run directory (no config.yaml)");
  YamlReader reader = YamlReader::FromFile(run_dir + "/config.yaml");
  for (const auto& o : overrides) reader.Override(o);
  return LoadTrainerConfig(reader);
}

}  // namespace vvc::apps
