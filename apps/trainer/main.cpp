// trainer: runs one experiment from a YAML configuration, or a sweep of them.
//
//   trainer --config configs/<name>.yaml [--set key=value ...] [--out <dir>] [--overwrite]
//   trainer --resume <run dir>
//   trainer --sweep <spec.yaml> --jobs N --out <dir>
//   trainer --evaluate <run dir> --out <dir> [--set key=value ...] [--overwrite]
//   [mpirun -np N] trainer --build-cache --config <yaml> [--set key=value ...]
//
// Exit codes: 0 done, 1 the run failed (NaN in training, rollout error),
// 2 bad input (configuration, files, command line, a directory in use or
// already holding a run), 128 + signal after a graceful stop on SIGINT (130)
// or SIGTERM (143): checkpoint written, status.txt "interrupted".
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "run.h"
#include "stop_signals.h"
#include "vvc/core/blas_threads.h"
#include "vvc/core/error.h"
#ifdef VVC_TRAINER_HAS_SWEEP
#include "build_cache.h"
#include "sweep.h"
#endif

namespace {
constexpr int kExitFailed = 1;
constexpr int kExitBadInput = 2;
}  // namespace

int main(int argc, char** argv) {
  // One OpenBLAS thread in the whole process: the learner's GEMMs pin it too
  // (agents::SetComputeThreads), and the reference OPF (MUMPS's BLAS, when
  // solved in this process) is faster without threads fighting the others.
  vvc::core::SetBlasThreads(1);
  CLI::App app{"Train Volt-Var control policies (SAC, WM-SAC, ...) on distribution feeders"};
  std::string config_path, out_dir, resume_dir, sweep_path, evaluate_dir;
  std::vector<std::string> overrides;
  int jobs = 1;
  bool quiet = false;
  bool dry_run = false;
  bool overwrite = false;
  bool build_cache = false;
  app.add_option("--config", config_path, "YAML configuration (see configs/README.md)");
  app.add_option("--set", overrides, "override a key, e.g. --set agent.batch_size=64 (repeatable)");
  app.add_option("--out", out_dir, "run directory (default runs/<run.name>)");
  app.add_option("--resume", resume_dir, "continue a run from its last checkpoint");
  app.add_option("--sweep", sweep_path, "run a sweep spec (see docs/SWEEPS.md)");
  app.add_option("--evaluate", evaluate_dir,
                 "run a finished run's policy, without learning, on the test days of its configuration "
                 "with the --set overrides; writes --out");
  app.add_option("--jobs", jobs, "trials run at once by a sweep")->check(CLI::Range(1, 1024));
  app.add_flag("--overwrite", overwrite, "replace the run already in --out (default: refuse, exit 2)");
  app.add_flag("--quiet,-q", quiet, "no progress output");
  app.add_flag("--build-cache", build_cache,
               "with --config: build the run's reference-action caches and exit (under mpirun the ranks "
               "share the work)");
  app.add_flag("--dry-run", dry_run, "with --sweep: list the trials and what would run, run nothing");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }
  try {
    if (!sweep_path.empty()) {
#ifdef VVC_TRAINER_HAS_SWEEP
      vvc::apps::SweepArgs args;
      args.spec_path = sweep_path;
      args.jobs = jobs;
      args.out_dir = out_dir;
      args.trainer_exe = "/proc/self/exe";
      args.dry_run = dry_run;
      return vvc::apps::RunSweep(args);
#else
      std::cerr << "error: this build has no sweep support\n";
      return kExitBadInput;
#endif
    }
    if (build_cache) {
      if (config_path.empty() || !resume_dir.empty() || !evaluate_dir.empty() || !out_dir.empty()) {
        std::cerr << "error: --build-cache takes --config <file.yaml> (and --set overrides) only\n";
        return kExitBadInput;
      }
#ifdef VVC_TRAINER_HAS_SWEEP
      vvc::apps::YamlReader reader = vvc::apps::YamlReader::FromFile(config_path);
      for (const auto& o : overrides) reader.Override(o);
      const vvc::apps::TrainerConfig config = vvc::apps::LoadTrainerConfig(reader);
      vvc::apps::Cluster cluster;
      try {
        return vvc::apps::BuildCaches(config, cluster, quiet);
      } catch (const std::exception& e) {
        if (!cluster.uses_mpi()) throw;
        std::cerr << "error (rank " << cluster.rank() << "): " << e.what() << "\n";
        cluster.Abort(dynamic_cast<const vvc::core::InputError*>(&e) ? kExitBadInput : kExitFailed);
      }
#else
      std::cerr << "error: this build has no cache-build support\n";
      return kExitBadInput;
#endif
    }
    if (!evaluate_dir.empty()) {
      if (out_dir.empty() || !config_path.empty() || !resume_dir.empty()) {
        std::cerr << "error: --evaluate <run dir> takes --out <dir> (and --set overrides), not --config or "
                     "--resume\n";
        return kExitBadInput;
      }
      vvc::apps::EvaluateRequest request;
      request.run_dir = evaluate_dir;
      request.overrides = overrides;
      request.out_dir = out_dir;
      request.overwrite = overwrite;
      request.quiet = quiet;
      vvc::apps::RunEvaluation(request);
      std::printf("evaluation written: %s/days.csv, %s/summary.yaml\n", out_dir.c_str(), out_dir.c_str());
      return 0;
    }
    // SIGINT/SIGTERM from here on: the run finishes its step, checkpoints and
    // exits with 128 + signal (a signal during set-up stops it after step 1).
    const vvc::apps::StopSignals signals;
    vvc::apps::RunRequest request;
    request.quiet = quiet;
    request.overwrite = overwrite;
    if (!resume_dir.empty()) {
      if (overwrite) {
        std::cerr << "error: --overwrite replaces a run; --resume continues one: give one of them\n";
        return kExitBadInput;
      }
      if (!config_path.empty()) {
        std::cerr << "error: --resume takes the run's own config.yaml; do not combine it with --config\n";
        return kExitBadInput;
      }
      request.config = vvc::apps::LoadResumeConfig(resume_dir, overrides);
      request.out_dir = resume_dir;
      request.resume = true;
    } else {
      if (config_path.empty()) {
        std::cerr << "error: give --config <file.yaml> (or --resume <run dir>, --sweep <spec.yaml>)\n";
        return kExitBadInput;
      }
      vvc::apps::YamlReader reader = vvc::apps::YamlReader::FromFile(config_path);
      for (const auto& o : overrides) reader.Override(o);
      request.config = vvc::apps::LoadTrainerConfig(reader);
      request.out_dir = out_dir.empty() ? "runs/" + request.config.run.name : out_dir;
    }
    const vvc::apps::RunOutcome outcome = vvc::apps::RunTraining(request);
    if (outcome == vvc::apps::RunOutcome::kDone) {
      std::printf("run finished: %s\n", request.out_dir.c_str());
      return 0;
    }
    if (outcome == vvc::apps::RunOutcome::kInterrupted) {
      std::fprintf(stderr, "interrupted: checkpoint written; continue with: trainer --resume %s\n",
                   request.out_dir.c_str());
      return 128 + vvc::apps::StopSignal();
    }
    return kExitFailed;
  } catch (const vvc::core::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const vvc::core::IoError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFailed;
  }
}
