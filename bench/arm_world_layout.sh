#!/usr/bin/env bash
# Arm env-steps/s against the number of instances per Bullet world (instances_per_world = K), as
# ratios to one world per instance; runs are interleaved over K so machine drift hits every K.
#
#   bench/arm_world_layout.sh [--metric wall|cpu] [--taskphase PATH] [--arm-fidelity PATH]
#                             [--n N] [--seconds S] [--steps S] [--repeats R]
#                             [--ks "1 2 4 8 16 32"] [--threads "1 2"] [--tasks "pickplace slide"]
#                             [--policy demonstrator|random|idle]
#
# Each configuration runs R times; the table shows the best, median and worst run, best/best(K=1)
# and median/median(K=1).
# --metric wall (default): `taskphase bench <task> --n N --threads T --policy P --seconds S
#   instances_per_world=K`, env-steps per wall-clock second through the batch.
# --metric cpu: `arm_fidelity speed <task> P n=N threads=T steps=S instances_per_world=K`,
#   env-steps per CPU-second of the stepping threads, which other load on the machine distorts
#   much less than wall time.
set -euo pipefail

tp=build/shell/taskphase
fid=build/tests/arm/arm_fidelity
metric=wall
steps=30
n=1024
seconds=3
repeats=3
ks="1 2 4 8 16 32"
threads="1 2"
tasks="pickplace slide"
policy=demonstrator
while [ $# -gt 0 ]; do
  case "$1" in
    --metric) metric=$2; shift 2 ;;
    --taskphase) tp=$2; shift 2 ;;
    --arm-fidelity) fid=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --n) n=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --repeats) repeats=$2; shift 2 ;;
    --ks) ks=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --tasks) tasks=$2; shift 2 ;;
    --policy) policy=$2; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "arm_world_layout.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$metric" in
  wall) tool=$tp; what="taskphase bench <task> --n $n --threads T --policy $policy --seconds $seconds instances_per_world=K (env-steps per wall second)" ;;
  cpu) tool=$fid; what="arm_fidelity speed <task> $policy n=$n threads=T steps=$steps instances_per_world=K (env-steps per CPU-second of the stepping threads)" ;;
  *) echo "arm_world_layout.sh: --metric must be wall or cpu" >&2; exit 2 ;;
esac
if [ ! -x "$tool" ]; then
  echo "arm_world_layout.sh: no binary at '$tool' (use --taskphase / --arm-fidelity PATH)" >&2
  exit 2
fi
case " $ks " in
  *" 1 "*) ;;
  *) echo "arm_world_layout.sh: --ks must include 1 (the baseline)" >&2; exit 2 ;;
esac

echo "# $(date -u '+%Y-%m-%d %H:%M UTC'), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
echo "# load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "# $what, best of $repeats, interleaved"

declare -A runs
for r in $(seq 1 "$repeats"); do
  for task in $tasks; do
    for t in $threads; do
      for k in $ks; do
        if [ "$metric" = wall ]; then
          rate=$("$tp" bench "$task" --n "$n" --threads "$t" --policy "$policy" \
                   --seconds "$seconds" "instances_per_world=$k" | sed -n 's/^env_steps_per_s=//p')
        else
          rate=$("$fid" speed "$task" "$policy" "n=$n" "threads=$t" "steps=$steps" \
                   "instances_per_world=$k" | sed -n 's/.*per CPU-second \([0-9]*\).*/\1/p')
        fi
        runs["$task $t $k"]="${runs["$task $t $k"]:-} $rate"
        echo "# round $r: $task threads=$t K=$k $metric rate=$rate" >&2
      done
    done
  done
done
echo "# load average at end: $(cut -d' ' -f1-3 /proc/loadavg)"

printf '%-10s %7s %4s %10s %10s %10s %8s %10s\n' task threads K best median worst vs_K1 median_vs
for task in $tasks; do
  for t in $threads; do
    base=$(echo ${runs["$task $t 1"]} | tr ' ' '\n' | sort -n | tail -1)
    base_med=$(echo ${runs["$task $t 1"]} | tr ' ' '\n' | sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')
    for k in $ks; do
      vals=$(echo ${runs["$task $t $k"]} | tr ' ' '\n' | sort -n)
      best=$(echo "$vals" | tail -1)
      low=$(echo "$vals" | head -1)
      med=$(echo "$vals" | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')
      printf '%-10s %7s %4s %10s %10s %10s %8s %10s\n' "$task" "$t" "$k" "$best" "$med" "$low" \
        "$(awk -v a="$best" -v b="$base" 'BEGIN { printf "%.3f", a / b }')" \
        "$(awk -v a="$med" -v b="$base_med" 'BEGIN { printf "%.3f", a / b }')"
    done
  done
done
