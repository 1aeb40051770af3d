#!/bin/sh
# A reference check as a test: scripts/reference.lua trains ALGO on the pendulum with
# rl-baselines3-zoo's settings and budget (seed 1) and its final evaluation (100 episodes of the
# deterministic policy) must beat THRESHOLD, a bound set below the scores measured on 3 seeds
# (docs/results.md, "Reference checks"). The zoo reports TD3 -152 +- 90 after 20,000 steps.
# usage: test_reference_pendulum.sh TASKPHASE REPO ALGO THRESHOLD
set -eu
TP=$1
REPO=$2
ALGO=$3
THRESHOLD=$4
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
"$TP" run "$REPO/scripts/reference.lua" algo="$ALGO" seed=1 db="$DIR/ref.db" > "$DIR/log" 2>&1 ||
  fail "reference.lua exited with an error: $(tail -n 5 "$DIR/log")"
score=$("$TP" sql --csv "$DIR/ref.db" "SELECT value FROM metrics WHERE run = 1 AND key = 'final_eval_return'" | tail -n +2)
[ -n "$score" ] || fail "no final evaluation logged"
awk -v s="$score" -v t="$THRESHOLD" 'BEGIN { exit !(s > t) }' ||
  fail "$ALGO on the pendulum: final evaluation $score, not above $THRESHOLD"
echo "$ALGO on the pendulum (zoo settings, seed 1): final evaluation $score > $THRESHOLD"
echo "1 passed, 0 failed"
