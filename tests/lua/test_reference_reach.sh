#!/bin/sh
# HER (without demonstrations) on the arm's reach task as a test: scripts/her.lua, seed 1, 6,000
# env steps (the zoo's budget is 20,000; docs/results.md, "Reference checks", has the 3 seeds at
# that budget: success 1.00 and return -2.04 +- 0.07, zoo TQC + HER -1.66 +- 0.87). Measured at
# 6,000 steps with seed 1: success 0.97 and return -4.68 over the 100 closing episodes; the bounds
# are below those.
# usage: test_reference_reach.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
"$TP" run "$REPO/scripts/her.lua" domain=reach preset=quick budget=6000 seed=1 threads=1 \
  db="$DIR/reach.db" her.demo_episodes=0 her.demo_batch=0 her.bc_coef=0 eval_every=20 \
  > "$DIR/log" 2>&1 || fail "her.lua exited with an error: $(tail -n 5 "$DIR/log")"
value() {
  "$TP" sql --csv "$DIR/reach.db" "SELECT value FROM metrics WHERE run = 1 AND key = '$1'" | tail -n +2
}
success=$(value final_eval_score)
ret=$(value final_eval_return)
[ -n "$success" ] && [ -n "$ret" ] || fail "no final evaluation logged"
awk -v s="$success" 'BEGIN { exit !(s >= 0.85) }' || fail "success $success, below 0.85"
awk -v r="$ret" 'BEGIN { exit !(r > -8) }' || fail "return $ret, not above -8"
echo "HER on reach (seed 1, 6,000 steps): success $success >= 0.85, return $ret > -8"
echo "1 passed, 0 failed"
