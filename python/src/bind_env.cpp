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

#include <chrono>
#include <cmath>
#include <memory>
#include <optional>

#include "bindings.h"
#include "config.h"
#include "vvc/agents/action_map.h"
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

// Interned keys of the info dicts (made once, never freed: they outlive the
// interpreter's teardown of the module).
struct Keys {
  py::str step{"step"}, state_step{"state_step"}, loss_mw{"loss_mw"}, violation_pu{"violation_pu"},
      violated{"violated"}, vmin{"vmin"}, vmax{"vmax"}, pf_converged{"pf_converged"},
      action_mvar{"action_mvar"}, reference_mvar{"reference_mvar"}, reference_fallback{"reference_fallback"},
      reward{"reward"}, final_observation{"final_observation"}, final_mask{"_final_observation"};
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
  std::string reference_kind;  // "reference", "accurate" or "" (none)
  double rx_scale = 0.0;       // of the reference model (0 without one)
  std::string cache_note;
  int reference_failed_steps = 0;
  grid::DayRange days;  // the episodes' days

  const double* ReferenceRow(int t) const { return reference->Row(t); }
};

namespace {

// Building a reference cache from Python: progress lines on stderr when
// asked, and Ctrl-C (a pending KeyboardInterrupt) stops it (the library
// kills its workers).
class PythonBuildObserver : public experiment::BuildObserver {
 public:
  explicit PythonBuildObserver(bool verbose) : verbose_(verbose) {}
  void OnCacheProgress(const std::string& label, int done, int total) override {
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    const int tenth = total > 0 ? 10 * done / total : 10;
    if (verbose_ && tenth != last_tenth_) {
      last_tenth_ = tenth;
      py::module_::import("sys").attr("stderr").attr("write")("vvc: " + label + " " + std::to_string(done) +
                                                              "/" + std::to_string(total) + " steps\n");
    }
  }

 private:
  bool verbose_;
  int last_tenth_ = -1;
};

// make_env's set-up: the options (a configuration dict in the trainer's keys,
// read by the trainer's loader, so defaults and checks are the trainer's),
// the caller's network and profile arrays, and the reference kind.
std::shared_ptr<EnvSetup> MakeSetup(const py::object& config, const py::object& overrides,
                                    const py::object& network, const py::object& load_profile,
                                    const py::object& gen_profile, const py::object& reference,
                                    const py::object& day_range, bool verbose) {
  std::string kind;
  if (!reference.is_none()) {
    kind = py::cast<std::string>(py::str(reference));
    if (!py::isinstance<py::str>(reference) || (kind != "reference" && kind != "accurate"))
      throw InputError("reference must be 'reference', 'accurate' or None, got " +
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
  PythonBuildObserver observer(verbose);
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
    if (!kind.empty()) {
      const double rx = kind == "accurate" ? 1.0 : c.experiment.ReferenceModelRxScale();
      const opf::ReferenceActions actions =
          experiment::BuildReferenceActions(c.experiment, setup->network, *setup->scenario, rx, &observer);
      setup->reference = std::make_shared<const agents::ReferenceTable>(agents::ReferenceTable::FromOpf(
          actions, setup->prototype->action_low_mvar(), setup->prototype->action_high_mvar()));
      setup->cache_note = actions.cache_note;
      setup->reference_failed_steps = actions.failed_steps;
      setup->rx_scale = rx;
    }
  }
  setup->reference_kind = kind;
  return setup;
}

// The info entries of a StepInfo (single environment).
void FillStepInfo(py::dict& info, const grid::StepInfo& s) {
  const Keys& k = K();
  info[k.step] = s.step;
  info[k.loss_mw] = s.loss_mw;
  info[k.violation_pu] = s.violation_pu;
  info[k.violated] = s.violated;
  info[k.vmin] = s.vmin_pu;
  info[k.vmax] = s.vmax_pu;
  info[k.pf_converged] = s.pf_ok();
}

}  // namespace

// One environment, stepped on the calling thread (GIL released).
class Env {
 public:
  Env(std::shared_ptr<const EnvSetup> setup, std::uint64_t seed, const std::string& day_order)
      : setup_(std::move(setup)), seed_(seed), order_(ParseDayOrder(day_order)) {
    action_.assign(setup_->prototype->ActionDim(), 0.0);
  }

  py::tuple Reset(std::optional<std::uint64_t> seed) {
    BusyGuard guard(busy_, "this environment");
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
    {
      py::gil_scoped_release release;
      last_ = env_->Step(action_.data());
    }
    ended_ = last_.done;
    py::dict info;
    FillStepInfo(info, last_);
    info[K().action_mvar] = CopyToArray(env_->applied_action());
    AddStateInfo(info);
    return py::make_tuple(Obs(), last_.reward, false, last_.done, info);
  }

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
    return py::make_tuple(s.reward, info);
  }

  std::uint64_t seed() const { return seed_; }
  std::string day_order() const { return order_ == grid::DayOrder::kStrided ? "sequential" : "random"; }
  const grid::Environment& env() const {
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

  void Ready(const char* what) const {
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
  std::atomic<bool> busy_{false};
};

// The rollout pool as a vector environment: environment i seeded seed + i,
// stepped on the pool's threads (GIL released); auto-reset as the pool does.
class VecEnv {
 public:
  VecEnv(std::shared_ptr<const EnvSetup> setup, int num_envs, int num_threads, std::uint64_t seed,
         const std::string& day_order)
      : setup_(std::move(setup)) {
    options_.num_envs = num_envs;
    options_.num_threads = num_threads;
    options_.base_seed = seed;
    options_.days = setup_->days;
    options_.day_order = ParseDayOrder(day_order);
    options_.Validate();
    const int m = setup_->prototype->ActionDim();
    actions_.assign(static_cast<size_t>(num_envs) * m, 0.0);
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
      } else if (started_) {
        pool_->StartNextEpisodes();
      }
    }
    started_ = true;
    py::dict info;
    AddStateInfo(info);
    return py::make_tuple(Obs(), info);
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
    std::copy(in, in + actions_.size(), actions_.begin());
    grid::RolloutResult r;
    {
      py::gil_scoped_release release;
      // The pool checks and keeps `stored` for a replay buffer; there is none.
      r = pool_->RunRound(grid::ActionBatch{actions_.data(), actions_.data(), nullptr},
                          std::chrono::minutes(10), &records_);
    }
    if (!r.ok()) throw std::runtime_error("vector environment failed (it is stopped): " + r.error);

    const int sd = pool_->state_dim();
    py::array_t<double> reward(n), loss(n), violation(n), vmin(n), vmax(n);
    py::array_t<bool> terminated(n), truncated(n), violated(n), converged(n);
    py::array_t<std::int64_t> step(n);
    bool any_done = false;
    for (int e = 0; e < n; ++e) {
      const grid::StepInfo& s = records_[e].info;
      reward.mutable_data()[e] = s.reward;
      loss.mutable_data()[e] = s.loss_mw;
      violation.mutable_data()[e] = s.violation_pu;
      vmin.mutable_data()[e] = s.vmin_pu;
      vmax.mutable_data()[e] = s.vmax_pu;
      terminated.mutable_data()[e] = false;
      truncated.mutable_data()[e] = s.done;
      violated.mutable_data()[e] = s.violated;
      converged.mutable_data()[e] = s.pf_ok();
      step.mutable_data()[e] = s.step;
      any_done = any_done || s.done;
    }
    const Keys& k = K();
    py::dict info;
    info[k.step] = step;
    info[k.loss_mw] = loss;
    info[k.violation_pu] = violation;
    info[k.violated] = violated;
    info[k.vmin] = vmin;
    info[k.vmax] = vmax;
    info[k.pf_converged] = converged;
    AddStateInfo(info);
    if (any_done) {
      // gymnasium's same-step auto-reset: the states the finished episodes
      // ended in (rows of the others: their current state) and which ended.
      py::array_t<float> final_obs({n, sd});
      py::array_t<bool> mask(n);
      float* out = final_obs.mutable_data();
      for (int e = 0; e < n; ++e) {
        const double* s = pool_->next_state(e);
        for (int j = 0; j < sd; ++j) out[static_cast<size_t>(e) * sd + j] = static_cast<float>(s[j]);
        mask.mutable_data()[e] = records_[e].info.done;
      }
      info[k.final_observation] = final_obs;
      info[k.final_mask] = mask;
    }
    return py::make_tuple(Obs(), reward, terminated, truncated, info);
  }

  void Close() {
    BusyGuard guard(busy_, "this vector environment");
    if (pool_) pool_->Close();
    closed_ = true;
  }

  const grid::RolloutOptions& options() const { return options_; }
  const grid::RolloutPool& pool() const { return *pool_; }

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
    const int n = options_.num_envs, m = setup_->reference->dim();
    py::array_t<double> a({n, m});
    for (int e = 0; e < n; ++e) {
      const double* row = setup_->ReferenceRow(pool_->state_steps()[e]);
      std::copy(row, row + m, a.mutable_data() + static_cast<size_t>(e) * m);
    }
    return a;
  }

 private:
  void Open() const {
    if (closed_) throw std::runtime_error("the vector environment is closed");
  }

  void AddStateInfo(py::dict& info) const {
    const Keys& k = K();
    const int n = options_.num_envs;
    py::array_t<std::int64_t> steps(n);
    for (int e = 0; e < n; ++e) steps.mutable_data()[e] = pool_->state_steps()[e];
    info[k.state_step] = steps;
    if (setup_->reference) {
      info[k.reference_mvar] = ReferenceNow();
      py::array_t<bool> fallback(n);
      for (int e = 0; e < n; ++e)
        fallback.mutable_data()[e] = setup_->reference->Fallback(pool_->state_steps()[e]);
      info[k.reference_fallback] = fallback;
    }
  }

  std::shared_ptr<const EnvSetup> setup_;
  grid::RolloutOptions options_;
  std::unique_ptr<grid::RolloutPool> pool_;
  bool started_ = false, closed_ = false;
  std::vector<double> actions_;
  std::vector<grid::StepRecord> records_;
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
      .def_readonly("cache_note", &EnvSetup::cache_note)
      .def_readonly("reference_failed_steps", &EnvSetup::reference_failed_steps)
      .def_property_readonly("has_reference", [](const EnvSetup& s) { return s.reference != nullptr; })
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
        py::arg("verbose"));

  py::class_<Env>(m, "Env", "One Volt-Var environment (use vvc.make_env).")
      .def(py::init<std::shared_ptr<const EnvSetup>, std::uint64_t, const std::string&>(), py::arg("setup"),
           py::arg("seed"), py::arg("day_order"))
      .def("reset", &Env::Reset, py::arg("seed") = py::none())
      .def("step", &Env::Step, py::arg("action"))
      .def("evaluate", &Env::Evaluate, py::arg("action"))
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
      .def(py::init<std::shared_ptr<const EnvSetup>, int, int, std::uint64_t, const std::string&>(),
           py::arg("setup"), py::arg("num_envs"), py::arg("num_threads"), py::arg("seed"),
           py::arg("day_order"))
      .def("reset", &VecEnv::Reset, py::arg("seed") = py::none())
      .def("step", &VecEnv::Step, py::arg("actions"))
      .def("close", &VecEnv::Close)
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
