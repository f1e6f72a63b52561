// What an experiment is: the feeder, its scenario, the environment, the
// reference model, the baselines and the training, as plain structs with
// their defaults (each default lives once: here, or in the library Options
// these hold), and the one Validate() that holds every rule across them.
//
// Every door builds these: the trainer's YAML (apps/common/config.h maps each
// key onto a field named like it: `scenario.noise` is scenario.noise), the
// Python package (vvc.train with a dict, make_env) and C++ programs. So the
// rules below are the rules of all of them; messages name the option by its
// YAML key ("network.case_file", "scenario.noise").
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vvc/agents/options.h"
#include "vvc/grid/environment.h"
#include "vvc/grid/local_control.h"
#include "vvc/grid/model_error.h"
#include "vvc/grid/network.h"
#include "vvc/grid/profiles.h"
#include "vvc/grid/topology.h"
#include "vvc/opf/options.h"
#include "vvc/opf/reference_cache.h"

namespace vvc::experiment {

// The built-in feeders network.feeder accepts: the balanced ("ieee33",
// "ieee69", "ieee118") and the three-phase ones ("ieee13", "ieee34",
// "ieee37", "ieee123": grid/opendss.h, grid/three_phase.h).
const std::vector<std::string>& FeederNames();
bool IsThreePhaseFeeder(const std::string& feeder);

// network.*: exactly one source of the feeder.
struct NetworkSource {
  std::string feeder = "ieee33";  // a built-in feeder (grid/builtin.h); "" with case_file or network
  std::string case_file;          // a MATPOWER case file (device buses required)
  // A network built by the caller, devices placed (C++ programs, Python's
  // make_env(network=...)); feeder and case_file empty then.
  std::shared_ptr<const grid::Network> network;
  // 0-based bus indices; on a three-phase feeder, bus names (IEEE feeders'
  // buses are numbers: 675 is bus "675"). Both empty on a built-in feeder:
  // the paper's placement, or grid::DefaultThreePhasePlacement's; on an
  // OpenDSS case file (.dss) the latter too.
  std::vector<int> iber_buses;
  std::vector<int> svc_buses;
  grid::DeviceOptions devices;  // ratings of the devices placed
  // network.per_phase_devices (three-phase feeders): one device per phase
  // of each device bus, each with a third of the ratings, instead of one
  // balanced device over the bus's phases.
  bool per_phase_devices = false;
  // network.tap_load_level (three-phase feeders): the load level the
  // regulators' fixed taps are set at (grid/three_phase.h); 0: the built-in
  // daily shape's mean.
  double tap_load_level = 0.0;

  // A three-phase feeder: a three-phase built-in, an OpenDSS script
  // (case_file ending .dss), or a given three-phase view. It has no OPF:
  // only sac and td3 learn on it, and run.baselines has nothing to show.
  bool IsThreePhase() const;
};

// scenario.*: the profiles, their noise and the days.
struct ScenarioSource {
  std::string source = "builtin";  // builtin | npy | csv
  std::string load_file;           // npy: the load profile; csv: the profile file
  std::string gen_file;            // npy: the generation profile
  std::string csv_load_column = "load96";
  std::string csv_gen_column = "gen96";
  // Profiles built by the caller (C++ programs, Python's make_env with
  // arrays); source "builtin" and no files then.
  std::shared_ptr<const grid::Profiles> profiles;
  int train_days = 300;
  int test_days = 10;
  // Multiplicative U(1 - noise, 1 + noise) noise per load and IB-ER, in [0, 0.99].
  double noise = 0.2;
  // seed, seasonal_load_amplitude, seasonal_peak_day, cloudiness, noisy_days;
  // num_days and the noise band are set from the keys above.
  grid::ScenarioOptions options;

  int NumDays() const { return train_days + test_days; }
  // `options` with num_days and the noise band filled in.
  grid::ScenarioOptions ResolvedOptions() const;
};

// algorithm.rx_scale, reference_error and its keys, opf_mode, cache_dir,
// cache_jobs: the reference model (WMBO's, and the residual methods' a_m) and
// the OPF caches.
struct ReferenceModel {
  // How the reference model differs from the network (grid/model_error.h):
  // algorithm.reference_error (kind), rx_scale, per_line_distribution,
  // per_line_spread, per_line_seed, error_lines, switched_lines and
  // model_load_scale. Its rx_scale 0: the built-in feeder's default
  // (opf::DefaultRxScale: 1.5 or 1.3); a case file or a caller's network has
  // none, so 0 there means "no reference model". The paper's error (uniform)
  // by default.
  grid::ModelError error = WithFeederDefaultScale();
  opf::VoltageMode opf_mode = opf::VoltageMode::kSoft;
  std::string cache_dir;  // "": the user's cache directory (opf::DefaultReferenceCacheDir)
  int cache_jobs = 2;     // worker processes that build a missing cache
  // false: the actions are solved in memory every time, no cache file read
  // or written (the worker processes' scratch files in the system's temp dir).
  bool disk_cache = true;

  static grid::ModelError WithFeederDefaultScale() {
    grid::ModelError e;
    e.rx_scale = 0.0;
    return e;
  }
};

// topology.*: branches switched day by day (grid/topology.h), in the field
// (the environment, MBO and the local controllers), in the reference model
// (WMBO's OPF and the residual methods' a_m), or both (default). The field's
// switching is in the scenario; the model's comes from ModelScenario (build.h).
enum class TopologyTarget { kBoth, kField, kModel };
const char* ToString(TopologyTarget target);  // "both", "field", "model"
struct TopologySource {
  grid::TopologyOptions options;
  TopologyTarget applies_to = TopologyTarget::kBoth;
  bool InField() const { return options.Changes() && applies_to != TopologyTarget::kModel; }
  bool InModel() const { return options.Changes() && applies_to != TopologyTarget::kField; }
};

// algorithm.base: what a residual method (wm_sac, wm_sac_w, wm_td3) corrects.
// kWmbo: the OPF on the reference model (the paper's); kVoltVar, kDroop: a
// local controller's equilibrium action (grid/local_control.h), which needs
// no network model.
enum class ResidualBase { kWmbo, kVoltVar, kDroop };
const char* ToString(ResidualBase base);  // "wmbo", "volt_var", "droop"

struct ExperimentOptions {
  NetworkSource network;
  ScenarioSource scenario;
  TopologySource topology;
  grid::EnvironmentOptions env;  // env.topology_in_state is topology.in_state
  ReferenceModel reference;
  ResidualBase base = ResidualBase::kWmbo;
  // local_control.*: the volt-var curve's points, the droop and the
  // equilibrium's tolerance, for algorithm.base and the local baselines. Its
  // kind is set by each use, not here.
  grid::LocalControlOptions local_control;
  // algorithm.name, algorithm.lambda, agent.*, workers.*. total_steps, the
  // seeds and train_days are set from the fields below (ResolvedTraining).
  agents::TrainingOptions training;
  std::uint64_t seed = 0;      // run.seed: the training's (and its learner's) seed
  std::int64_t max_steps = 0;  // run.max_steps: stop after this many steps (0: every training day)
  // run.baselines: MBO and WMBO evaluated beside every step (agents/baselines.h).
  bool baselines = true;
  // run.local_baselines: with run.baselines, the volt-var curve and the
  // droop too (their days.csv columns and summary keys). A run made before
  // vvc had them resumes without them (experiment/session.cpp).
  bool local_baselines = true;
  // agent.threads: LibTorch's intra-op threads for the learner. Process-wide,
  // so the library never sets it: a program calls agents::SetComputeThreads
  // with it before training (the trainer and vvc.train do); results are
  // bit-identical only for one setting.
  int compute_threads = 1;
  // run.max_memory_gb: the most memory a run may need (build.h's estimate);
  // 0: what the machine has available (MemAvailable).
  double max_memory_gb = 0.0;
  // run.portable: the same bits on every x86-64 CPU with AVX2 (docs/
  // REPRODUCTION.md): the process's arithmetic set portable first
  // (agents::SetPortableArithmetic: the program's call, as the threads are).
  bool portable = false;

  // safety.mode is projection or lagrangian: days.csv and summary.yaml carry
  // the cost and the safety columns (summary.h).
  bool RecordsSafety() const { return env.safety_projection || training.lagrangian.enabled; }
  // The volt-var and droop baselines are evaluated (days.csv, summary.yaml).
  bool RecordsLocalBaselines() const { return baselines && local_baselines; }
  // A residual method on a local controller's actions (algorithm.base).
  bool UsesLocalBase() const;
  // The local controller of `base` (kVoltVar or kDroop) with local_control's options.
  grid::LocalControlOptions LocalControl(grid::LocalControlKind kind) const;

  // Every rule, the libraries' own checks included; core::InputError naming
  // the option by its YAML key, before anything is built.
  void Validate() const;

  // Steps the run trains for: train_days * 96, or max_steps when smaller.
  std::int64_t TotalSteps() const;
  // The training options a run uses: `training` with total_steps, the seeds
  // and the training days (`train_days`, from the scenario split) set.
  agents::TrainingOptions ResolvedTraining(const grid::DayRange& train_days) const;

  // A built-in feeder, or a reference.error.rx_scale: there is a reference model.
  bool HasReferenceModel() const;
  // Its error, rx_scale resolved; InputError when there is none (a case file
  // without rx_scale).
  grid::ModelError ReferenceModelError() const;
  // The model of the run's own reference actions: exact for MBO (the
  // accurate model), the reference model's for the other methods that use them.
  grid::ModelError OwnReferenceModel() const;
  // The cache options of the OPF on `model` (exact: the accurate model): the
  // OPF's voltage band and c_v follow the environment's, so every door reads
  // the same cache file.
  opf::ReferenceCacheOptions CacheOptions(const grid::ModelError& model) const;
  // "ieee33", the case file's path, or the caller's network's name.
  std::string FeederLabel() const;
};

// "OPF, accurate model" or "OPF, reference model (R, X x 1.5)": a cache's
// label in progress lines.
std::string CacheLabel(const grid::ModelError& model);

}  // namespace vvc::experiment
