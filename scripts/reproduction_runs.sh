#!/usr/bin/env bash
# The long runs of docs/REPRODUCTION.md, one sweep after the other on this
# machine's 2 cores (about 12 hours in all for the paper's, then the safety
# sweeps of docs/SAFETY.md, the experiment axes of docs/EXPERIMENT_AXES.md and
# the three-phase comparison of docs/THREE_PHASE.md), each resumable: run the script
# again after a stop and finished trials are skipped, interrupted ones resume
# from their last checkpoint. Finished trials' records are copied into
# docs/reproduction/runs/<sweep>/ (scripts/collect_records.sh) every 10
# minutes and after each sweep, for a commit; in a fresh checkout those
# committed records mark the trials done, so only the rest is run.
#
#   nohup scripts/reproduction_runs.sh > runs/reproduction.log 2>&1 &
#   kill -TERM $(pgrep -o -f scripts/reproduction_runs.sh)   # the script (its oldest process: the
#                                      # collector subshells share its command line) stops the
#                                      # running sweep cleanly (its trials checkpoint)
#
# Options: --build DIR (default build), --runs DIR (default runs), --only
# LIST (comma-separated sweep names, run in that order; default all, in the
# order below), --configs DIR (where <sweep>.yaml is, default configs),
# --records DIR (where the records go, default docs/reproduction/runs).
set -euo pipefail
# The whole script is one block, read before it runs: editing this file (a git
# pull) while it runs hours of sweeps cannot change what the running one does.
{
cd "$(dirname "$0")/.."
BUILD=build
RUNS=runs
ONLY=""
CONFIGS=configs
RECORDS=docs/reproduction/runs
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) BUILD=$2; shift 2 ;;
    --runs) RUNS=$2; shift 2 ;;
    --only) ONLY=$2; shift 2 ;;
    --configs) CONFIGS=$2; shift 2 ;;
    --records) RECORDS=$2; shift 2 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "reproduction_runs.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
SWEEPS=(sweep_lambda_ieee33 sweep_compare_ieee33 sweep_compare_ieee69 sweep_compare_ieee118
        sweep_lambda_ieee69 sweep_lambda_ieee118 sweep_safety_ieee33 sweep_safety_ieee69 sweep_safety_ieee118
        sweep_per_line_ieee33 sweep_per_line_ieee69 sweep_tie_ieee33 sweep_volt_var_ieee33 sweep_volt_var_ieee69
        sweep_topology_ieee33 sweep_lambda_ieee123 sweep_compare_ieee123)
child=0
collector=0
trap 'if [[ $collector -ne 0 ]]; then kill "$collector" 2>/dev/null; fi
      if [[ $child -ne 0 ]]; then kill -TERM "$child" 2>/dev/null; wait "$child"; fi; exit 143' TERM INT
if [[ -n "$ONLY" ]]; then IFS=, read -r -a SWEEPS <<< "$ONLY"; fi
for sweep in "${SWEEPS[@]}"; do
  if [[ ! -f "$CONFIGS/$sweep.yaml" ]]; then
    echo "reproduction_runs.sh: no sweep $sweep ($CONFIGS/$sweep.yaml not found)" >&2
    exit 2
  fi
done
for sweep in "${SWEEPS[@]}"; do
  echo "reproduction_runs: $sweep ($(date -u +%FT%TZ))"
  records="$RECORDS/$sweep"
  # Trials finished in an earlier checkout: their committed records are
  # enough for the sweep to skip them (status.txt "done") and for its report.
  for trial in "$records"/trials/*/; do
    [[ -d "$trial" ]] || continue
    dest="$RUNS/$sweep/trials/$(basename "$trial")"
    if [[ ! -e "$dest" ]]; then mkdir -p "$dest" && cp "$trial"/* "$dest"/; fi
  done
  # Reference-action caches another sweep built (files named by a hash of
  # feeder, model and scenario, written whole by a rename): a sweep of the
  # same feeder reads them instead of solving its 2 x 29,760 OPFs again.
  mkdir -p "$RUNS/$sweep/refcache"
  for cache in "$RUNS"/*/refcache/*.refcache; do
    [[ -f "$cache" ]] || continue
    dest="$RUNS/$sweep/refcache/$(basename "$cache")"
    [[ -e "$dest" ]] || ln "$cache" "$dest" 2>/dev/null || cp "$cache" "$dest"
  done
  "$BUILD/bin/trainer" --sweep "$CONFIGS/$sweep.yaml" --jobs 2 --out "$RUNS/$sweep" &
  child=$!
  # Copy the records of finished trials every 10 minutes, so that a session
  # ending mid-sweep leaves them in the working tree for a commit.
  # Its sleep goes with it when it is stopped (no orphan left holding the log).
  ( sleeper=0
    trap 'kill "$sleeper" 2>/dev/null; exit 0' TERM
    while true; do
      sleep 600 &
      sleeper=$!
      wait "$sleeper"
      if [[ -f "$RUNS/$sweep/index.csv" ]]; then
        scripts/collect_records.sh "$RUNS/$sweep" "$records" > /dev/null 2>&1 || true  # next time, then
      fi
    done ) &
  collector=$!
  status=0
  wait "$child" || status=$?
  child=0
  kill "$collector" 2>/dev/null || true
  collector=0
  if [[ $status -ne 0 ]]; then
    echo "reproduction_runs: $sweep ended with exit $status; stopping (run the script again to resume)" >&2
    exit "$status"
  fi
  scripts/collect_records.sh "$RUNS/$sweep" "$records"
done
echo "reproduction_runs: all sweeps done ($(date -u +%FT%TZ))"
exit 0
}
