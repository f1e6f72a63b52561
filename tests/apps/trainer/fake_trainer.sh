#!/usr/bin/env bash
# Stands in for the trainer in the sweep driver tests. It takes the trainer's
# command line (--config <yaml> --set k=v ... --out <dir>, or --resume <dir>),
# appends one line per invocation to $FAKE_TRAINER_LOG and writes a run
# directory the way docs/RUN_DIRECTORY.md says (status.txt, checkpoint.bin,
# summary.yaml). Its behaviour comes from the environment (the sweep passes
# its own on to the trials), so that the specs stay valid configurations:
#   FAKE_FAIL_WHEN=k=v  exit 1 with status.txt "failed: asked to" when --set k=v is given
#   FAKE_DIE=1          on a fresh start write checkpoint.bin, then SIGKILL itself
#   FAKE_SLEEP=S        sleep S seconds before finishing (not in one-step runs)
set -u
argc=$#
out="" resume=0 config=""
sets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --config) config="$2"; shift 2 ;;
    --set) sets+=("$2"); shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --resume) resume=1; out="$2"; shift 2 ;;
    *) echo "fake_trainer: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -n "$out" ] || { echo "fake_trainer: no --out" >&2; exit 2; }
if [ "$resume" = 1 ]; then
  [ -f "$out/checkpoint.bin" ] || { echo "fake_trainer: no checkpoint.bin to resume from" >&2; exit 2; }
  [ "${#sets[@]}" -eq 0 ] && [ -z "$config" ] || { echo "fake_trainer: --resume with --config/--set" >&2; exit 2; }
  mapfile -t sets < "$out/fake_sets.txt"
else
  [ -f "$config" ] || { echo "fake_trainer: no config $config" >&2; exit 2; }
  mkdir -p "$out"
  printf '%s\n' "${sets[@]}" > "$out/fake_sets.txt"
fi
value() {  # the last --set value of key $1
  local v="" s
  for s in "${sets[@]}"; do [ "${s%%=*}" = "$1" ] && v="${s#*=}"; done
  printf '%s' "$v"
}
start=$(date +%s.%N)
echo "start pid=$$ t=$start out=$out argc=$argc resume=$resume omp=${OMP_NUM_THREADS:-unset} openblas=${OPENBLAS_NUM_THREADS:-unset} ompi=${OMPI_COMM_WORLD_RANK:-none} sets=${sets[*]}" >> "$FAKE_TRAINER_LOG"
echo running > "$out/status.txt"
algorithm=$(value algorithm.name)
cache=$(value algorithm.cache_dir)
if [ -n "$cache" ] && [ "$algorithm" != sac ] && [ "$algorithm" != td3 ]; then
  mkdir -p "$cache" && touch "$cache/fake.refcache"
fi
if [ "${FAKE_DIE:-0}" = 1 ] && [ "$resume" = 0 ]; then
  echo checkpoint > "$out/checkpoint.bin"
  kill -9 $$
fi
if [ "$(value run.max_steps)" != 1 ] && [ -n "${FAKE_SLEEP:-}" ]; then
  sleep "$FAKE_SLEEP" &
  sleeper=$!
  trap 'kill $sleeper 2>/dev/null; exit 143' TERM
  wait $sleeper
fi
failing=0
for s in "${sets[@]}"; do [ -n "${FAKE_FAIL_WHEN:-}" ] && [ "$s" = "$FAKE_FAIL_WHEN" ] && failing=1; done
if [ "$failing" = 1 ]; then
  echo "failed: asked to" > "$out/status.txt"
  echo "end pid=$$ t=$(date +%s.%N) out=$out failed" >> "$FAKE_TRAINER_LOG"
  exit 1
fi
printf 'status: done\nwall_seconds: 1.5\n' > "$out/summary.yaml"
echo done > "$out/status.txt"
echo "end pid=$$ t=$(date +%s.%N) out=$out done" >> "$FAKE_TRAINER_LOG"
