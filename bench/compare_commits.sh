#!/usr/bin/env bash
# Speed of two commits in one sitting: builds OLD's taskphase in a scratch worktree and runs
# `bench ppo`, `bench tank` and `bench pickplace` with both binaries, alternating, ROUNDS times;
# with --train also the training scripts' presets, each binary with its own tree's scripts.
#
# usage: bench/compare_commits.sh OLD [NEW_BINARY] [--rounds R] [--train]
#   OLD         a commit (e.g. 3ebf5f6, recorded before the layers were rearranged)
#   NEW_BINARY  default build/shell/taskphase of this tree
#   --train     also time real training iterations of the presets (the loop's env-steps/s, the
#               store's train_steps_per_s: collection, reward hook and update, not set-up,
#               evaluation or the store); a preset is whatever each commit's presets.lua says
# Prints every measurement and, per line, the ratio new / old of the medians.
set -u -o pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
[ $# -ge 1 ] || { sed -n '2,8p' "$0"; exit 2; }
old="$1"; shift
new="$root/build/shell/taskphase"
rounds=3
train=0
while [ $# -gt 0 ]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
    --train) train=1; shift ;;
    *) new="$1"; shift ;;
  esac
done
[ -x "$new" ] || { echo "compare_commits.sh: no binary at $new" >&2; exit 2; }

scratch="$(mktemp -d)"
trap 'git -C "$root" worktree remove --force "$scratch/tree" >/dev/null 2>&1; rm -rf "$scratch"' EXIT
git -C "$root" worktree add --detach "$scratch/tree" "$old" >/dev/null || exit 1
cmake -S "$scratch/tree" -B "$scratch/build" -DCMAKE_BUILD_TYPE=Release >/dev/null || exit 1
cmake --build "$scratch/build" -j2 --target taskphase >/dev/null || exit 1
oldbin="$scratch/build/shell/taskphase"

# name|arguments; each prints its rate as the last key=value of its output lines.
cases=(
  "tank_random_n4096_t1|bench tank --n 4096 --threads 1 --policy random --seconds 3"
  "tank_demonstrator_n4096_t1|bench tank --n 4096 --threads 1 --policy demonstrator --seconds 3"
  "pickplace_demonstrator_n256_t1|bench pickplace --n 256 --threads 1 --policy demonstrator --seconds 3"
  "tank_random_n4096_t2|bench tank --n 4096 --threads 2 --policy random --seconds 3"
  "pickplace_demonstrator_n1024_t1|bench pickplace --n 1024 --threads 1 --policy demonstrator --seconds 3"
  "pickplace_demonstrator_n1024_t2|bench pickplace --n 1024 --threads 2 --policy demonstrator --seconds 3"
)
rate() {  # binary, arguments -> env_steps_per_s
  "$1" $2 2>/dev/null | grep -o 'env_steps_per_s=[0-9.e+]*' | tail -1 | cut -d= -f2
}
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
report() {  # name, old rates, new rates (space-separated) -> one line with the medians' ratio
  local mo mn
  mo="$(tr ' ' '\n' <<<"$2" | grep . | median)"; mn="$(tr ' ' '\n' <<<"$3" | grep . | median)"
  echo "$1 old=$2 new=$3 ratio=$(awk -v a="$mn" -v b="$mo" 'BEGIN {printf "%.3f", a / b}')"
}

echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; old $old, new $new"
for c in "${cases[@]}"; do
  name="${c%%|*}"; args="${c#*|}"
  o=(); n=()
  for ((r = 0; r < rounds; ++r)); do
    o+=("$(rate "$oldbin" "$args")"); n+=("$(rate "$new" "$args")")
  done
  report "$name" "${o[*]}" "${n[*]}"
done
# The learner: samples/s of each PPO workload, median of the rounds.
for ((r = 0; r < rounds; ++r)); do
  "$oldbin" bench ppo --threads 1 --quick 2>/dev/null | sed 's/^/old /'
  "$new" bench ppo --threads 1 --quick 2>/dev/null | sed 's/^/new /'
done | grep -v '^[a-z]* #' | awk '{ split($0, f, " "); side = f[1]; name = f[2];
              for (i = 3; i <= NF; ++i) if (f[i] ~ /^samples_per_s=/) { split(f[i], kv, "="); v[side, name] = v[side, name] " " kv[2] } ;
              names[name] = 1 }
            END { for (n in names) print n, "old=" v["old", n], "new=" v["new", n] }' |
  while read -r name rest; do
    o="$(echo "$rest" | sed 's/.*old= *\(.*\) new=.*/\1/' | tr ' ' '\n' | grep . | median)"
    m="$(echo "$rest" | sed 's/.*new= *//' | tr ' ' '\n' | grep . | median)"
    echo "$name $rest ratio=$(awk -v a="$m" -v b="$o" 'BEGIN {printf "%.3f", a / b}')"
  done

[ "$train" = 1 ] || exit 0
# Training: name|script|arguments (budgets of whole iterations: 6 x 20480, 30 x 8192, 30 x 1024).
train_cases=(
  "temporal_tank_paper|temporal.lua|domain=tank preset=paper budget=122880"
  "temporal_tank_quick|temporal.lua|domain=tank preset=quick budget=245760"
  "reward_tank_quick|reward.lua|domain=tank preset=quick budget=245760"
  "reward_pickplace_paper|reward.lua|domain=pickplace preset=paper budget=30720"
)
train_rate() {  # binary, scripts folder, script, arguments -> the last iteration's train_steps_per_s
  local db="$scratch/train.db"
  rm -f "$db" "$db-wal" "$db-shm"
  "$1" run "$2/$3" $4 threads=1 seed=1 final_eval=0 quiet=true db="$db" >/dev/null 2>&1 || { echo fail; return; }
  "$1" sql "$db" "SELECT value FROM metrics WHERE key = 'train_steps_per_s' ORDER BY iter DESC LIMIT 1" |
    grep -E '^ *[0-9.]+(e[+-]?[0-9]+)? *$' | head -1 | tr -d ' '
}
for c in "${train_cases[@]}"; do
  IFS='|' read -r name script args <<<"$c"
  o=(); n=()
  for ((r = 0; r < rounds; ++r)); do
    o+=("$(train_rate "$oldbin" "$scratch/tree/scripts" "$script" "$args")")
    n+=("$(train_rate "$new" "$root/scripts" "$script" "$args")")
  done
  report "train_$name" "${o[*]}" "${n[*]}"
done
