#!/usr/bin/env bash
# Builds the libFuzzer harnesses with clang (ASan + UBSan) and runs each for a
# bounded time on a copy of its seed corpus (tests/fuzz/corpus/<name>).
# A crash fails the script and leaves the input in build-fuzz/artifacts/; add
# it to the corpus and a regression test.
# Usage: scripts/fuzz.sh [seconds per harness, default 20]
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER=${1:-20}
BUILD=build-fuzz
CC=clang CXX=clang++ cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVVC_FUZZ=ON \
  -DVVC_WITH_TORCH=OFF -DVVC_BUILD_PYTHON=OFF -DVVC_BUILD_TESTS=OFF -DVVC_BUILD_BENCH=OFF >/dev/null
ninja -C "$BUILD" -j "${VVC_JOBS:-2}" fuzz_matpower fuzz_npy fuzz_config fuzz_sweep_spec fuzz_opendss
mkdir -p "$BUILD/artifacts"
for name in matpower npy config sweep_spec opendss; do
  work="$BUILD/corpus-$name"
  rm -rf "$work" && mkdir -p "$work" && cp tests/fuzz/corpus/$name/* "$work/"
  echo "fuzz: $name for ${SECONDS_PER}s"
  "$BUILD/bin/fuzz_$name" -max_total_time="$SECONDS_PER" -max_len=8192 -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="$BUILD/artifacts/$name-" -print_final_stats=1 "$work" 2>"$BUILD/fuzz_$name.log" \
    || { tail -40 "$BUILD/fuzz_$name.log"; echo "fuzz: $name FAILED"; exit 1; }
  grep -E "stat::number_of_executed_units|Done" "$BUILD/fuzz_$name.log" | tail -2
done
echo "fuzz: all harnesses ran without a crash"
