#!/bin/sh
# A resume goes on with the arguments its run was started with: `resume=ID` alone continues a
# killed run that had a non-default budget and network to that budget, row for row as the
# uninterrupted run; a conflicting argument is refused by name and changes nothing in the store;
# budget= extends a finished run exactly as if the larger budget had been given at the start.
# usage: test_resume_args.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
. "$REPO/tests/lua/run_rows.sh"
S=$REPO/scripts/temporal.lua
# Neither the budget nor the network is the preset's, so a resume that fell back to the preset's
# defaults would train a different run.
ARGS="domain=tank env.episode_steps=2048 seed=4 steps=2048 n=4 eval_every=2 eval_episodes=1 checkpoint_every=2 final_eval=2 ppo.hidden=32,32"

"$TP" run "$S" $ARGS budget=40960 threads=1 db="$DIR/ref.db" > "$DIR/ref.log" 2>&1 || fail "reference run: $(tail -n 3 "$DIR/ref.log")"

# 1. Killed after its first checkpoint, resumed with nothing but resume= and db=.
"$TP" run "$S" $ARGS budget=40960 threads=1 db="$DIR/a.db" > "$DIR/a1.log" 2>&1 &
PID=$!
for _ in $(seq 1 1000); do
  c=$(q "$DIR/a.db" "SELECT count(*) FROM checkpoints WHERE run = 1" 2>/dev/null || echo 0)
  [ -n "$c" ] && [ "$c" != "0" ] && break
  kill -0 $PID 2>/dev/null || break
  sleep 0.01
done
kill -9 $PID 2>/dev/null || true
wait $PID 2>/dev/null || true
[ "$(q "$DIR/a.db" "SELECT status FROM runs WHERE id = 1")" = "running" ] || fail "the run was not killed mid-way"
"$TP" run "$S" resume=1 db="$DIR/a.db" threads=2 > "$DIR/a2.log" 2>&1 || fail "resume=1 alone: $(tail -n 3 "$DIR/a2.log")"
[ "$(q "$DIR/a.db" "SELECT status FROM runs WHERE id = 1")" = "finished" ] || fail "the resumed run did not finish"
steps=$(q "$DIR/a.db" "SELECT max(env_steps) FROM metrics WHERE run = 1")
[ "$steps" = "40960" ] || fail "resume=1 alone ended at $steps env steps, not the run's budget 40960"
same_rows "$DIR/ref.db" "$DIR/a.db"

# 2. A conflicting argument: refused by name, nothing written.
"$TP" run "$S" $ARGS budget=20480 threads=1 db="$DIR/b.db" > "$DIR/b1.log" 2>&1 || fail "short run: $(tail -n 3 "$DIR/b1.log")"
before=$(q "$DIR/b.db" "SELECT (SELECT count(*) FROM metrics) || ' ' || (SELECT count(*) FROM episodes) || ' ' || (SELECT status FROM runs WHERE id = 1)")
if "$TP" run "$S" resume=1 db="$DIR/b.db" seed=5 ppo.hidden=64,64 > "$DIR/b2.log" 2>&1; then fail "a resume with seed=5 was accepted"; fi
grep -q "seed=5 (the run was started with seed=4)" "$DIR/b2.log" || fail "the refusal does not name seed: $(head -n 1 "$DIR/b2.log")"
grep -q "ppo={hidden=64,64} (the run was started with ppo={hidden=32,32})" "$DIR/b2.log" || fail "the refusal does not name ppo.hidden: $(head -n 1 "$DIR/b2.log")"
after=$(q "$DIR/b.db" "SELECT (SELECT count(*) FROM metrics) || ' ' || (SELECT count(*) FROM episodes) || ' ' || (SELECT status FROM runs WHERE id = 1)")
[ "$before" = "$after" ] || fail "the refused resume changed the store: $before -> $after"
if "$TP" run "$REPO/scripts/reward.lua" resume=1 db="$DIR/b.db" > "$DIR/b3.log" 2>&1; then fail "a temporal run was resumed by reward.lua"; fi
grep -q "run 1 is a temporal run, not reward" "$DIR/b3.log" || fail "wrong script not named: $(head -n 1 "$DIR/b3.log")"

# 3. The finished run extended with budget=: the same rows as the run given that budget from the
# start (its closing evaluations at the first end, of the last and of the best agent, aside).
"$TP" run "$S" resume=1 db="$DIR/b.db" budget=40960 > "$DIR/b4.log" 2>&1 || fail "extension: $(tail -n 3 "$DIR/b4.log")"
"$TP" sql --write "$DIR/b.db" "DELETE FROM metrics WHERE run = 1 AND iter = 10 AND (key LIKE 'final_eval%'
  OR key LIKE 'final_best_eval%' OR key IN ('best_iter', 'best_eval_score', 'best_candidates'))" > /dev/null
same_rows "$DIR/ref.db" "$DIR/b.db"
echo "1 passed, 0 failed"
