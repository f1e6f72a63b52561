#!/usr/bin/env bash
# Configures and builds vvc into build/ (executables in build/bin).
# Usage: scripts/build.sh [extra cmake arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${VVC_BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
# LibTorch translation units need ~1.5 GB each; two jobs fit the 2-core machine.
ninja -C "$BUILD_DIR" -j "${VVC_JOBS:-2}"
