#!/usr/bin/env bash
# Env-steps/s of the arm tasks with physics=faithful against physics=fast, interleaved, with ratios.
#
# usage: bench/arm_physics.sh [--taskphase PATH] [--n N] [--seconds S] [--rounds R]
# For each task and thread count the two settings run alternately R times (default 3); the best of
# each is printed with fast / faithful. Alternating keeps a background load from favouring one side.
set -u -o pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
taskphase="$root/build/shell/taskphase"
n=1024
seconds=3
rounds=3
while [ $# -gt 0 ]; do
  case "$1" in
    --taskphase) taskphase="$2"; shift 2 ;;
    --n) n="$2"; shift 2 ;;
    --seconds) seconds="$2"; shift 2 ;;
    --rounds) rounds="$2"; shift 2 ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    *) echo "arm_physics.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -x "$taskphase" ] || { echo "arm_physics.sh: no taskphase at $taskphase (use --taskphase)" >&2; exit 2; }

rate() {  # task threads physics -> env_steps_per_s
  "$taskphase" bench "$1" --n "$n" --threads "$2" --policy demonstrator --seconds "$seconds" \
    "physics=$3" | sed -n 's/^env_steps_per_s=//p' | tail -1
}

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-10s %7s %12s %12s %7s\n' task threads faithful fast ratio
for task in pickplace slide; do
  for threads in 1 2; do
    best_a=0
    best_b=0
    for _ in $(seq "$rounds"); do
      a=$(rate "$task" "$threads" faithful)
      b=$(rate "$task" "$threads" fast)
      best_a=$(awk -v x="$a" -v y="$best_a" 'BEGIN { print (x > y ? x : y) }')
      best_b=$(awk -v x="$b" -v y="$best_b" 'BEGIN { print (x > y ? x : y) }')
    done
    printf '%-10s %7s %12.0f %12.0f %7.2f\n' "$task" "$threads" "$best_a" "$best_b" \
      "$(awk -v a="$best_a" -v b="$best_b" 'BEGIN { print b / a }')"
  done
done
