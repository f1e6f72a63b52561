#!/usr/bin/env bash
# CI: the tiny sweep configs/sweep_ci.yaml end to end through the report, on 2
# local slots and under Open MPI with 2 ranks on localhost, then a relaunch
# that must find every trial done. Usage: scripts/ci_sweep.sh [build dir]
# A missing trainer or report is a failure: the test command builds both.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
TRAINER=$BUILD/bin/trainer
REPORT=$BUILD/bin/report
PY=/usr/bin/python3  # Debian's, with matplotlib (scripts/setup.sh)
[ -x "$TRAINER" ] || { echo "ci_sweep: FAILED: $TRAINER is not built"; exit 1; }
[ -x "$REPORT" ] || { echo "ci_sweep: $REPORT is missing"; exit 1; }
OUT=$(mktemp -d /tmp/vvc-ci-sweep-XXXXXX)
trap 'rm -rf "$OUT"' EXIT
fail() { echo "ci_sweep: FAILED: $*" >&2; exit 1; }

# index.csv: every one of the $2 trials done; with $3 ranks, trial i on rank i % $3.
check_index() {
  "$PY" - "$1" "$2" "$3" <<'PYEOF' || fail "index $1"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
n, ranks = int(sys.argv[2]), int(sys.argv[3])
assert len(rows) == n, f"{len(rows)} trials, expected {n}"
for i, r in enumerate(rows):
    assert r["status"] == "done", f"{r['trial']}: {r['status']} {r['message']}"
    assert int(r["rank"]) == i % ranks, f"{r['trial']}: rank {r['rank']}"
print(f"ci_sweep: {sys.argv[1]}: {n} trials done")
PYEOF
}

SECONDS=0
echo "ci_sweep: local sweep, --jobs 2"
"$TRAINER" --sweep configs/sweep_ci.yaml --jobs 2 --out "$OUT/local" 2> "$OUT/local.log" ||
  { cat "$OUT/local.log"; fail "local sweep"; }
check_index "$OUT/local/index.csv" 5 1

echo "ci_sweep: relaunch: every trial must be found done"
"$TRAINER" --sweep configs/sweep_ci.yaml --jobs 2 --out "$OUT/local" 2> "$OUT/again.log" || fail "relaunch"
if grep -q "start " "$OUT/again.log"; then cat "$OUT/again.log"; fail "the relaunch started trials"; fi
[ "$(grep -c ',found done$' "$OUT/local/index.csv")" = 5 ] || fail "relaunch index"

echo "ci_sweep: Open MPI, 2 ranks x 1 job"
MPI_FLAGS=(--oversubscribe)
if [ "$(id -u)" = 0 ]; then MPI_FLAGS+=(--allow-run-as-root); fi
mpirun "${MPI_FLAGS[@]}" --bind-to none -np 2 "$TRAINER" --sweep configs/sweep_ci.yaml --jobs 1 --out "$OUT/mpi" \
  > "$OUT/mpi.log" 2>&1 || { cat "$OUT/mpi.log"; fail "MPI sweep"; }
check_index "$OUT/mpi/index.csv" 5 2
grep -q "^\[sweep rank 1\] start wm_sac-lambda0.5 " "$OUT/mpi.log" || { cat "$OUT/mpi.log"; fail "rank 1 did not run its share"; }

echo "ci_sweep: report"
"$REPORT" "$OUT/local" --out "$OUT/report" || fail "report"
for f in comparison lambda lambda_days error; do
  png="$OUT/report/${f}_ieee33.png"
  [ "$(head -c 8 "$png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "$png is not a PNG"
done
for row in "| wm_sac-lambda0.5 |" "| mbo |" "| sac |" "| 1 | 1 |" "| SAC | 1 |" "| WM-SAC (λ="; do
  grep -qF "$row" "$OUT/report/summary.md" || { cat "$OUT/report/summary.md"; fail "summary.md lacks '$row'"; }
done
echo "ci_sweep: passed in ${SECONDS}s"
