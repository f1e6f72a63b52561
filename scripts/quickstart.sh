#!/usr/bin/env bash
# The README's main job: install the dependencies, build, and run a short
# demonstration on the built-in 33-bus feeder.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
if [ -x build/bin/trainer ] && [ -f configs/quickstart.yaml ]; then
  # The demonstration replaces its own previous run (trainer refuses that
  # without --overwrite, to protect real runs).
  build/bin/trainer --config configs/quickstart.yaml --out runs/quickstart --overwrite
  # Its figures: testing reward, loss and violations per day against the
  # baselines evaluated beside it (MBO, WMBO).
  build/bin/report runs/quickstart --out runs/quickstart/report
  echo "open runs/quickstart/report/comparison_ieee33.png (numbers: runs/quickstart/summary.yaml)"
else
  build/bin/powerflow --builtin ieee33 --verbose
fi
