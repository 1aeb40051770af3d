#!/usr/bin/env bash
# Speed of two commits in one sitting: builds OLD's taskphase in a scratch worktree and runs
# `bench ppo`, `bench tank` and `bench pickplace` with both binaries, alternating, ROUNDS times.
#
# usage: bench/compare_commits.sh OLD [NEW_BINARY] [--rounds R]
#   OLD         a commit (e.g. 3ebf5f6, recorded before the layers were rearranged)
#   NEW_BINARY  default build/shell/taskphase of this tree
# Prints every measurement and, per line, the ratio new / old of the medians.
set -u -o pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
[ $# -ge 1 ] || { sed -n '2,8p' "$0"; exit 2; }
old="$1"; shift
new="$root/build/shell/taskphase"
rounds=3
while [ $# -gt 0 ]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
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
)
rate() {  # binary, arguments -> env_steps_per_s
  "$1" $2 2>/dev/null | grep -o 'env_steps_per_s=[0-9.e+]*' | tail -1 | cut -d= -f2
}
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; old $old, new $new"
for c in "${cases[@]}"; do
  name="${c%%|*}"; args="${c#*|}"
  o=(); n=()
  for ((r = 0; r < rounds; ++r)); do
    o+=("$(rate "$oldbin" "$args")"); n+=("$(rate "$new" "$args")")
  done
  mo="$(printf '%s\n' "${o[@]}" | median)"; mn="$(printf '%s\n' "${n[@]}" | median)"
  echo "$name old=${o[*]} new=${n[*]} ratio=$(awk -v a="$mn" -v b="$mo" 'BEGIN {printf "%.3f", a / b}')"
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
