#!/usr/bin/env bash
# Reruns every benchmark of docs/BENCHMARKS.md and writes one markdown report
# with the machine, the date and, per command, the median and range of its
# headline figure over the repetitions.
#
#   scripts/bench.sh                      # power flow, OPF, environment, SAC, Python (~12 min)
#   scripts/bench.sh --full               # plus a full-length WM-SAC run on one core and
#                                         # the 11-lambda sweep on 2 cores (~3 h)
# Options:
#   --build DIR    build directory with bin/bench and bin/trainer (default: build)
#   --out FILE     report (default: runs/bench/<date>.md)
#   --repeat N     repetitions of each micro benchmark (default: 5)
#   --only LIST    comma-separated sections: pf,pf3,opf,env,safety,local,sac,py,scale,full (default: all but
#                  scale and full; scale: the feeder-size table, 33 to 3,300 buses, ~15 min)
#
# Figures depend on load: run it on an otherwise idle machine. The report
# records the load average before each command so that a busy run shows.
set -euo pipefail
cd "$(dirname "$0")/.."

BUILD=build
REPEAT=5
SECTIONS=pf,pf3,opf,env,safety,local,sac,py
OUT=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) BUILD=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --repeat) REPEAT=$2; shift 2 ;;
    --only) SECTIONS=$2; shift 2 ;;
    --full) SECTIONS=pf,pf3,opf,env,safety,local,sac,py,full; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "bench.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
BENCH="$BUILD/bin/bench"
TRAINER="$BUILD/bin/trainer"
for exe in "$BENCH" "$TRAINER"; do
  [[ -x "$exe" ]] || { echo "bench.sh: $exe not found; run scripts/build.sh first" >&2; exit 2; }
done
STAMP=$(date -u +%Y-%m-%dT%H%M%SZ)
OUT=${OUT:-runs/bench/$STAMP.md}
WORK=$(dirname "$OUT")/work-$STAMP
mkdir -p "$(dirname "$OUT")" "$WORK"
REPORT="$WORK/report.md"  # moved to $OUT at the end (a partial report stays in $WORK)

has_section() { [[ ",$SECTIONS," == *",$1,"* ]]; }
load() { cut -d' ' -f1 /proc/loadavg; }

# value KEY: the value of KEY=... in the last output (stdin), empty if absent.
value() { tr ' ' '\n' | sed -n "s/^$1=//p" | tail -1; }

# stats: median, min and max of the numbers on stdin, as "median (min-max)".
stats() {
  sort -g | awk '{v[NR]=$1} END {
    if (NR == 0) { print "n/a"; exit }
    m = (NR % 2) ? v[(NR+1)/2] : (v[NR/2] + v[NR/2+1]) / 2
    printf "%.4g (%.4g-%.4g)", m, v[1], v[NR] }'
}

{
  echo "# Benchmark run $STAMP"
  echo
  echo "- command: \`scripts/bench.sh $*\` (sections $SECTIONS, $REPEAT repetitions)"
  echo "- machine: $(nproc) cores, $(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)," \
       "$(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(uname -sr)"
  echo "- commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)$(git diff --quiet 2>/dev/null || echo ' (modified)')"
  echo "- OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE:-unset}, OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-unset}"
  echo
  echo "| benchmark | command | figure | median (min-max) | other figures (last run) | load before |"
  echo "|---|---|---|---|---|---|"
} > "$REPORT"

# micro NAME KEY EXTRA_KEYS -- ARGS...: runs `bench ARGS` $REPEAT times.
micro() {
  local name=$1 key=$2 extra=$3
  shift 4
  local values=() out="" load_before
  load_before=$(load)
  echo "bench.sh: $name: bench $* (x$REPEAT)" >&2
  for ((i = 0; i < REPEAT; ++i)); do
    out=$("$BENCH" "$@" 2>&1) || { echo "bench.sh: bench $* failed:" >&2; echo "$out" >&2; exit 1; }
    values+=("$(echo "$out" | value "$key")")
  done
  local others=""
  for k in $extra; do others+="$k=$(echo "$out" | value "$k") "; done
  printf '| %s | `bench %s` | %s | %s | %s | %s |\n' "$name" "$*" "$key" \
    "$(printf '%s\n' "${values[@]}" | stats)" "${others% }" "$load_before" >> "$REPORT"
}

if has_section pf; then
  for f in ieee33 ieee69 ieee118; do
    micro "power flow $f" pf_us mean_iterations -- pf --builtin $f
  done
fi
if has_section pf3; then
  for script in tests/data/opendss/ieee13/IEEE13Nodeckt.dss tests/data/opendss/ieee123/IEEE123Master.dss; do
    micro "multiphase power flow $(basename "$(dirname "$script")") against ieee118" per_node_over_per_bus \
      "per_node_us per_bus_us mean_iterations" -- pf3 --opendss "$script" --balanced ieee118
  done
fi
if has_section opf; then
  for f in ieee33 ieee69 ieee118; do
    micro "OPF $f (warm)" opf_ms "mean_iterations cold_ms opf_cpu_ms" -- opf --builtin $f
  done
  micro "OPF ieee33, hard limits" opf_ms mean_iterations -- opf --builtin ieee33 --mode hard
  REPEAT_SAVED=$REPEAT; REPEAT=1
  micro "reference cache ieee33, 300 days, 2 jobs" cache_s ms_per_step -- opf-cache --builtin ieee33 --days 300 --jobs 2
  micro "reference cache ieee33, 300 days, 1 job" cache_s ms_per_step -- opf-cache --builtin ieee33 --days 300 --jobs 1
  REPEAT=$REPEAT_SAVED
fi
if has_section env; then
  for f in ieee33 ieee69 ieee118; do
    case $f in ieee33) n=200000 ;; ieee69) n=60000 ;; *) n=40000 ;; esac
    micro "environment $f, 1 thread" env_steps_per_s cpu_us_per_step -- env --builtin $f --threads 1 --steps $n
    micro "environment $f, 2 threads" env_steps_per_s cpu_us_per_step -- env --builtin $f --threads 2 --steps $((2 * n))
  done
fi
# pair NAME KEY -- ARGS...: two `bench ARGS` at once (one per core), $REPEAT
# times; the figure of each of the two, as parallel trials of a sweep see it.
pair() {
  local name=$1 key=$2
  shift 3
  local values=() load_before a b
  load_before=$(load)
  echo "bench.sh: $name: 2 x bench $* (x$REPEAT)" >&2
  for ((i = 0; i < REPEAT; ++i)); do
    "$BENCH" "$@" > "$WORK/pair_a.txt" 2>&1 & a=$!
    "$BENCH" "$@" > "$WORK/pair_b.txt" 2>&1 & b=$!
    wait $a && wait $b || { echo "bench.sh: bench $* failed" >&2; exit 1; }
    values+=("$(value "$key" < "$WORK/pair_a.txt")" "$(value "$key" < "$WORK/pair_b.txt")")
  done
  printf '| %s | `bench %s` twice at once | %s | %s | flop_floor_ms=%s | %s |\n' "$name" "$*" "$key" \
    "$(printf '%s\n' "${values[@]}" | stats)" "$(value flop_floor_ms < "$WORK/pair_a.txt")" "$load_before" >> "$REPORT"
}

if has_section safety; then
  for f in ieee33 ieee69 ieee118; do
    micro "safety layer $f, random proposals" layer_over_pf \
      "pf_us layer_us corrected_layer_us shielded_over_plain_step" -- safety --builtin $f --points 400 --days 4
  done
  REPEAT_SAVED=$REPEAT; REPEAT=1
  micro "safety layer ieee33 x 10 (330 buses)" layer_over_pf "pf_us layer_us" -- safety --copies 10 --points 100 --days 0
  REPEAT=$REPEAT_SAVED
fi
if has_section local; then
  for f in ieee33 ieee69 ieee118; do
    for k in volt_var droop; do
      micro "local control $k $f, 10 days" local_over_pf "pf_us local_us mean_power_flows" -- local --builtin $f --kind $k --days 10
    done
  done
fi
if has_section sac; then
  micro "SAC update (flop floor in other figures)" sac_update_ms "flop_floor_ms ratio gemm_gflops" -- sac --threads 1
  pair "SAC update, two processes at once" sac_update_ms -- sac --threads 1
fi

# The Python package's two goals (scripts/bench_python.py: its own repetitions,
# alternating with the C++ pool it is compared with).
if has_section py; then
  load_before=$(load)
  echo "bench.sh: python package: scripts/bench_python.py (x$REPEAT)" >&2
  out=$(PYTHONPATH="$BUILD/python" /usr/bin/python3 scripts/bench_python.py --build "$BUILD" --repeat "$REPEAT" 2>&1) ||
    { echo "bench.sh: scripts/bench_python.py failed:" >&2; echo "$out" >&2; exit 1; }
  echo "$out" > "$WORK/bench_python.txt"
  for key in single_env_steps_per_s vec_env_steps_per_s cpp_pool_steps_per_s vec_to_cpp_ratio; do
    printf '| python: %s | `scripts/bench_python.py --repeat %s` | %s | %s | | %s |\n' "$key" "$REPEAT" "$key" \
      "$(echo "$out" | sed -n "s/^$key=//p" | tail -1)" "$load_before" >> "$REPORT"
  done
fi

# Scaling with the feeder (docs/BENCHMARKS.md "Large feeders"): copies of the
# 33-bus feeder made by `powerflow --copies` (grid/replicate.h), the paper's
# devices in each copy; every benchmark on the same case files.
if has_section scale; then
  POWERFLOW="$BUILD/bin/powerflow"
  for copies in 1 10 30 100; do
    case_file="$WORK/ieee33x$copies.m"
    made=$("$POWERFLOW" --builtin ieee33 --copies "$copies" --write-case "$case_file")
    ibers=$(echo "$made" | sed -n 's/^  iber_buses: \[\(.*\)\]$/\1/p' | tr -d ' ')
    svcs=$(echo "$made" | sed -n 's/^  svc_buses: \[\(.*\)\]$/\1/p' | tr -d ' ')
    feeder=(--case "$case_file" --ibers "$ibers" --svcs "$svcs")
    buses=$((33 * copies))
    micro "scale $buses buses: power flow" pf_us mean_iterations -- pf "${feeder[@]}" --repetitions $((20000 / copies))
    micro "scale $buses buses: environment step, 1 thread" env_steps_per_s cpu_us_per_step -- \
      env "${feeder[@]}" --threads 1 --steps $((100000 / copies)) --days 3
    REPEAT_SAVED=$REPEAT; REPEAT=1
    micro "scale $buses buses: OPF (warm)" opf_ms "mean_iterations cold_ms opf_cpu_ms" -- opf "${feeder[@]}" --days 1
    micro "scale $buses buses: reference cache, 1 day, 2 jobs" cache_s ms_per_step -- \
      opf-cache "${feeder[@]}" --days 1 --jobs 2
    micro "scale $buses buses: SAC update" sac_update_ms "state_dim flop_floor_ms" -- \
      sac "${feeder[@]}" --threads 1 --updates 40 --warmup 8
    REPEAT=$REPEAT_SAVED
  done
fi

# timed LABEL COMMAND...: wall time of one command, in the report.
timed() {
  local label=$1
  shift
  local load_before start end
  load_before=$(load)
  echo "bench.sh: $label: $*" >&2
  start=$(date +%s.%N)
  "$@" > "$WORK/$(echo "$label" | tr -c 'a-zA-Z0-9\n' '_').log" 2>&1 ||
    { echo "bench.sh: $label failed (log in $WORK)" >&2; exit 1; }
  end=$(date +%s.%N)
  awk -v s="$start" -v e="$end" -v l="$label" -v c="$*" -v lb="$load_before" \
    'BEGIN { w = e - s; printf "| %s | `%s` | wall_min | %.1f | %.0f s | %s |\n", l, c, w / 60, w, lb }' >> "$REPORT"
}

if has_section full; then
  CACHE="$WORK/refcache"
  # The 300-day reference actions once, outside the timings (see the cache rows above).
  timed "reference cache for the full runs" "$TRAINER" --config configs/wm_sac_ieee33.yaml -q \
    --set algorithm.cache_dir="$CACHE" --set run.max_steps=1 --out "$WORK/warmup"
  timed "full-length WM-SAC ieee33 run, one core" "$TRAINER" --config configs/wm_sac_ieee33.yaml -q \
    --set algorithm.cache_dir="$CACHE" --out "$WORK/wm_sac_ieee33"
  timed "11-lambda WM-SAC ieee33 sweep, 2 cores" "$TRAINER" --sweep configs/sweep_lambda_ieee33.yaml --jobs 2 \
    -q --out "$WORK/sweep_lambda_ieee33"
fi

mv "$REPORT" "$OUT"
echo "bench.sh: report in $OUT" >&2
cat "$OUT"
