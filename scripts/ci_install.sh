#!/usr/bin/env bash
# CI: the installable package, and one experiment through its three doors.
# Installs <build> into a temporary prefix, builds examples/cpp against the
# installed CMake package (find_package(vvc CONFIG)), then runs the short
# experiment of configs/example_short.yaml three ways -- the installed
# trainer, vvc.train with the equivalent dict, the installed-package example
# -- and requires the same days.csv from all three, byte for byte.
# Usage: scripts/ci_install.sh [build dir]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
PY=/usr/bin/python3
PREFIX=$(mktemp -d /tmp/vvc-prefix-XXXXXX)
WORK=$(mktemp -d /tmp/vvc-doors-XXXXXX)
trap 'rm -rf "$PREFIX" "$WORK"' EXIT
fail() { echo "ci_install: FAILED: $*" >&2; exit 1; }
start=$(date +%s)

cmake --install "$BUILD" --prefix "$PREFIX" > "$WORK/install.log" || { tail -20 "$WORK/install.log"; fail "install"; }
for f in lib/cmake/vvc/vvcConfig.cmake include/vvc/experiment/experiment.h bin/trainer bin/vvc-opf-worker; do
  [ -e "$PREFIX/$f" ] || fail "the installation lacks $f"
done
echo "ci_install: installed into $PREFIX"
cmake -S examples/cpp -B "$WORK/example" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$PREFIX" \
  > "$WORK/example-configure.log" 2>&1 || { tail -20 "$WORK/example-configure.log"; fail "configure examples/cpp"; }
ninja -C "$WORK/example" > "$WORK/example-build.log" 2>&1 || { tail -20 "$WORK/example-build.log"; fail "build examples/cpp"; }
echo "ci_install: examples/cpp built against the installed package"

CACHE="$WORK/refcache"
# 1. The installed trainer (its worker beside it).
"$PREFIX/bin/trainer" --config configs/example_short.yaml --set "algorithm.cache_dir=$CACHE" \
  --out "$WORK/trainer" -q > "$WORK/trainer.log" 2>&1 || { tail -20 "$WORK/trainer.log"; fail "the trainer"; }
# 2. vvc.train with the equivalent dict, without a run directory.
PYTHONPATH="$BUILD/python" "$PY" - "$CACHE" "$WORK/python_days.csv" <<'PYEOF' || fail "vvc.train"
import math, sys
import vvc
config = {"run": {"name": "example_short", "checkpoint_every_days": 0, "export_policy": False},
          "scenario": {"train_days": 2, "test_days": 1},
          "agent": {"hidden": [32, 32], "initial_random_steps": 96, "updates_per_step": 1},
          "algorithm": {"cache_dir": sys.argv[1]}}
days = vvc.train(config, quiet=True).days
columns = list(days)
def cell(c, v):
    if c in ("day", "pf_failures"):
        return str(int(v))
    return "" if not math.isfinite(v) else "%.9g" % v
with open(sys.argv[2], "w") as f:
    f.write(",".join(columns) + "\n")
    for i in range(len(days["day"])):
        f.write(",".join(cell(c, days[c][i]) for c in columns) + "\n")
PYEOF
# 3. The example program on the installed libraries, building its own cache
#    (bit-identical for any number of workers) with the installed worker,
#    which the installed libvvc_opf.so finds in ../bin.
if ldd "$WORK/example/train_short" | grep libvvc_ | grep -v "$PREFIX/"; then
  fail "the example links vvc libraries from outside the installation"
fi
"$WORK/example/train_short" --days "$WORK/example_days.csv" --cache-dir "$WORK/example-refcache" \
  > "$WORK/example.log" 2>&1 || { tail -20 "$WORK/example.log"; fail "the example"; }

cmp "$WORK/trainer/days.csv" "$WORK/example_days.csv" || fail "the example's days differ from the trainer's"
cmp "$WORK/trainer/days.csv" "$WORK/python_days.csv" || fail "vvc.train's days differ from the trainer's"
echo "ci_install: the same days.csv from the trainer, vvc.train and the installed example" \
     "($(($(date +%s) - start)) s)"
