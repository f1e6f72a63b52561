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
# Usage: scripts/ci_slurm.sh [build dir]. Where the daemons cannot run (not
# root, no packages and no way to install them), it says so and exits 0:
# never a silent pass.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
BUILD=${1:-build}
TRAINER=$ROOT/$BUILD/bin/trainer
REPORT=$ROOT/$BUILD/bin/report
PY=/usr/bin/python3
[ -x "$TRAINER" ] || { echo "ci_slurm: FAILED: $TRAINER is not built"; exit 1; }
[ -x "$REPORT" ] || { echo "ci_slurm: FAILED: $REPORT is not built"; exit 1; }
fail() { echo "ci_slurm: FAILED: $*" >&2; exit 1; }
skip() { echo "ci_slurm: SKIPPED (not a pass): $*"; exit 0; }

if [ "$(id -u)" != 0 ]; then skip "the Slurm daemons need root here (slurmd runs jobs as their users)"; fi
if ! command -v slurmctld > /dev/null || ! command -v slurmd > /dev/null || ! command -v munged > /dev/null; then
  echo "ci_slurm: installing slurm-wlm and munge (Debian packages)"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge > /dev/null ||
    skip "slurm-wlm and munge cannot be installed on this machine"
fi

WORK=$(mktemp -d /tmp/vvc-ci-slurm-XXXXXX)
PIDS=()
cleanup() {
  for pid in "${PIDS[@]}"; do kill "$pid" 2> /dev/null || true; done
  for pid in "${PIDS[@]}"; do wait "$pid" 2> /dev/null || true; done
  rm -rf "$WORK"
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
  --pid-file="$WORK/munge/munged.pid" --seed-file="$WORK/munge/seed" --log-file="$WORK/munge/munged.log" &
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
# The sweep of every job: WM-SAC at two lambdas on the 33-bus feeder, tiny
# networks, a checkpoint every day. DAYS sets its length.
spec() {
  cat > "$WORK/$1.yaml" << EOF
base: $ROOT/configs/wm_sac_ieee33.yaml
set:
  run.checkpoint_every_days: 1
  run.export_policy: false
  scenario.train_days: $2
  scenario.test_days: 1
  agent.hidden: [32, 32]
  agent.batch_size: 32
  agent.buffer_size: 2000
  agent.initial_random_steps: 48
  agent.updates_per_step: 1
algorithm: [wm_sac]
lambda: [0.1, 0.5]
EOF
  echo "$WORK/$1.yaml"
}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 TRAINER REPORT

# sbatch of the template; waits for the job's end and echoes its exit code.
submit() {  # name spec out cache_config sbatch-options...
  local name=$1 spec_file=$2 out=$3 cache=$4
  shift 4
  set +e
  SPEC=$spec_file OUT=$out CACHE_CONFIG=$cache sbatch --wait --quiet --output="$WORK/jobs/$name.out" "$@" \
    docs/slurm_sweep.sbatch
  local code=$?
  set -e
  echo "$code"
}

# index.csv: every trial's status is $2; prints the trials' messages.
check_index() {
  "$PY" - "$1" "$2" << 'PYEOF' || fail "index $1"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert rows, "no trials"
for r in rows:
    assert r["status"] == sys.argv[2], f"{r['trial']}: {r['status']} ({r['message']}), expected {sys.argv[2]}"
    print(f"ci_slurm:   {r['trial']}: {r['status']} {r['message']}")
PYEOF
}

# Every trial of sweep $1 stopped cleanly: status.txt interrupted, a
# checkpoint, no temporary files left.
check_clean_stop() {
  local stopped=0
  for trial in "$1"/trials/*/; do
    [ -f "$trial/config.yaml" ] || continue
    local status
    status=$(head -1 "$trial/status.txt")
    [ "$status" = interrupted ] || [ "$status" = done ] || fail "$trial: status '$status' after the stop"
    if [ "$status" = interrupted ]; then
      stopped=$((stopped + 1))
      [ -f "$trial/checkpoint.bin" ] || fail "$trial: interrupted without a checkpoint"
    fi
    if compgen -G "$trial/*.tmp.*" > /dev/null; then fail "$trial: temporary files left: $(ls "$trial")"; fi
  done
  [ "$stopped" -gt 0 ] || fail "$1: no trial was running at the stop"
}

same_days() {  # the days.csv of every trial of $1 and $2
  for trial in "$1"/trials/*/; do
    local name
    name=$(basename "$trial")
    cmp -s "$trial/days.csv" "$2/trials/$name/days.csv" || fail "$name: days.csv differs from the uninterrupted sweep's"
  done
}

SHORT=$(spec short 2)
echo "ci_slurm: 1. the template, 1 task x 2 CPUs (cache step, sweep, report)"
code=$(submit one "$SHORT" "$WORK/one" "$ROOT/configs/wm_sac_ieee33.yaml" --nodes=1 --ntasks-per-node=1 \
  --cpus-per-task=2 --time=10)
[ "$code" = 0 ] || { cat "$WORK/jobs/one.out"; fail "job 1 exited $code"; }
check_index "$WORK/one/index.csv" done
[ -s "$WORK/one/report/summary.md" ] || fail "job 1 made no report"
ls "$WORK/one/refcache"/*.refcache > /dev/null || fail "job 1's cache step wrote no cache"

echo "ci_slurm: 2. the template, 2 PMIx ranks x 1 CPU"
code=$(submit two "$SHORT" "$WORK/two" "" --nodes=1 --ntasks-per-node=2 --cpus-per-task=1 --time=10)
[ "$code" = 0 ] || { cat "$WORK/jobs/two.out"; fail "job 2 exited $code"; }
check_index "$WORK/two/index.csv" done
grep -q "\[sweep rank 1\] start" "$WORK/jobs/two.out" || { cat "$WORK/jobs/two.out"; fail "rank 1 ran no trial"; }
same_days "$WORK/one" "$WORK/two"

# Long enough that the stop falls mid-trial: trials of about a minute.
LONG=$(spec long 40)
echo "ci_slurm: 3. preemption: a time limit with --signal=TERM@90, then the same sbatch again"
"$TRAINER" --sweep "$LONG" --jobs 2 --out "$WORK/straight" 2> "$WORK/straight.log" ||
  { cat "$WORK/straight.log"; fail "the uninterrupted sweep"; }
code=$(submit cut "$LONG" "$WORK/cut" "" --nodes=1 --ntasks-per-node=1 --cpus-per-task=2 --time=2 --signal=TERM@90)
[ "$code" != 0 ] || fail "the job cut by its time limit exited 0 (the sweep was not stopped)"
grep -q "stopping" "$WORK/jobs/cut.out" || grep -q "stopped " "$WORK/jobs/cut.out" ||
  { cat "$WORK/jobs/cut.out"; fail "the sweep did not stop on the time limit's signal"; }
check_clean_stop "$WORK/cut"
"$PY" - "$WORK/cut/index.csv" << 'PYEOF' || fail "index after the time limit"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
stopped = [r for r in rows if r["status"] == "interrupted"]
assert stopped, "no trial interrupted"
for r in stopped:
    assert "resumes from its checkpoint" in r["message"], f"{r['trial']}: {r['message']}"
PYEOF
code=$(submit resume "$LONG" "$WORK/cut" "" --nodes=1 --ntasks-per-node=1 --cpus-per-task=2 --time=10)
[ "$code" = 0 ] || { cat "$WORK/jobs/resume.out"; fail "the resubmitted job exited $code"; }
check_index "$WORK/cut/index.csv" done
same_days "$WORK/straight" "$WORK/cut"

echo "ci_slurm: 4. scancel mid-trial"
JOB=$(SPEC=$LONG OUT=$WORK/cancel CACHE_CONFIG= sbatch --parsable --output="$WORK/jobs/cancel.out" --nodes=1 \
  --ntasks-per-node=1 --cpus-per-task=2 --time=10 docs/slurm_sweep.sbatch)
for _ in $(seq 600); do
  compgen -G "$WORK/cancel/trials/*/checkpoint.bin" > /dev/null && break
  sleep 0.1
done
compgen -G "$WORK/cancel/trials/*/checkpoint.bin" > /dev/null || { cat "$WORK/jobs/cancel.out"; fail "no checkpoint before the cancel"; }
scancel "$JOB"
for _ in $(seq 600); do
  [ -z "$(squeue -h -j "$JOB" 2> /dev/null)" ] && break
  sleep 0.1
done
[ -z "$(squeue -h -j "$JOB" 2> /dev/null)" ] || fail "the cancelled job did not end"
check_clean_stop "$WORK/cancel"
echo "ci_slurm: passed in ${SECONDS}s"
