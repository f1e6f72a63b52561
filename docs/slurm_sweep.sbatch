#!/bin/bash
# A vvc sweep on a Slurm cluster: one Open MPI rank per node, each rank running
# --jobs trials at once (one core each). Trial i runs on rank i % (number of
# nodes); rank 0 writes <out>/index.csv. See docs/SWEEPS.md.
#
#   sbatch docs/slurm_sweep.sbatch                                   # the defaults below
#   SPEC=configs/sweep_lambda_ieee69.yaml OUT=runs/sweep_lambda_ieee69 sbatch docs/slurm_sweep.sbatch
#   CACHE_CONFIG=configs/wm_sac_ieee118.yaml SPEC=configs/sweep_lambda_ieee118.yaml OUT=runs/sl118 sbatch docs/slurm_sweep.sbatch
#
# Requirements: the checkout and <out> on a filesystem every node sees (the
# trials, the index and the shared reference-action cache live in <out>);
# trainer built on (or for) the nodes; Open MPI with Slurm support (PMIx).
# The sweep is resumable: resubmit the same job after a time-out or a node
# failure and finished trials are skipped, interrupted ones resume from their
# last checkpoint.
#
# Size it: 11 lambdas at full length on 4 nodes x 4 cores = 16 slots run in one wave.
#SBATCH --job-name=vvc-sweep
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=vvc-sweep-%j.out
# SIGTERM 5 minutes before the time limit: each rank stops its trials (they
# resume on the next submission) and rank 0 writes the final index.
#SBATCH --signal=TERM@300

set -euo pipefail
SPEC=${SPEC:-configs/sweep_lambda_ieee33.yaml}
OUT=${OUT:-runs/sweep_lambda_ieee33}
TRAINER=${TRAINER:-build/bin/trainer}
REPORT=${REPORT:-build/bin/report}
cd "${SLURM_SUBMIT_DIR:-.}"

echo "vvc sweep $SPEC -> $OUT on $SLURM_JOB_NUM_NODES node(s) x $SLURM_CPUS_PER_TASK job(s) ($(date))"
# First the reference-action caches (large feeders: the OPF of every step),
# built by every core of the allocation, one rank each, into the sweep's own
# cache directory; a cache already there is left alone. CACHE_CONFIG is the
# sweep's base config (the caches depend on the feeder and scenario only).
if [ -n "${CACHE_CONFIG:-}" ]; then
  srun --mpi=pmix -n "$((SLURM_JOB_NUM_NODES * SLURM_CPUS_ON_NODE))" \
    --ntasks-per-node="$SLURM_CPUS_ON_NODE" --cpus-per-task=1 \
    "$TRAINER" --build-cache --config "$CACHE_CONFIG" --set "algorithm.cache_dir=$OUT/refcache" \
    --set algorithm.cache_jobs=1
fi
# srun gives each task its --cpus-per-task cores; --mpi=pmix makes the tasks one MPI job.
srun --mpi=pmix --cpus-per-task="$SLURM_CPUS_PER_TASK" \
  "$TRAINER" --sweep "$SPEC" --jobs "$SLURM_CPUS_PER_TASK" --out "$OUT"
# Without PMIx support in Slurm, use Open MPI's own launcher inside the allocation
# instead (one rank per node, no core binding, so that a rank's trials spread
# over its cores):
#   mpirun -np "$SLURM_JOB_NUM_NODES" --map-by ppr:1:node --bind-to none \
#     "$TRAINER" --sweep "$SPEC" --jobs "$SLURM_CPUS_PER_TASK" --out "$OUT"

# The figures and the summary (one process, after every rank has finished).
"$REPORT" "$OUT" --out "$OUT/report"
echo "vvc sweep finished ($(date)): $OUT/index.csv, $OUT/report/summary.md"
