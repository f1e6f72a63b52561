#!/usr/bin/env bash
# CI: a real single-node Slurm (Debian's slurm-wlm and munge) running
# docs/slurm_sweep.sbatch as users do. Starts its own munged, slurmctld and
# slurmd (localhost controller and node, 2 CPUs, private ports, state and
# logs in a temporary directory) and stops them at the end, whatever happens.
#   1. the template as 1 task x 2 CPUs: cache step, sweep, report;
#   2. the template as 2 PMIx ranks x 1 CPU;
#   3. preemption: a time limit with --signal=TERM@<s> ending mid-trial stops
#      every trial with its checkpoint (status interrupted, no temporary
#      files, index.csv saying so); the same sbatch again resumes, and the
#      finished sweep's days equal an uninterrupted sweep's, byte for byte;
#   4. scancel mid-trial: the same clean stop.
# Usage: scripts/ci_slurm.sh [build dir] [--figures]. Where the daemons
# cannot run (not root, no packages and no way to install them), it says so
# and exits 0: never a silent pass. --figures runs, instead of the tests, the
# wall-time measurements of docs/SWEEPS.md (cache build and sweep on 1 and 2
# ranks through Slurm, about 5 minutes) and prints their table.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
BUILD=${1:-build}
FIGURES=${2:-}
TRAINER=$ROOT/$BUILD/bin/trainer
REPORT=$ROOT/$BUILD/bin/report
PY=/usr/bin/python3
[ -x "$TRAINER" ] || { echo "ci_slurm: FAILED: $TRAINER is not built"; exit 1; }
[ -x "$REPORT" ] || { echo "ci_slurm: FAILED: $REPORT is not built"; exit 1; }
fail() { echo "ci_slurm: FAILED: $*" >&2; exit 1; }
skip() { echo "ci_slurm: SKIPPED (not a pass): $*"; exit 0; }

APT_LOG=/tmp/vvc-ci-slurm-apt.log
if [ "$(id -u)" != 0 ]; then skip "the Slurm daemons need root here (slurmd runs jobs as their users)"; fi
if ! command -v slurmctld > /dev/null || ! command -v slurmd > /dev/null || ! command -v munged > /dev/null; then
  echo "ci_slurm: installing slurm-wlm and munge (Debian packages)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q slurm-wlm munge > "$APT_LOG" 2>&1 ||
    { apt-get update -qq && apt-get install -y -q slurm-wlm munge > "$APT_LOG" 2>&1; } ||
    { tail -5 "$APT_LOG"; skip "slurm-wlm and munge cannot be installed on this machine"; }
fi

WORK=$(mktemp -d /tmp/vvc-ci-slurm-XXXXXX)
PIDS=()
cleanup() {
  for pid in "${PIDS[@]}"; do kill "$pid" 2> /dev/null || true; done
  for pid in "${PIDS[@]}"; do wait "$pid" 2> /dev/null || true; done
  if [ -n "${VVC_CI_SLURM_KEEP:-}" ]; then echo "ci_slurm: kept $WORK"; else rm -rf "$WORK"; fi
}
trap cleanup EXIT
SECONDS=0

# ---- munge and Slurm, private to this run ----------------------------------
mkdir -p "$WORK/munge" "$WORK/state" "$WORK/spool" "$WORK/jobs"
chmod 700 "$WORK/munge"
dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$WORK/munge/munge.key"
SOCKET=$WORK/munge/munge.socket
munged --force --foreground --key-file="$WORK/munge/munge.key" --socket="$SOCKET" \
  --pid-file="$WORK/munge/munged.pid" --seed-file="$WORK/munge/seed" --log-file="$WORK/munge/munged.log" \
  > "$WORK/munge/munged.out" 2>&1 &
PIDS+=($!)
PORT=$((20000 + RANDOM % 20000))
export SLURM_CONF=$WORK/slurm.conf
cat > "$SLURM_CONF" << EOF
ClusterName=vvcci
SlurmctldHost=localhost
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$SOCKET
CredType=cred/munge
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
KillWait=30
InactiveLimit=0
MinJobAge=3600
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=ci Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
for _ in $(seq 50); do [ -S "$SOCKET" ] && break; sleep 0.1; done
[ -S "$SOCKET" ] || { cat "$WORK/munge/munged.log"; skip "munged did not start"; }
slurmctld -D -i > "$WORK/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D -N localhost > "$WORK/slurmd.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do
  state=$(sinfo -h -N -o %T 2> /dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.2
done
[ "$state" = idle ] || { cat "$WORK"/slurm*.out "$WORK"/slurm*.log 2> /dev/null; skip "the Slurm daemons did not start (node state '$state')"; }
echo "ci_slurm: Slurm $(sinfo -V | cut -d' ' -f2) up on localhost (2 CPUs) in ${SECONDS}s"

# ---- the sweeps ---------------------------------------------------------------
# The sweep of every job: WM-SAC at two lambdas on the 33-bus feeder, a
# checkpoint every day. spec NAME DAYS HIDDEN UPDATES [CACHE_DIR] writes the
# sweep's base config NAME-base.yaml (the cache step's config: the caches
# depend on its scenario) and its spec NAME.yaml. The long sweeps' trials
# (about 45-60 s each on the AVX-512 machine) outlast the wait for Slurm's
# signal, and share one reference cache.
spec() {
  local name=$1 days=$2 hidden=$3 updates=$4 cache=${5:-}
  cat > "$WORK/$name-base.yaml" << EOF
run: {name: $name, seed: 0, checkpoint_every_days: 1, export_policy: false}
network: {feeder: ieee33}
scenario: {train_days: $days, test_days: 1}
algorithm: {name: wm_sac, lambda: 0.3}
agent: {hidden: [$hidden, $hidden], batch_size: 128, buffer_size: 2000, initial_random_steps: 48,
        updates_per_step: $updates}
EOF
  printf 'base: %s\nalgorithm: [wm_sac]\nlambda: [0.1, 0.5]\n' "$WORK/$name-base.yaml" > "$WORK/$name.yaml"
  # A sweep gives its trials <out>/refcache unless its spec sets another.
  if [ -n "$cache" ]; then printf 'set:\n  algorithm.cache_dir: %s\n' "$cache" >> "$WORK/$name.yaml"; fi
  echo "$WORK/$name.yaml"
}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 TRAINER REPORT

# sbatch of the template; echoes the job id.
submit() {  # name spec out cache_config sbatch-options...
  local name=$1 spec_file=$2 out=$3 cache=$4
  shift 4
  SPEC=$spec_file OUT=$out CACHE_CONFIG=$cache sbatch --parsable --output="$WORK/jobs/$name.out" "$@" \
    docs/slurm_sweep.sbatch
}

# Waits for job $1 to end (at most $2 s) and echoes "JobState ExitCode".
wait_job() {
  local state=""
  for _ in $(seq $(($2 * 5))); do
    state=$(scontrol show job "$1" 2> /dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2)
    # SIGNALING: Slurm delivering a signal (the time limit's warning), on the way to an end.
    case $state in PENDING | CONFIGURING | RUNNING | SIGNALING | COMPLETING | STAGE_OUT | "") sleep 0.2 ;;
      *) break ;;
    esac
  done
  echo "$state $(scontrol show job "$1" | grep -o ' ExitCode=[0-9:]*' | cut -d= -f2)"
}

# Runs job NAME to its end and checks that it completed (exit 0).
run_job() {  # name spec out cache_config sbatch-options...
  local name=$1 job result
  job=$(submit "$@")
  result=$(wait_job "$job" 600)
  [ "$result" = "COMPLETED 0:0" ] || { cat "$WORK/jobs/$name.out"; fail "job $name ended '$result'"; }
}

# index.csv: every trial's status is $2; prints the trials' lines.
check_index() {
  "$PY" - "$1" "$2" << 'PYEOF' || fail "index $1"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert rows, "no trials"
for r in rows:
    assert r["status"] == sys.argv[2], f"{r['trial']}: {r['status']} ({r['message']}), expected {sys.argv[2]}"
    print(f"ci_slurm:   {r['trial']}: {r['status']} (rank {r['rank']}, {r['wall_seconds']} s) {r['message']}")
PYEOF
}

# Waits until both trials of sweep $1 (job name $2) have written a checkpoint.
wait_checkpoints() {
  for _ in $(seq 1200); do
    [ "$(find "$1/trials" -maxdepth 2 -name checkpoint.bin 2> /dev/null | wc -l)" -ge 2 ] && return 0
    sleep 0.1
  done
  cat "$WORK/jobs/$2.out"
  fail "$1: not every trial wrote a checkpoint within 120 s"
}

# Both trials of sweep $1 stopped cleanly: status interrupted, a checkpoint,
# no temporary file left, and index.csv saying they resume from it.
check_clean_stop() {
  local stopped=0
  for trial in "$1"/trials/*/; do
    local status
    status=$(head -1 "$trial/status.txt")
    [ "$status" = interrupted ] || fail "$trial: status '$status' after the stop (the trials must outlast it)"
    [ -f "$trial/checkpoint.bin" ] || fail "$trial: interrupted without a checkpoint"
    if compgen -G "$trial/*.tmp.*" > /dev/null; then fail "$trial: temporary files left: $(ls "$trial")"; fi
    stopped=$((stopped + 1))
  done
  [ "$stopped" = 2 ] || fail "$1: $stopped trials, expected 2"
  "$PY" - "$1/index.csv" << 'PYEOF' || fail "$1/index.csv after the stop"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) == 2, rows
for r in rows:
    assert r["status"] == "interrupted", f"{r['trial']}: {r['status']}"
    assert r["message"] == "stopped by the sweep; resumes from its checkpoint", f"{r['trial']}: {r['message']}"
PYEOF
}

same_days() {  # the days.csv of both trials of $1 and $2
  local n=0
  for trial in "$1"/trials/*/; do
    local name
    name=$(basename "$trial")
    cmp -s "$trial/days.csv" "$2/trials/$name/days.csv" || fail "$name: days.csv differs between $1 and $2"
    n=$((n + 1))
  done
  [ "$n" = 2 ] || fail "$1: $n trials, expected 2"
}

# ---- --figures: wall times through Slurm -------------------------------------
# One sweep spec, four WM-SAC trials on the 118-bus feeder (30 days, 128x128
# networks), each job building its own reference cache with the template's
# cache step (one rank per CPU of the job) and then sweeping.
if [ "$FIGURES" = --figures ]; then
  cat > "$WORK/fig-base.yaml" << EOF
run: {name: fig, seed: 0, checkpoint_every_days: 10, export_policy: false}
network: {feeder: ieee118}
scenario: {train_days: 30, test_days: 1}
algorithm: {name: wm_sac, lambda: 0.2}
agent: {hidden: [128, 128], batch_size: 128, initial_random_steps: 96, updates_per_step: 2}
EOF
  printf 'base: %s\nlambda: [0.1, 0.2, 0.3, 0.5]\n' "$WORK/fig-base.yaml" > "$WORK/fig.yaml"
  cpu=$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2 | xargs)
  isa=$(grep -qw avx512f /proc/cpuinfo && echo AVX-512 || echo AVX2)
  echo "| job | cache ranks | cache build (s) | sweep (s) | job (s) |"
  echo "|---|---|---|---|---|"
  for layout in "1 1" "1 2" "2 1"; do
    set -- $layout
    name=fig-$1x$2
    t0=$SECONDS
    run_job "$name" "$WORK/fig.yaml" "$WORK/$name" "$WORK/fig-base.yaml" --nodes=1 --ntasks-per-node="$1" \
      --cpus-per-task="$2" --time=30
    job=$((SECONDS - t0))
    check_index "$WORK/$name/index.csv" done > /dev/null
    # The cache lines ("no cache file (2 ranks, 3.1 s, ..." or, on one rank,
    # "no cache file: computed and wrote <file> (6.2 s)") and the sweep's last
    # progress line ("... | 1m14s elapsed").
    read -r ranks cache sweep < <("$PY" - "$WORK/jobs/$name.out" << 'PYEOF'
import re, sys
text = open(sys.argv[1]).read()
ranks, cache = 1, 0.0
for m in re.finditer(r"no cache file(?: \((\d+) ranks?, ([\d.]+) s|: computed and wrote \S+ \(([\d.]+) s\))", text):
    if m.group(1):
        ranks, cache = int(m.group(1)), cache + float(m.group(2))
    else:
        cache += float(m.group(3))
m = re.findall(r"\| (?:(\d+)m)?(\d+)s elapsed\n", text)[-1]
print(ranks, f"{cache:.1f}", int(m[0] or 0) * 60 + int(m[1]))
PYEOF
    )
    echo "| $1 task(s) x $2 CPU(s) | $ranks | $cache | $sweep | $job |"
  done
  echo "machine: $cpu ($isa), $(nproc) cores; Slurm $(sinfo -V | cut -d' ' -f2)"
  exit 0
fi

SHORT=$(spec short 2 32 1)
echo "ci_slurm: 1. the template, 1 task x 2 CPUs (cache step, sweep, report)"
t0=$SECONDS
run_job one "$SHORT" "$WORK/one" "$WORK/short-base.yaml" --nodes=1 --ntasks-per-node=1 \
  --cpus-per-task=2 --time=10
check_index "$WORK/one/index.csv" done
[ -s "$WORK/one/report/summary.md" ] || fail "job 1 made no report"
compgen -G "$WORK/one/refcache/*.refcache" > /dev/null || fail "job 1's cache step wrote no cache"
grep -q "no cache file (2 ranks" "$WORK/jobs/one.out" || fail "job 1's cache step did not use both CPUs"
echo "ci_slurm:   job 1 took $((SECONDS - t0)) s"

echo "ci_slurm: 2. the template, 2 PMIx ranks x 1 CPU (cache step, sweep, report)"
t0=$SECONDS
run_job two "$SHORT" "$WORK/two" "$WORK/short-base.yaml" --nodes=1 --ntasks-per-node=2 \
  --cpus-per-task=1 --time=10
check_index "$WORK/two/index.csv" done
grep -q "\[sweep rank 1\] start" "$WORK/jobs/two.out" || { cat "$WORK/jobs/two.out"; fail "rank 1 ran no trial"; }
[ -s "$WORK/two/report/summary.md" ] || fail "job 2 made no report"
grep -q "no cache file (2 ranks" "$WORK/jobs/two.out" || fail "job 2's cache step did not use both CPUs"
diff <(cd "$WORK/one/refcache" && ls) <(cd "$WORK/two/refcache" && ls) > /dev/null ||
  fail "the cache directories of jobs 1 and 2 hold different files"
for f in "$WORK/one/refcache"/*.refcache; do
  cmp -s "$f" "$WORK/two/refcache/$(basename "$f")" || fail "$(basename "$f") differs between jobs 1 and 2"
done
same_days "$WORK/one" "$WORK/two"
echo "ci_slurm:   job 2 took $((SECONDS - t0)) s"

LONG=$(spec long 12 256 16 "$WORK/longcache")
echo "ci_slurm: 3. preemption: the sbatch's --signal=TERM@<s> before a time limit, then the same sbatch again"
t0=$SECONDS
run_job whole "$LONG" "$WORK/whole" "" --nodes=1 --ntasks-per-node=2 --cpus-per-task=1 --time=10
check_index "$WORK/whole/index.csv" done
echo "ci_slurm:   the uninterrupted sweep (2 ranks) took $((SECONDS - t0)) s"
t0=$SECONDS
JOB=$(submit cut "$LONG" "$WORK/cut" "" --nodes=1 --ntasks-per-node=1 --cpus-per-task=2 --time=10 \
  --signal=TERM@110)
wait_checkpoints "$WORK/cut" cut
# The time limit brought to 1-2 minutes from now, mid-trial: Slurm's next
# time check (every 30 s) sends the warning signal, as it does 110 s before
# any limit.
scontrol update JobId="$JOB" TimeLimit=$(((SECONDS - t0) / 60 + 2))
result=$(wait_job "$JOB" 300)
echo "ci_slurm:   the job stopped by its time limit's signal ended '$result' after $((SECONDS - t0)) s"
[ "$result" = "FAILED 143:0" ] || {
  cat "$WORK/jobs/cut.out"
  fail "the stopped job ended '$result', expected 'FAILED 143:0' (the trainer's 143, before the limit)"
}
check_clean_stop "$WORK/cut"
t0=$SECONDS
run_job resume "$LONG" "$WORK/cut" "" --nodes=1 --ntasks-per-node=1 --cpus-per-task=2 --time=10
check_index "$WORK/cut/index.csv" done
same_days "$WORK/whole" "$WORK/cut"
[ -s "$WORK/cut/report/summary.md" ] || fail "the resubmitted job made no report"
echo "ci_slurm:   the resubmitted job took $((SECONDS - t0)) s"

echo "ci_slurm: 4. scancel mid-trial"
JOB=$(submit cancel "$LONG" "$WORK/cancel" "" --nodes=1 --ntasks-per-node=1 --cpus-per-task=2 --time=10)
wait_checkpoints "$WORK/cancel" cancel
scancel "$JOB"
result=$(wait_job "$JOB" 120)
[ "${result%% *}" = CANCELLED ] || { cat "$WORK/jobs/cancel.out"; fail "the cancelled job ended '$result'"; }
check_clean_stop "$WORK/cancel"
echo "ci_slurm: passed in ${SECONDS}s"
