// The Volt-Var environments for Python: the set-up they share (network,
// scenario, options, the reference OPF's actions), one environment stepped on
// the calling thread (vvc._vvc.Env), the rollout pool as a vector environment
// (vvc._vvc.VecEnv), and the paper's action maps (vvc.ActionMap). The
// Gymnasium-facing classes are Python (vvc/envs.py) over these.
//
// Episodes follow the rollout pool's schedule (grid::EpisodeStartStep): one
// day each, and an episode that ends where the next one starts continues
// without a Reset, so a single Env is exactly a one-environment pool (what the
// trainer steps).
#include <pybind11/stl.h>

#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include "bindings.h"
#include "config.h"
#include "vvc/agents/action_map.h"
#include "vvc/agents/baselines.h"
#include "vvc/agents/residual_policy.h"
#include "vvc/core/error.h"
#include "vvc/core/rng.h"
#include "vvc/experiment/build.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/rollout.h"
#include "vvc/opf/reference_cache.h"
#include "yaml_reader.h"

namespace vvc::python {

namespace {

using core::InputError;

// The baselines in the order of their tables (experiment::BaselineTables).
constexpr int kBaselineCount = 4;
const char* const kBaselineNames[kBaselineCount] = {"mbo", "wmbo", "volt_var", "droop"};
constexpr std::optional<opf::ReferenceActions> experiment::BaselineTables::*kBaselineTables[kBaselineCount] =
    {&experiment::BaselineTables::mbo, &experiment::BaselineTables::wmbo,
     &experiment::BaselineTables::volt_var, &experiment::BaselineTables::droop};

int BaselineIndex(const std::string& kind) {
  for (int b = 0; b < kBaselineCount; ++b) {
    if (kind == kBaselineNames[b]) return b;
  }
  throw InputError("baseline: expected 'mbo', 'wmbo', 'volt_var' or 'droop', got '" + kind + "'");
}

// Interned keys of the info dicts (made once, never freed: they outlive the
// interpreter's teardown of the module).
struct Keys {
  py::str step{"step"}, state_step{"state_step"}, loss_mw{"loss_mw"}, violation_pu{"violation_pu"},
      violated{"violated"}, v_min_pu{"v_min_pu"}, v_max_pu{"v_max_pu"}, pf_converged{"pf_converged"},
      action_mvar{"action_mvar"}, reference_mvar{"reference_mvar"}, reference_fallback{"reference_fallback"},
      reward{"reward"}, baselines{"baselines"}, final_obs{"final_obs"}, final_info{"final_info"},
      final_observation{"final_observation"}, cost{"cost"}, safety_status{"safety_status"},
      correction_mvar{"correction_mvar"}, proposal_violation_pu{"proposal_violation_pu"};
  // The baselines' names, in kBaselineNames order.
  py::str baseline[4] = {py::str("mbo"), py::str("wmbo"), py::str("volt_var"), py::str("droop")};
};
const Keys& K() {
  static const Keys* keys = new Keys();
  return *keys;
}

grid::DayOrder ParseDayOrder(const std::string& s) {
  if (s == "sequential") return grid::DayOrder::kStrided;
  if (s == "random") return grid::DayOrder::kRandom;
  throw InputError("day_order must be 'sequential' or 'random', got '" + s + "'");
}

grid::NpyArray ProfileArray(const py::handle& value, const std::string& what) {
  const DoubleArray a = ToDoubleArray(value, what);
  if (a.ndim() != 1 && a.ndim() != 2) throw InputError(what + ": expected a 1-D or 2-D array");
  grid::NpyArray out;
  for (py::ssize_t i = 0; i < a.ndim(); ++i) out.shape.push_back(a.shape(i));
  out.data.assign(a.data(), a.data() + a.size());
  for (size_t i = 0; i < out.data.size(); ++i) {
    if (!std::isfinite(out.data[i]))
      throw InputError(what + ": value " + std::to_string(i) + " is not finite");
  }
  return out;
}

py::array_t<float> StateArray(const double* s, size_t n) {
  py::array_t<float> a(static_cast<py::ssize_t>(n));
  float* out = a.mutable_data();
  for (size_t i = 0; i < n; ++i) out[i] = static_cast<float>(s[i]);
  return a;
}

}  // namespace

// What the environments of one make_env / make_vec_env call share:
// immutable once built.
struct EnvSetup {
  grid::Network network;
  std::shared_ptr<const grid::Scenario> scenario;
  std::unique_ptr<grid::Environment> prototype;  // Reset(0); only cloned
  std::shared_ptr<const agents::ReferenceTable> reference;
  std::string reference_kind;   // "reference", "accurate" or "" (none)
  double rx_scale = 0.0;        // of the reference model (0 without one)
  std::string reference_model;  // its error (grid::ModelError::Label), "" without one
  std::string cache_note;
  int reference_failed_steps = 0;
  grid::DayRange days;  // the episodes' days
  std::uint64_t scenario_seed = 0;
  // The baselines (make_env(baselines=True)): the OPF's actions on the
  // accurate model (MBO) and on the reference model (WMBO), from the
  // trainer's caches, and the volt-var curve's and the droop's equilibria;
  // their tables as the environment clips them, in kBaselineNames order.
  std::shared_ptr<const experiment::BaselineTables> baselines;
  std::array<std::optional<agents::ReferenceTable>, kBaselineCount> tables;

  const double* ReferenceRow(int t) const { return reference->Row(t); }
  const agents::ReferenceTable& Baseline(const std::string& kind) const {
    const int b = BaselineIndex(kind);
    if (!tables[b]) {
      throw InputError(!baselines ? "baselines: make the environment with baselines=True"
                       : b == 1   ? "baseline 'wmbo': this network has no reference model (give rx_scale)"
                                  : "baseline '" + kind + "': not evaluated (run.local_baselines is false)");
    }
    return *tables[b];
  }
};

namespace {

// Building a reference cache from Python: `progress(label, done, total)`
// (when not None) at most every 0.2 s and at the end of each cache, and
// Ctrl-C (a pending KeyboardInterrupt) stops it (the library kills its
// workers).
class PythonBuildObserver : public experiment::BuildObserver {
 public:
  explicit PythonBuildObserver(py::object progress) : progress_(std::move(progress)) {}
  ~PythonBuildObserver() override {
    py::gil_scoped_acquire acquire;
    progress_ = py::object();
  }
  void OnCacheProgress(const std::string& label, int done, int total) override {
    const auto now = std::chrono::steady_clock::now();
    const bool last = done >= total;
    if (!last && now - last_call_ < std::chrono::milliseconds(200)) return;
    last_call_ = now;
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    if (!progress_.is_none()) progress_(label, done, total);
  }

 private:
  py::object progress_;
  std::chrono::steady_clock::time_point last_call_{};
};

// make_env's set-up: the options (a configuration dict in the trainer's keys,
// read by the trainer's loader, so defaults and checks are the trainer's),
// the caller's network and profile arrays, and the reference kind.
std::shared_ptr<EnvSetup> MakeSetup(const py::object& config, const py::object& overrides,
                                    const py::object& network, const py::object& load_profile,
                                    const py::object& gen_profile, const py::object& reference,
                                    const py::object& day_range, const py::object& progress) {
  std::string kind;
  if (!reference.is_none()) {
    kind = py::cast<std::string>(py::str(reference));
    if (!py::isinstance<py::str>(reference) ||
        (kind != "reference" && kind != "accurate" && kind != "volt_var" && kind != "droop"))
      throw InputError("reference must be 'reference', 'accurate', 'volt_var', 'droop' or None, got " +
                       std::string(py::repr(reference)));
  }
  apps::YamlReader reader = ReaderOf(config, "make_env");
  ApplyOverrides(reader, overrides);
  apps::TrainerConfig c = apps::LoadTrainerConfig(reader, [&](apps::TrainerConfig& t) {
    if (!network.is_none()) {
      t.experiment.network.network = std::make_shared<const grid::Network>(py::cast<grid::Network>(network));
    }
  });
  auto setup = std::make_shared<EnvSetup>();
  setup->network = experiment::BuildNetwork(c.experiment);
  experiment::CheckMemory(c.experiment, setup->network);
  if (!load_profile.is_none() || !gen_profile.is_none()) {
    if (load_profile.is_none() || gen_profile.is_none())
      throw InputError("give both load_profile and gen_profile (or neither: the built-in day)");
    c.experiment.scenario.profiles = std::make_shared<const grid::Profiles>(
        grid::ProfilesFromArrays(ProfileArray(load_profile, "load_profile"), "load_profile",
                                 ProfileArray(gen_profile, "gen_profile"), "gen_profile", setup->network));
    c.experiment.Validate();
  }
  std::optional<std::pair<int, int>> range;
  if (!day_range.is_none()) {
    try {
      range = py::cast<std::pair<int, int>>(day_range);
    } catch (const py::cast_error&) {
      throw InputError("day_range: expected (first_day, num_days), got " + std::string(py::repr(day_range)));
    }
  }
  PythonBuildObserver observer(progress);
  {
    py::gil_scoped_release release;
    setup->scenario =
        std::make_shared<const grid::Scenario>(experiment::BuildScenario(c.experiment, setup->network));
    setup->prototype = std::make_unique<grid::Environment>(setup->network, setup->scenario, c.experiment.env);
    const int num_days = setup->scenario->NumDays();
    setup->days = range ? grid::DayRange{range->first, range->second} : grid::DayRange{0, num_days};
    if (setup->days.first_day < 0 || setup->days.num_days < 1 ||
        setup->days.first_day + setup->days.num_days > num_days) {
      throw InputError("day_range (" + std::to_string(setup->days.first_day) + ", " +
                       std::to_string(setup->days.num_days) + ") must be (first_day, num_days) within the " +
                       std::to_string(num_days) + " days");
    }
    const std::vector<double>& low = setup->prototype->action_low_mvar();
    const std::vector<double>& high = setup->prototype->action_high_mvar();
    std::optional<opf::ReferenceActions> own;
    if (!kind.empty()) {
      // The configuration's method is this kind's (envs.py): its own reference.
      own = experiment::BuildOwnReference(c.experiment, setup->network, *setup->scenario, &observer);
      setup->reference =
          std::make_shared<const agents::ReferenceTable>(agents::ReferenceTable::FromOpf(*own, low, high));
      setup->cache_note = own->cache_note;
      setup->reference_failed_steps = own->failed_steps;
      if (!c.experiment.UsesLocalBase()) {
        const grid::ModelError model = c.experiment.OwnReferenceModel();
        setup->rx_scale = model.rx_scale;
        setup->reference_model = model.Label();
      } else {
        setup->reference_model = experiment::ToString(c.experiment.base);
      }
    }
    if (c.experiment.baselines) {
      auto tables = std::make_shared<experiment::BaselineTables>(experiment::BuildBaselines(
          c.experiment, setup->network, *setup->scenario, own ? &*own : nullptr, &observer));
      for (int b = 0; b < kBaselineCount; ++b) {
        const std::optional<opf::ReferenceActions>& t = (*tables).*kBaselineTables[b];
        if (t) setup->tables[b] = agents::ReferenceTable::FromOpf(*t, low, high);
      }
      setup->baselines = std::move(tables);
    }
  }
  setup->scenario_seed = c.experiment.scenario.options.seed;
  setup->reference_kind = kind;
  return setup;
}

// The info entries of a StepInfo (single environment).
// Where the power flow did not converge, the loss and voltages are NaN (the
// last iterate of a diverging Newton means nothing; the reward is the
// environment's failure penalty).
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
double Solved(const grid::StepInfo& s, double value) { return s.pf_ok() ? value : kNaN; }

void FillStepInfo(py::dict& info, const grid::StepInfo& s) {
  const Keys& k = K();
  info[k.step] = s.step;
  info[k.loss_mw] = Solved(s, s.loss_mw);
  info[k.violation_pu] = Solved(s, s.violation_pu);
  info[k.violated] = s.violated;
  info[k.v_min_pu] = Solved(s, s.vmin_pu);
  info[k.v_max_pu] = Solved(s, s.vmax_pu);
  info[k.pf_converged] = s.pf_ok();
  // The cost signal (Safety-Gymnasium's info["cost"]): the applied action's
  // out-of-band voltage, pu, the failure penalty's when no power flow converged.
  info[k.cost] = s.violation_pu;
}

// What the safety layer did (environments with safety.mode: projection).
void FillSafetyInfo(py::dict& info, const grid::StepInfo& s) {
  const Keys& k = K();
  info[k.safety_status] = grid::ToString(s.safety_status);
  info[k.correction_mvar] = s.correction_mvar;
  info[k.proposal_violation_pu] = s.proposal_violation_pu;
}

// A baseline's step: what days.csv's mbo_* / wmbo_* columns average.
py::dict BaselineInfo(const grid::StepInfo& s) {
  const Keys& k = K();
  py::dict d;
  d[k.reward] = s.reward;
  d[k.loss_mw] = Solved(s, s.loss_mw);
  d[k.violation_pu] = Solved(s, s.violation_pu);
  d[k.violated] = s.violated;
  d[k.pf_converged] = s.pf_ok();
  return d;
}

// The baselines' evaluators of one environment (one thread each), in
// kBaselineNames order.
struct Baselines {
  std::array<std::optional<agents::BaselineEvaluator>, kBaselineCount> at;

  Baselines(const EnvSetup& setup) {
    if (!setup.baselines) return;
    for (int b = 0; b < kBaselineCount; ++b) {
      const std::optional<opf::ReferenceActions>& t = (*setup.baselines).*kBaselineTables[b];
      if (t) at[b].emplace(*setup.prototype, *t);
    }
  }
  bool any() const {
    for (const auto& e : at)
      if (e) return true;
    return false;
  }
};

}  // namespace

// One environment, stepped on the calling thread (GIL released).
class Env {
 public:
  Env(std::shared_ptr<const EnvSetup> setup, std::uint64_t seed, const std::string& day_order)
      : setup_(std::move(setup)), seed_(seed), order_(ParseDayOrder(day_order)), baselines_(*setup_) {
    action_.assign(setup_->prototype->ActionDim(), 0.0);
  }

  py::tuple Reset(std::optional<std::uint64_t> seed) {
    BusyGuard guard(busy_, "this environment");
    Open();
    {
      py::gil_scoped_release release;
      if (seed || !env_) {
        // A new start: the environment as make_env built it, the schedule
        // from its beginning (so reset(seed=s) repeats bit for bit).
        if (seed) seed_ = *seed;
        env_.emplace(setup_->prototype->Clone());
        schedule_rng_.Seed(seed_, /*stream=*/1);
        episode_ = 0;
        env_->Reset(NextStart());
      } else {
        const int start = NextStart();
        if (!(ended_ && grid::ContinuesInto(*env_, last_, start))) env_->Reset(start);
      }
    }
    ended_ = false;
    py::dict info;
    info[K().step] = env_->step();
    AddStateInfo(info);
    return py::make_tuple(Obs(), info);
  }

  py::tuple Step(const py::handle& action) {
    BusyGuard guard(busy_, "this environment");
    Ready("step");
    ReadAction(action);
    std::array<std::optional<grid::StepInfo>, kBaselineCount> baseline;
    {
      py::gil_scoped_release release;
      const int t = env_->step();
      for (int b = 0; b < kBaselineCount; ++b) {
        if (baselines_.at[b]) baseline[b] = baselines_.at[b]->At(t);
      }
      last_ = env_->Step(action_.data());
    }
    ended_ = last_.done;
    py::dict info;
    FillStepInfo(info, last_);
    if (env_->options().safety_projection) FillSafetyInfo(info, last_);
    info[K().action_mvar] = CopyToArray(env_->applied_action());
    if (baselines_.any()) {
      py::dict b;
      for (int k = 0; k < kBaselineCount; ++k) {
        if (baseline[k]) b[K().baseline[k]] = BaselineInfo(*baseline[k]);
      }
      info[K().baselines] = b;
    }
    AddStateInfo(info);
    return py::make_tuple(Obs(), last_.reward, false, last_.done, info);
  }

  // The baseline's action (MVAr) for the current state's step.
  py::array_t<double> BaselineAction(const std::string& kind) const {
    const agents::ReferenceTable& table = setup_->Baseline(kind);
    return CopyToArray(table.Row(env().step()), table.dim());
  }

  void Close() {
    BusyGuard guard(busy_, "this environment");
    env_.reset();
    closed_ = true;
  }
  bool closed() const { return closed_; }

  py::tuple Evaluate(const py::handle& action) {
    BusyGuard guard(busy_, "this environment");
    Ready("evaluate");
    ReadAction(action);
    grid::StepInfo s;
    {
      py::gil_scoped_release release;
      s = env_->Evaluate(action_.data());
    }
    py::dict info;
    FillStepInfo(info, s);
    if (env_->options().safety_projection) FillSafetyInfo(info, s);
    return py::make_tuple(s.reward, info);
  }

  std::uint64_t seed() const { return seed_; }
  std::string day_order() const { return order_ == grid::DayOrder::kStrided ? "sequential" : "random"; }
  const grid::Environment& env() const {
    Open();
    if (!env_) throw std::runtime_error("call reset() first");
    return *env_;
  }
  py::object ReferenceNow() const {
    if (!setup_->reference) return py::none();
    return CopyToArray(setup_->ReferenceRow(env().step()), setup_->reference->dim());
  }
  py::array_t<float> Obs() const { return StateArray(env_->state().data(), env_->state().size()); }

 private:
  int NextStart() {
    return grid::EpisodeStartStep(setup_->days, order_, /*env_id=*/0, /*num_envs=*/1, episode_++,
                                  schedule_rng_);
  }

  void Open() const {
    if (closed_) throw std::runtime_error("the environment is closed");
  }

  void Ready(const char* what) const {
    Open();
    if (!env_) throw std::runtime_error(std::string("call reset() before ") + what + "()");
    if (ended_) {
      throw std::runtime_error(std::string("the episode ended (truncated); call reset() before ") + what +
                               "()");
    }
  }

  void ReadAction(const py::handle& action) {
    const DoubleArray a = ToDoubleArray(action, "action");
    const int m = static_cast<int>(action_.size());
    if (a.ndim() != 1 || a.shape(0) != m) {
      throw InputError("action: expected shape (" + std::to_string(m) + ",) (MVAr per device), got " +
                       std::string(py::str(py::cast<py::object>(a).attr("shape"))));
    }
    std::copy(a.data(), a.data() + m, action_.begin());
  }

  void AddStateInfo(py::dict& info) const {
    const Keys& k = K();
    const int t = env_->step();
    info[k.state_step] = t;
    if (setup_->reference) {
      info[k.reference_mvar] = CopyToArray(setup_->ReferenceRow(t), setup_->reference->dim());
      info[k.reference_fallback] = setup_->reference->Fallback(t);
    }
  }

  std::shared_ptr<const EnvSetup> setup_;
  std::uint64_t seed_;
  grid::DayOrder order_;
  std::optional<grid::Environment> env_;  // made by the first reset
  core::Rng schedule_rng_;
  std::int64_t episode_ = 0;  // episodes started since the last new start
  bool ended_ = false;        // the last step ended the episode
  grid::StepInfo last_;
  std::vector<double> action_;
  Baselines baselines_;
  bool closed_ = false;
  std::atomic<bool> busy_{false};
};

// How a vector environment starts the next episodes of environments whose
// episode ended (gymnasium.vector.AutoresetMode): on the next step (that
// call ignores their actions and returns their first observations, reward 0)
// or within the same step (the ended episodes' last observations and infos in
// info["final_obs"] / info["final_info"]).
enum class Autoreset { kNextStep, kSameStep };

Autoreset ParseAutoreset(const std::string& s) {
  if (s == "NextStep") return Autoreset::kNextStep;
  if (s == "SameStep") return Autoreset::kSameStep;
  throw InputError("autoreset_mode must be 'NextStep' or 'SameStep' (gymnasium.vector.AutoresetMode), got '" +
                   s + "'");
}

// A vector info in gymnasium's layout: every entry an array over the
// environments with its mask "_<key>" (which environments have it).
class VectorInfo {
 public:
  explicit VectorInfo(int n) : n_(n) {}
  template <typename T>
  void Put(const py::str& key, T&& value, const py::array_t<bool>& mask) {
    dict_[key] = std::forward<T>(value);
    dict_[py::str("_" + std::string(key))] = mask;
  }
  template <typename T>
  void Put(const py::str& key, T&& value) {
    Put(key, std::forward<T>(value), All());
  }
  const py::array_t<bool>& All() {
    if (!all_) {
      all_ = py::array_t<bool>(n_);
      std::fill(all_->mutable_data(), all_->mutable_data() + n_, true);
    }
    return *all_;
  }
  py::dict& dict() { return dict_; }

 private:
  int n_;
  py::dict dict_;
  std::optional<py::array_t<bool>> all_;
};

// The rollout pool as a vector environment: environment i seeded seed + i,
// stepped on the pool's threads (GIL released). Every episode is one day, so
// the environments' episodes end on the same step.
class VecEnv {
 public:
  VecEnv(std::shared_ptr<const EnvSetup> setup, int num_envs, int num_threads, std::uint64_t seed,
         const std::string& day_order, const std::string& autoreset_mode)
      : setup_(std::move(setup)), autoreset_(ParseAutoreset(autoreset_mode)), baselines_(*setup_) {
    options_.num_envs = num_envs;
    options_.num_threads = num_threads;
    options_.base_seed = seed;
    options_.days = setup_->days;
    options_.day_order = ParseDayOrder(day_order);
    options_.Validate();
    const int m = setup_->prototype->ActionDim();
    actions_.assign(static_cast<size_t>(num_envs) * m, 0.0);
    for (int b = 0; b < kBaselineCount; ++b) {
      if (baselines_.at[b]) baseline_steps_[b].resize(num_envs);
    }
    py::gil_scoped_release release;
    pool_ = std::make_unique<grid::RolloutPool>(*setup_->prototype, nullptr, options_);
  }

  py::tuple Reset(std::optional<std::uint64_t> seed) {
    BusyGuard guard(busy_, "this vector environment");
    Open();
    {
      py::gil_scoped_release release;
      if (seed) {
        options_.base_seed = *seed;
        pool_ = std::make_unique<grid::RolloutPool>(*setup_->prototype, nullptr, options_);
      } else if (started_ && !pending_reset_) {
        pool_->StartNextEpisodes();
      }
    }
    started_ = true;
    pending_reset_ = false;
    return py::make_tuple(Obs(), ResetInfo().dict());
  }

  py::tuple Step(const py::handle& actions) {
    BusyGuard guard(busy_, "this vector environment");
    Open();
    if (!started_) throw std::runtime_error("call reset() before step()");
    const int n = options_.num_envs, m = setup_->prototype->ActionDim();
    const DoubleArray a = ToDoubleArray(actions, "actions");
    if (a.ndim() != 2 || a.shape(0) != n || a.shape(1) != m) {
      throw InputError("actions: expected shape (" + std::to_string(n) + ", " + std::to_string(m) +
                       ") (MVAr per environment and device), got " +
                       std::string(py::str(py::cast<py::object>(a).attr("shape"))));
    }
    const double* in = a.data();
    for (size_t i = 0; i < actions_.size(); ++i) {
      if (!std::isfinite(in[i])) {
        throw InputError("actions: environment " + std::to_string(i / m) + ", device " +
                         std::to_string(i % m) + " is not finite");
      }
    }
    if (pending_reset_) {
      // NextStep: the step after the episodes ended starts the next ones
      // (the pool already has: their first observations), ignoring `actions`.
      pending_reset_ = false;
      py::array_t<double> reward(n);
      py::array_t<bool> terminated(n), truncated(n);
      std::fill(reward.mutable_data(), reward.mutable_data() + n, 0.0);
      std::fill(terminated.mutable_data(), terminated.mutable_data() + n, false);
      std::fill(truncated.mutable_data(), truncated.mutable_data() + n, false);
      return py::make_tuple(Obs(), reward, terminated, truncated, ResetInfo().dict());
    }
    std::copy(in, in + actions_.size(), actions_.begin());
    grid::RolloutResult r;
    {
      py::gil_scoped_release release;
      // The baselines on the steps the actions meet, before the round.
      for (int e = 0; e < n && baselines_.any(); ++e) {
        const int t = pool_->state_steps()[e];
        for (int b = 0; b < kBaselineCount; ++b) {
          if (baselines_.at[b]) baseline_steps_[b][e] = baselines_.at[b]->At(t);
        }
      }
      // The pool checks and keeps `stored` for a replay buffer; there is none.
      r = pool_->RunRound(grid::ActionBatch{actions_.data(), actions_.data(), nullptr},
                          std::chrono::minutes(10), &records_);
    }
    if (!r.ok()) throw std::runtime_error("vector environment failed (it is stopped): " + r.error);

    py::array_t<double> reward(n);
    py::array_t<bool> terminated(n), truncated(n);
    int ended = 0;
    for (int e = 0; e < n; ++e) {
      const grid::StepInfo& s = records_[e].info;
      reward.mutable_data()[e] = s.reward;
      terminated.mutable_data()[e] = false;
      truncated.mutable_data()[e] = s.done;
      ended += s.done ? 1 : 0;
    }
    if (ended != 0 && ended != n) {
      throw std::runtime_error("vector environment: " + std::to_string(ended) + " of " + std::to_string(n) +
                               " episodes ended on one step (they all last one day)");
    }
    if (ended == 0)
      return py::make_tuple(Obs(), reward, terminated, truncated, StepInfo(/*final=*/false).dict());
    if (autoreset_ == Autoreset::kNextStep) {
      pending_reset_ = true;
      return py::make_tuple(FinalObs(), reward, terminated, truncated, StepInfo(/*final=*/true).dict());
    }
    // SameStep: the next episodes' first observations, the reset's info, and
    // the ended episodes' last observation (an object array of rows) and info.
    VectorInfo info = ResetInfo();
    const py::array_t<float> final_rows = FinalObs();
    py::array final_obs = py::module_::import("numpy").attr("empty")(n, py::arg("dtype") = "object");
    for (int e = 0; e < n; ++e) final_obs[py::int_(e)] = final_rows[py::int_(e)];
    info.Put(K().final_obs, final_obs);
    info.Put(K().final_info, StepInfo(/*final=*/true).dict());
    // gymnasium 0.29's name of the final observations (kept for one release).
    info.Put(K().final_observation, final_rows);
    return py::make_tuple(Obs(), reward, terminated, truncated, info.dict());
  }

  void Close() {
    BusyGuard guard(busy_, "this vector environment");
    if (pool_) pool_->Close();
    closed_ = true;
  }

  py::array_t<double> BaselineAction(const std::string& kind) const {
    Open();
    const agents::ReferenceTable& table = setup_->Baseline(kind);
    const int n = options_.num_envs, m = table.dim();
    py::array_t<double> a({n, m});
    for (int e = 0; e < n; ++e) {
      const double* row = table.Row(pool_->state_steps()[e]);
      std::copy(row, row + m, a.mutable_data() + static_cast<size_t>(e) * m);
    }
    return a;
  }

  const grid::RolloutOptions& options() const { return options_; }
  const grid::RolloutPool& pool() const { return *pool_; }
  std::string autoreset_mode() const { return autoreset_ == Autoreset::kNextStep ? "NextStep" : "SameStep"; }
  bool closed() const { return closed_; }

  py::array_t<float> Obs() const {
    const std::vector<double>& s = pool_->states();
    py::array_t<float> a(
        {static_cast<py::ssize_t>(options_.num_envs), static_cast<py::ssize_t>(pool_->state_dim())});
    float* out = a.mutable_data();
    for (size_t i = 0; i < s.size(); ++i) out[i] = static_cast<float>(s[i]);
    return a;
  }

  py::object ReferenceNow() const {
    if (!setup_->reference) return py::none();
    return ReferenceAt(pool_->state_steps());
  }

 private:
  void Open() const {
    if (closed_) throw std::runtime_error("the vector environment is closed");
  }

  py::array_t<double> ReferenceAt(const std::vector<int>& steps) const {
    const int n = options_.num_envs, m = setup_->reference->dim();
    py::array_t<double> a({n, m});
    for (int e = 0; e < n; ++e) {
      const double* row = setup_->ReferenceRow(steps[e]);
      std::copy(row, row + m, a.mutable_data() + static_cast<size_t>(e) * m);
    }
    return a;
  }

  // The ended episodes' last observations (the states their last actions led to).
  py::array_t<float> FinalObs() const {
    const int n = options_.num_envs, sd = pool_->state_dim();
    py::array_t<float> rows({n, sd});
    float* out = rows.mutable_data();
    for (int e = 0; e < n; ++e) {
      const double* s = pool_->next_state(e);
      for (int j = 0; j < sd; ++j) out[static_cast<size_t>(e) * sd + j] = static_cast<float>(s[j]);
    }
    return rows;
  }

  // The state entries (as a single environment's reset and step give them)
  // for the observations at scenario steps `steps`.
  void AddStateInfo(VectorInfo& info, const std::vector<int>& steps) const {
    const Keys& k = K();
    const int n = options_.num_envs;
    py::array_t<std::int64_t> a(n);
    for (int e = 0; e < n; ++e) a.mutable_data()[e] = steps[e];
    info.Put(k.state_step, a);
    if (setup_->reference) {
      info.Put(k.reference_mvar, ReferenceAt(steps));
      py::array_t<bool> fallback(n);
      for (int e = 0; e < n; ++e) fallback.mutable_data()[e] = setup_->reference->Fallback(steps[e]);
      info.Put(k.reference_fallback, fallback);
    }
  }

  // A reset's info: the step of the first observations and their state entries.
  VectorInfo ResetInfo() const {
    VectorInfo info(options_.num_envs);
    const std::vector<int>& steps = pool_->state_steps();
    py::array_t<std::int64_t> step(options_.num_envs);
    std::copy(steps.begin(), steps.end(), step.mutable_data());
    info.Put(K().step, step);
    AddStateInfo(info, steps);
    return info;
  }

  // A step's info (a single environment's keys, batched); `final`: the step
  // ended the episodes, whose observations are the final ones.
  VectorInfo StepInfo(bool final) const {
    const int n = options_.num_envs, m = setup_->prototype->ActionDim();
    py::array_t<double> loss(n), violation(n), vmin(n), vmax(n), cost(n), correction(n), proposal(n),
        applied({n, m});
    py::list status;
    py::array_t<bool> violated(n), converged(n);
    py::array_t<std::int64_t> step(n);
    std::vector<int> state_steps(n);
    for (int e = 0; e < n; ++e) {
      const grid::StepInfo& s = records_[e].info;
      loss.mutable_data()[e] = Solved(s, s.loss_mw);
      violation.mutable_data()[e] = Solved(s, s.violation_pu);
      cost.mutable_data()[e] = s.violation_pu;
      correction.mutable_data()[e] = s.correction_mvar;
      proposal.mutable_data()[e] = s.proposal_violation_pu;
      status.append(grid::ToString(s.safety_status));
      vmin.mutable_data()[e] = Solved(s, s.vmin_pu);
      vmax.mutable_data()[e] = Solved(s, s.vmax_pu);
      violated.mutable_data()[e] = s.violated;
      converged.mutable_data()[e] = s.pf_ok();
      step.mutable_data()[e] = s.step;
      for (int d = 0; d < m; ++d) {
        const size_t i = static_cast<size_t>(e) * m + d;
        applied.mutable_data()[i] = records_[e].applied_mvar[static_cast<size_t>(d)];
      }
      // The observation's step: the next one, or at the scenario's last step
      // that step itself (grid/environment.h).
      state_steps[e] =
          final ? std::min(s.step + 1, setup_->scenario->num_steps - 1) : pool_->state_steps()[e];
    }
    const Keys& k = K();
    VectorInfo info(n);
    info.Put(k.step, step);
    info.Put(k.loss_mw, loss);
    info.Put(k.violation_pu, violation);
    info.Put(k.violated, violated);
    info.Put(k.v_min_pu, vmin);
    info.Put(k.v_max_pu, vmax);
    info.Put(k.pf_converged, converged);
    info.Put(k.cost, cost);
    if (setup_->prototype->options().safety_projection) {
      info.Put(k.safety_status, py::array(status));
      info.Put(k.correction_mvar, correction);
      info.Put(k.proposal_violation_pu, proposal);
    }
    info.Put(k.action_mvar, applied);
    if (baselines_.any()) {
      VectorInfo b(n);
      for (int index = 0; index < kBaselineCount; ++index) {
        const py::str& key = k.baseline[index];
        const std::vector<grid::StepInfo>* results = &baseline_steps_[index];
        if (results->empty()) continue;
        py::array_t<double> r(n), l(n), v(n);
        py::array_t<bool> x(n), c(n);
        for (int e = 0; e < n; ++e) {
          const grid::StepInfo& s = (*results)[e];
          r.mutable_data()[e] = s.reward;
          l.mutable_data()[e] = Solved(s, s.loss_mw);
          v.mutable_data()[e] = Solved(s, s.violation_pu);
          x.mutable_data()[e] = s.violated;
          c.mutable_data()[e] = s.pf_ok();
        }
        VectorInfo one(n);
        one.Put(k.reward, r);
        one.Put(k.loss_mw, l);
        one.Put(k.violation_pu, v);
        one.Put(k.violated, x);
        one.Put(k.pf_converged, c);
        b.Put(key, one.dict());
      }
      info.Put(k.baselines, b.dict());
    }
    AddStateInfo(info, state_steps);
    return info;
  }

  std::shared_ptr<const EnvSetup> setup_;
  grid::RolloutOptions options_;
  Autoreset autoreset_;
  std::unique_ptr<grid::RolloutPool> pool_;
  bool started_ = false, closed_ = false;
  bool pending_reset_ = false;  // NextStep: the episodes ended on the last step
  std::vector<double> actions_;
  std::vector<grid::StepRecord> records_;
  Baselines baselines_;
  // The baselines on the last round's steps, in kBaselineNames order.
  std::array<std::vector<grid::StepInfo>, kBaselineCount> baseline_steps_;
  std::atomic<bool> busy_{false};
};

namespace {

agents::ActionMap MakeActionMap(const py::handle& low, const py::handle& high, const std::string& kind,
                                double lam) {
  const DoubleArray lo = ToDoubleArray(low, "low");
  const DoubleArray hi = ToDoubleArray(high, "high");
  if (lo.ndim() != 1 || hi.ndim() != 1 || lo.shape(0) != hi.shape(0))
    throw InputError("low and high must be 1-D arrays of the same length");
  agents::ActionMapOptions o;
  o.kind = agents::ParseActionMapKind(kind);
  o.lambda = lam;
  o.Validate();
  return agents::ActionMap(std::vector<double>(lo.data(), lo.data() + lo.size()),
                           std::vector<double>(hi.data(), hi.data() + hi.size()), o);
}

// Rows of `value` as an (n, dim) float64 array (1-D for n = 1 when `single`).
DoubleArray Rows(const py::handle& value, int dim, bool single, py::ssize_t* n, const std::string& what) {
  DoubleArray a = ToDoubleArray(value, what);
  if (single) {
    if (a.ndim() != 1 || a.shape(0) != dim)
      throw InputError(what + ": expected shape (" + std::to_string(dim) + ",)");
    *n = 1;
  } else {
    if (a.ndim() != 2 || a.shape(1) != dim || (*n >= 0 && a.shape(0) != *n))
      throw InputError(what + ": expected shape (n, " + std::to_string(dim) + ")" +
                       (*n >= 0 ? " with n = " + std::to_string(*n) : ""));
    *n = a.shape(0);
  }
  return a;
}

py::array_t<double> MapRows(const agents::ActionMap& map, const py::handle& pre, const py::handle& reference,
                            bool single) {
  py::ssize_t n = -1;
  const DoubleArray p = Rows(pre, map.dim(), single, &n, "pre_action");
  std::optional<DoubleArray> r;
  if (map.NeedsReference()) {
    if (reference.is_none())
      throw InputError(std::string("the ") + agents::ToString(map.options().kind) +
                       " map needs the reference action a_m");
    r = Rows(reference, map.dim(), single, &n, "reference");
  }
  py::array_t<double> out =
      single ? py::array_t<double>(map.dim()) : py::array_t<double>({n, py::ssize_t(map.dim())});
  map.MapBatch(static_cast<int>(n), p.data(), r ? r->data() : nullptr, out.mutable_data());
  return out;
}

}  // namespace

void BindEnv(py::module_& m) {
  py::class_<EnvSetup, std::shared_ptr<EnvSetup>>(
      m, "EnvSetup", "What the environments of one make_env call share (immutable).")
      .def_readonly("network", &EnvSetup::network)
      .def_readonly("reference_kind", &EnvSetup::reference_kind)
      .def_readonly("rx_scale", &EnvSetup::rx_scale)
      .def_readonly("reference_model", &EnvSetup::reference_model)
      .def_readonly("cache_note", &EnvSetup::cache_note)
      .def_readonly("reference_failed_steps", &EnvSetup::reference_failed_steps)
      .def_property_readonly("has_reference", [](const EnvSetup& s) { return s.reference != nullptr; })
      .def_property_readonly("has_baselines", [](const EnvSetup& s) { return s.baselines != nullptr; })
      .def_readonly("scenario_seed", &EnvSetup::scenario_seed)
      .def_property_readonly("scenario_steps", [](const EnvSetup& s) { return s.scenario->num_steps; })
      .def_property_readonly("scenario_days", [](const EnvSetup& s) { return s.scenario->NumDays(); })
      .def_property_readonly(
          "day_range", [](const EnvSetup& s) { return std::make_pair(s.days.first_day, s.days.num_days); })
      .def_property_readonly("state_dim", [](const EnvSetup& s) { return s.prototype->StateDim(); })
      .def_property_readonly("action_dim", [](const EnvSetup& s) { return s.prototype->ActionDim(); })
      .def_property_readonly("state_names", [](const EnvSetup& s) { return s.prototype->StateNames(); })
      .def_property_readonly("action_low",
                             [](const EnvSetup& s) { return CopyToArray(s.prototype->action_low_mvar()); })
      .def_property_readonly("action_high",
                             [](const EnvSetup& s) { return CopyToArray(s.prototype->action_high_mvar()); })
      .def_property_readonly("normalize_state",
                             [](const EnvSetup& s) { return s.prototype->options().normalize_state; })
      .def_property_readonly("cv", [](const EnvSetup& s) { return s.prototype->options().cv; })
      .def_property_readonly(
          "reference_table",
          [](const EnvSetup& s) -> py::object {
            if (!s.reference) return py::none();
            const int steps = s.reference->num_steps(), dim = s.reference->dim();
            py::array_t<double> a({steps, dim});
            for (int t = 0; t < steps; ++t)
              std::copy(s.reference->Row(t), s.reference->Row(t) + dim,
                        a.mutable_data() + static_cast<size_t>(t) * dim);
            return a;
          },
          "a_m of every scenario step, (steps, devices) MVAr, or None.")
      .def_property_readonly("load_multiplier",
                             [](const EnvSetup& s) {
                               py::array_t<double> a({s.scenario->num_steps, s.scenario->num_buses});
                               std::copy(s.scenario->load_multiplier.begin(),
                                         s.scenario->load_multiplier.end(), a.mutable_data());
                               return a;
                             })
      .def_property_readonly("iber_p_mw", [](const EnvSetup& s) {
        py::array_t<double> a({s.scenario->num_steps, s.scenario->num_ibers});
        std::copy(s.scenario->iber_p_mw.begin(), s.scenario->iber_p_mw.end(), a.mutable_data());
        return a;
      });

  m.def("make_setup", &MakeSetup, py::arg("config"), py::arg("overrides"), py::arg("network"),
        py::arg("load_profile"), py::arg("gen_profile"), py::arg("reference"), py::arg("day_range"),
        py::arg("progress"));

  py::class_<Env>(m, "Env", "One Volt-Var environment (use vvc.make_env).")
      .def(py::init<std::shared_ptr<const EnvSetup>, std::uint64_t, const std::string&>(), py::arg("setup"),
           py::arg("seed"), py::arg("day_order"))
      .def("reset", &Env::Reset, py::arg("seed") = py::none())
      .def("step", &Env::Step, py::arg("action"))
      .def("evaluate", &Env::Evaluate, py::arg("action"))
      .def("baseline_action", &Env::BaselineAction, py::arg("kind"))
      .def("close", &Env::Close)
      .def_property_readonly("closed", &Env::closed)
      .def_property_readonly("seed", &Env::seed)
      .def_property_readonly("day_order", &Env::day_order)
      .def_property_readonly("state_step", [](const Env& e) { return e.env().step(); })
      .def_property_readonly("episode_step", [](const Env& e) { return e.env().episode_step(); })
      .def_property_readonly("state",
                             [](const Env& e) {
                               const std::vector<double>& s = e.env().state();
                               return StateArray(s.data(), s.size());
                             })
      .def_property_readonly("applied_action_mvar",
                             [](const Env& e) { return CopyToArray(e.env().applied_action()); })
      .def_property_readonly("reference_mvar", &Env::ReferenceNow);

  py::class_<VecEnv>(m, "VecEnv", "The rollout pool as a vector environment (use vvc.make_vec_env).")
      .def(py::init<std::shared_ptr<const EnvSetup>, int, int, std::uint64_t, const std::string&,
                    const std::string&>(),
           py::arg("setup"), py::arg("num_envs"), py::arg("num_threads"), py::arg("seed"),
           py::arg("day_order"), py::arg("autoreset_mode"))
      .def("reset", &VecEnv::Reset, py::arg("seed") = py::none())
      .def("step", &VecEnv::Step, py::arg("actions"))
      .def("close", &VecEnv::Close)
      .def("baseline_action", &VecEnv::BaselineAction, py::arg("kind"))
      .def_property_readonly("autoreset_mode", &VecEnv::autoreset_mode)
      .def_property_readonly("closed", &VecEnv::closed)
      .def_property_readonly("num_envs", [](const VecEnv& e) { return e.options().num_envs; })
      .def_property_readonly("num_threads", [](const VecEnv& e) { return e.pool().num_threads(); })
      .def_property_readonly("seed", [](const VecEnv& e) { return e.options().base_seed; })
      .def_property_readonly("state_steps",
                             [](const VecEnv& e) {
                               const std::vector<int>& s = e.pool().state_steps();
                               py::array_t<std::int64_t> a(static_cast<py::ssize_t>(s.size()));
                               std::copy(s.begin(), s.end(), a.mutable_data());
                               return a;
                             })
      .def_property_readonly("reference_mvar", &VecEnv::ReferenceNow);

  py::class_<agents::ActionMap>(m, "ActionMap",
                                "The paper's pre-action -> action maps (agents/action_map.h): 'linear' "
                                "(SAC), 'residual' (WM-SAC's dynamic residual space of half-width "
                                "lam * (high - low) / 2 around a_m) and 'residual_wide'.")
      .def(py::init(&MakeActionMap), py::arg("low"), py::arg("high"), py::arg("kind") = "linear",
           py::arg("lam") = 1.0)
      .def_property_readonly("dim", &agents::ActionMap::dim)
      .def_property_readonly("kind",
                             [](const agents::ActionMap& a) { return agents::ToString(a.options().kind); })
      .def_property_readonly("lam", [](const agents::ActionMap& a) { return a.options().lambda; })
      .def_property_readonly("low", [](const agents::ActionMap& a) { return CopyToArray(a.a_min()); })
      .def_property_readonly("high", [](const agents::ActionMap& a) { return CopyToArray(a.a_max()); })
      .def_property_readonly("needs_reference", &agents::ActionMap::NeedsReference)
      .def(
          "map",
          [](const agents::ActionMap& a, const py::handle& pre, const py::handle& reference) {
            return MapRows(a, pre, reference, /*single=*/true);
          },
          py::arg("pre_action"), py::arg("reference") = py::none(),
          "One pre-action in [-1, 1]^n (clamped) -> the action (MVAr); residual maps need a_m.")
      .def(
          "map_batch",
          [](const agents::ActionMap& a, const py::handle& pre, const py::handle& reference) {
            return MapRows(a, pre, reference, /*single=*/false);
          },
          py::arg("pre_actions"), py::arg("reference") = py::none(),
          "Rows (n, dim) of pre-actions -> actions.")
      .def(
          "linear_pre_action",
          [](const agents::ActionMap& a, const py::handle& action) {
            const std::vector<double> v = FiniteVector(action, a.dim(), "action");
            py::array_t<double> out(a.dim());
            a.LinearPreAction(v.data(), out.mutable_data());
            return out;
          },
          py::arg("action"), "The pre-action the linear map takes to `action`.");
}

}  // namespace vvc::python
