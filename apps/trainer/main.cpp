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

#include "build_cache.h"
#include "commands.h"
#include "stop_signals.h"
#include "sweep.h"
#include "vvc/agents/learner.h"
#include "vvc/core/blas_threads.h"
#include "vvc/core/error.h"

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
      vvc::apps::SweepArgs args;
      args.spec_path = sweep_path;
      args.jobs = jobs;
      args.out_dir = out_dir;
      args.trainer_exe = "/proc/self/exe";
      args.dry_run = dry_run;
      return vvc::apps::RunSweep(args);
    }
    if (build_cache) {
      if (config_path.empty() || !resume_dir.empty() || !evaluate_dir.empty() || !out_dir.empty()) {
        std::cerr << "error: --build-cache takes --config <file.yaml> (and --set overrides) only\n";
        return kExitBadInput;
      }
      const vvc::apps::TrainerConfig config = vvc::apps::LoadConfigFile(config_path, overrides);
      vvc::apps::Cluster cluster;
      try {
        return vvc::apps::BuildCaches(config, cluster, quiet);
      } catch (const vvc::apps::BuildFailed& e) {
        if (!cluster.uses_mpi()) throw;
        // Every rank knows: each says so and ends normally (MPI_Finalize).
        if (cluster.rank() == 0) std::cerr << "error: " << e.what() << "\n";
        return kExitFailed;
      } catch (const std::exception& e) {
        if (!cluster.uses_mpi()) throw;
        std::cerr << "error (rank " << cluster.rank() << "): " << e.what() << "\n";
        cluster.Abort(dynamic_cast<const vvc::core::InputError*>(&e) ? kExitBadInput : kExitFailed);
      }
    }
    if (!evaluate_dir.empty()) {
      if (out_dir.empty() || !config_path.empty() || !resume_dir.empty()) {
        std::cerr << "error: --evaluate <run dir> takes --out <dir> (and --set overrides), not --config or "
                     "--resume\n";
        return kExitBadInput;
      }
      vvc::apps::EvaluateCommand command;
      command.run_dir = evaluate_dir;
      command.overrides = overrides;
      command.out_dir = out_dir;
      command.overwrite = overwrite;
      command.quiet = quiet;
      command.argv = argv;
      vvc::apps::Evaluate(command);
      std::printf("evaluation written: %s/days.csv, %s/summary.yaml\n", out_dir.c_str(), out_dir.c_str());
      return 0;
    }
    // SIGINT/SIGTERM from here on: the run finishes its step, checkpoints and
    // exits with 128 + signal (a signal during set-up stops it after step 1).
    const vvc::apps::StopSignals signals;
    vvc::apps::TrainCommand command;
    command.quiet = quiet;
    if (!resume_dir.empty()) {
      if (overwrite) {
        std::cerr << "error: --overwrite replaces a run; --resume continues one: give one of them\n";
        return kExitBadInput;
      }
      if (!config_path.empty()) {
        std::cerr << "error: --resume takes the run's own config.yaml; do not combine it with --config\n";
        return kExitBadInput;
      }
      command.config = vvc::apps::LoadResumeConfig(resume_dir, overrides);
      command.out_dir = resume_dir;
      command.mode = vvc::experiment::RunDirectory::Mode::kResume;
    } else {
      if (config_path.empty()) {
        std::cerr << "error: give --config <file.yaml> (or --resume <run dir>, --sweep <spec.yaml>)\n";
        return kExitBadInput;
      }
      command.config = vvc::apps::LoadConfigFile(config_path, overrides);
      command.out_dir = out_dir.empty() ? "runs/" + command.config.run.name : out_dir;
      command.mode = overwrite ? vvc::experiment::RunDirectory::Mode::kOverwrite
                               : vvc::experiment::RunDirectory::Mode::kNew;
    }
    command.config.experiment.training.test_nan_at_update = vvc::apps::TestNanAtUpdateFromEnvironment();
    if (command.config.experiment.portable) vvc::apps::MakeArithmeticPortable(argv);
    // The process-wide compute settings the run's learner uses (one OpenBLAS
    // thread, agent.threads for LibTorch, the allocator's thresholds, the
    // tensors' caching allocator).
    vvc::agents::SetComputeThreads(command.config.experiment.compute_threads);
    vvc::agents::UseCachingTensorAllocator();
    return vvc::apps::Train(command);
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
