#!/usr/bin/env bash
# Builds vvc and runs every test (CTest). Installs missing dependencies first.
# Tests read reference data from ../shared/data beside the checkout.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
cd build
ctest --output-on-failure -j 2 --timeout 900
