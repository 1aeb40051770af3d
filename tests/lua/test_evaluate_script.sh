#!/bin/sh
# scripts/evaluate.lua: the agent of a run's checkpoint alone at two game lengths, mean action and
# samples, the same output twice, the database's rows unchanged, bad arguments named.
# usage: test_evaluate_script.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
"$TP" run "$REPO/scripts/temporal.lua" domain=tank env.episode_steps=2048 seed=2 budget=8192 steps=2048 n=4 eval_every=2 eval_episodes=1 \
  checkpoint_every=2 final_eval=0 ppo.hidden=32,32 threads=1 db="$DIR/r.db" > "$DIR/train.log" 2>&1 ||
  fail "training run: $(tail -n 3 "$DIR/train.log")"
rows() { "$TP" sql --csv "$DIR/r.db" "SELECT (SELECT count(*) FROM metrics) || ' ' || (SELECT count(*) FROM episodes) || ' ' || (SELECT count(*) FROM checkpoints) || ' ' || (SELECT group_concat(status || ended_at) FROM runs)"; }
before=$(rows)
E="$REPO/scripts/evaluate.lua"
"$TP" run "$E" db="$DIR/r.db" run=1 episodes=2 lengths=512,1024 > "$DIR/e1.log" 2>&1 || fail "evaluate: $(tail -n 3 "$DIR/e1.log")"
"$TP" run "$E" db="$DIR/r.db" run=1 episodes=2 lengths=512,1024 threads=2 > "$DIR/e2.log" 2>&1 || fail "evaluate, 2 threads: $(tail -n 3 "$DIR/e2.log")"
cmp -s "$DIR/e1.log" "$DIR/e2.log" || fail "the evaluation differs between runs or thread counts: $(diff "$DIR/e1.log" "$DIR/e2.log" | head -n 4)"
[ "$(rows)" = "$before" ] || fail "evaluate.lua changed the database: $before -> $(rows)"
head -n 1 "$DIR/e1.log" | grep -q "^run 1 (temporal, tank), checkpoint of iteration 4$" || fail "header: $(head -n 1 "$DIR/e1.log")"
[ "$(grep -c '^mean .* 4 games of 512 steps: .* per episode; per game: captures blue' "$DIR/e1.log")" = "1" ] || fail "mean, 512: $(cat "$DIR/e1.log")"
[ "$(grep -c '^sampled .* 2 games of 1024 steps: .* per episode; per game: captures blue' "$DIR/e1.log")" = "1" ] || fail "sampled, 1024: $(cat "$DIR/e1.log")"
[ "$(wc -l < "$DIR/e1.log")" = "5" ] || fail "expected a header and 4 lines: $(cat "$DIR/e1.log")"
# The mean action and the samples are different policies: their 512-step lines differ.
[ "$(grep '512 steps' "$DIR/e1.log" | sed 's/^[a-z]* *//' | sort -u | wc -l)" = "2" ] || fail "mean and sampled gave the same games"
# iter=3: the checkpoint at iteration 2, another policy than the last one's.
"$TP" run "$E" db="$DIR/r.db" run=1 iter=3 episodes=2 lengths=512,1024 > "$DIR/e3.log" 2>&1 || fail "evaluate iter=3: $(tail -n 3 "$DIR/e3.log")"
head -n 1 "$DIR/e3.log" | grep -q "^run 1 (temporal, tank), checkpoint of iteration 2$" || fail "iter=3 header: $(head -n 1 "$DIR/e3.log")"
if cmp -s "$DIR/e1.log" "$DIR/e3.log"; then fail "the checkpoints of iterations 2 and 4 gave the same output"; fi
if "$TP" run "$E" db="$DIR/r.db" run=1 iter=1 > "$DIR/bad.log" 2>&1; then fail "iter=1 accepted"; fi
grep -q "run 1 has no checkpoint at or before iteration 1" "$DIR/bad.log" || fail "iter=1: $(head -n 1 "$DIR/bad.log")"
if "$TP" run "$E" db="$DIR/r.db" run=7 > "$DIR/bad.log" 2>&1; then fail "run=7 accepted"; fi
grep -q "no run with id 7" "$DIR/bad.log" || fail "run=7: $(head -n 1 "$DIR/bad.log")"
if "$TP" run "$E" db="$DIR/r.db" run=1 lengths=0,x > "$DIR/bad.log" 2>&1; then fail "lengths=0,x accepted"; fi
grep -q "lengths=0,x must be positive integers" "$DIR/bad.log" || fail "lengths: $(head -n 1 "$DIR/bad.log")"
if "$TP" run "$E" db="$DIR/r.db" run=1 budget=5 > "$DIR/bad.log" 2>&1; then fail "budget=5 accepted"; fi
grep -q "unknown argument 'budget'" "$DIR/bad.log" || fail "budget: $(head -n 1 "$DIR/bad.log")"
echo "1 passed, 0 failed"
