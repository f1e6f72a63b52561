#!/usr/bin/env bash
# Builds vvc and runs every test (CTest). Installs missing dependencies first.
# Tests read reference data from shared/data in the checkout's parent folder.
set -euo pipefail
cd "$(dirname "$0")/.."
# Each part says when it ended (seconds since the start), so that a slow one shows.
SECONDS=0
mark() { echo "test.sh: $1 done at ${SECONDS} s"; }
bash scripts/setup.sh
mark setup
bash scripts/build.sh
mark build
cd build
ctest --output-on-failure -j 2 --timeout 900
cd ..
mark ctest

# ThreadSanitizer build of the concurrent tests only (CTest label
# "concurrent"): replay buffer, thread pool, rollout pool.
# A data race makes the test binary exit non-zero, failing the run.
TSAN_TARGETS=(core_concurrent_tests grid_concurrent_tests)
cmake -S . -B build-tsan -G Ninja -DVVC_SANITIZER=thread -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DVVC_WITH_TORCH=OFF -DVVC_BUILD_PYTHON=OFF -DVVC_BUILD_BENCH=OFF >/dev/null
ninja -C build-tsan -j "${VVC_JOBS:-2}" "${TSAN_TARGETS[@]}"
(cd build-tsan && TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=1}" \
  ctest -L concurrent --output-on-failure -j 2 --timeout 600)
mark ThreadSanitizer

# AddressSanitizer + UndefinedBehaviorSanitizer over the unit tests of the
# libraries without LibTorch (core, grid, OPF, the experiment's core) and the
# apps' shared configuration and TensorBoard code.
ASAN_TARGETS=(core_tests grid_tests opf_tests experiment_core_tests app_common_tests)
cmake -S . -B build-asan -G Ninja -DVVC_SANITIZER=address -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DVVC_WITH_TORCH=OFF -DVVC_BUILD_PYTHON=OFF -DVVC_BUILD_BENCH=OFF >/dev/null
ninja -C build-asan -j "${VVC_JOBS:-2}" "${ASAN_TARGETS[@]}"
(cd build-asan && ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1" \
  ctest -L "core|grid|opf|experiment|apps" --output-on-failure -j 2 --timeout 900)
mark AddressSanitizer

# libFuzzer: the MATPOWER, .npy, config and sweep-spec readers, a bounded time each.
bash scripts/fuzz.sh "${VVC_FUZZ_SECONDS:-20}"
mark fuzz

# Formatting: every C++ file as clang-format (Google base, .clang-format) has it.
bash scripts/check_format.sh
mark format

# A tiny sweep end to end through the report, locally and under Open MPI.
bash scripts/ci_sweep.sh build
mark ci_sweep

# A real single-node Slurm: the sbatch template both ways, a time limit's
# stop and resume, scancel (installs and starts its own daemons).
bash scripts/ci_slurm.sh build
mark ci_slurm

# The installable package: installed into a temporary prefix, examples/cpp
# built against it, and one experiment's days equal from the trainer,
# vvc.train and the installed example.
bash scripts/ci_install.sh build
mark ci_install
