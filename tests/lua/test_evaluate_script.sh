#!/bin/sh
# scripts/evaluate.lua: the agent of a run's checkpoint alone at two game lengths, mean action and
# samples, the same output twice, the database's rows unchanged, bad arguments named; best=true
# picks the best-evaluated iteration that has a checkpoint, as the run's own closing evaluation does.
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
# Model selection. Run 2 evaluates every iteration but keeps checkpoints at even ones only: best=true
# must choose among those (the highest eval_score, ties to the earliest), computed here from the rows.
# (20480-step games, so the untrained agent's scores differ from one evaluation to the next.)
"$TP" run "$REPO/scripts/temporal.lua" domain=tank seed=7 budget=16384 steps=2048 n=4 eval_every=1 eval_episodes=1 \
  checkpoint_every=2 final_eval=1 pretrain_steps=0 ppo.hidden=32,32 threads=1 db="$DIR/r.db" > "$DIR/train2.log" 2>&1 ||
  fail "training run 2: $(tail -n 3 "$DIR/train2.log")"
q() { "$TP" sql --csv "$DIR/r.db" "$1" | tail -n 1; }
want=$(q "SELECT iter FROM metrics WHERE run = 2 AND key = 'eval_score' AND iter % 2 = 0 ORDER BY value DESC, iter LIMIT 1")
overall=$(q "SELECT iter FROM metrics WHERE run = 2 AND key = 'eval_score' ORDER BY value DESC, iter LIMIT 1")
worst=$(q "SELECT iter FROM metrics WHERE run = 2 AND key = 'eval_score' AND iter % 2 = 0 ORDER BY value ASC, iter LIMIT 1")
# The fixture must exercise the choice: the overall best has no checkpoint, and the best with one
# is neither the worst nor the last agent.
[ "$overall" != "$want" ] && [ "$worst" != "$want" ] && [ "$want" != "8" ] ||
  fail "fixture: best $overall, best with a checkpoint $want, worst $worst; pick another seed"
"$TP" run "$E" db="$DIR/r.db" run=2 best=true episodes=1 lengths=1024 > "$DIR/b.log" 2>&1 || fail "best=true: $(tail -n 3 "$DIR/b.log")"
head -n 1 "$DIR/b.log" | grep -q "^run 2 (temporal, tank), checkpoint of iteration $want$" || fail "best=true chose $(head -n 1 "$DIR/b.log"), expected iteration $want"
sed -n 2p "$DIR/b.log" | grep -q "at iteration $want (.*best of 4 evaluations with a checkpoint, of 8)" || fail "best=true line: $(sed -n 2p "$DIR/b.log")"
# The run's closing evaluation made the same choice and stored it.
[ "$(q "SELECT value FROM metrics WHERE run = 2 AND key = 'best_iter'")" = "$want" ] || fail "the run's best_iter is not $want"
[ "$(q "SELECT value FROM metrics WHERE run = 2 AND key = 'best_candidates'")" = "4" ] || fail "the run's best_candidates is not 4"
[ "$(q "SELECT count(*) FROM metrics WHERE run = 2 AND key IN ('final_best_eval_score', 'final_best_eval_sampled_score')")" = "2" ] || fail "no final_best_* rows"
# Its closing score is the chosen agent's, not the last one's: evaluate.lua on the closing episodes
# (seed 2000003, one 20480-step game) gives the same numbers.
"$TP" run "$E" db="$DIR/r.db" run=2 best=true episodes=1 seed=2000003 > "$DIR/bf.log" 2>&1 || fail "best=true seed=2000003: $(tail -n 3 "$DIR/bf.log")"
got=$(q "SELECT printf('%.3f %.3f', (SELECT value FROM metrics WHERE run = 2 AND key = 'final_best_eval_score'), (SELECT value FROM metrics WHERE run = 2 AND key = 'final_best_eval_sampled_score'))" | tr -d '"')
exp=$(grep -o '^[a-z]* *1 episodes: [-0-9.]*' "$DIR/bf.log" | sed 's/.*: //' | tr '\n' ' ' | sed 's/ $//')
[ "$exp" = "$got" ] || fail "the run's final_best_* ($got) are not the chosen agent's closing scores ($exp)"
# iter= bounds the choice: up to iteration 3, only the checkpoint of iteration 2 is a candidate.
"$TP" run "$E" db="$DIR/r.db" run=2 best=true iter=3 episodes=1 lengths=1024 > "$DIR/b3.log" 2>&1 || fail "best=true iter=3: $(tail -n 3 "$DIR/b3.log")"
head -n 1 "$DIR/b3.log" | grep -q "checkpoint of iteration 2$" || fail "best=true iter=3: $(head -n 1 "$DIR/b3.log")"
sed -n 2p "$DIR/b3.log" | grep -q "best of 1 evaluations with a checkpoint, of 3)" || fail "best=true iter=3 line: $(sed -n 2p "$DIR/b3.log")"
if "$TP" run "$E" db="$DIR/r.db" run=2 best=true iter=1 > "$DIR/bad.log" 2>&1; then fail "best=true iter=1 accepted"; fi
grep -q "run 2 has no evaluation at an iteration with a checkpoint up to iteration 1" "$DIR/bad.log" || fail "best iter=1: $(head -n 1 "$DIR/bad.log")"
if "$TP" run "$E" db="$DIR/r.db" run=2 from_steps=10 > "$DIR/bad.log" 2>&1; then fail "from_steps without best accepted"; fi
grep -q "argument from_steps needs best=true" "$DIR/bad.log" || fail "from_steps: $(head -n 1 "$DIR/bad.log")"
if "$TP" run "$E" db="$DIR/r.db" run=2 best=yes > "$DIR/bad.log" 2>&1; then fail "best=yes accepted"; fi
grep -q "argument best must be true or false" "$DIR/bad.log" || fail "best=yes: $(head -n 1 "$DIR/bad.log")"
# The sealed test games: their own seed (refused beside seed=), 128 tank games unless episodes= is
# given, the same games as seed=900000001; record=true stores the result at the checkpoint's
# iteration and nothing else.
"$TP" run "$E" db="$DIR/r.db" run=1 sealed=true episodes=2 lengths=512 > "$DIR/s1.log" 2>&1 || fail "sealed: $(tail -n 3 "$DIR/s1.log")"
head -n 1 "$DIR/s1.log" | grep -q "^run 1 (temporal, tank), checkpoint of iteration 4, sealed test games (seed 900000001)$" || fail "sealed header: $(head -n 1 "$DIR/s1.log")"
"$TP" run "$E" db="$DIR/r.db" run=1 seed=900000001 episodes=2 lengths=512 > "$DIR/s2.log" 2>&1 || fail "seed=900000001: $(tail -n 3 "$DIR/s2.log")"
[ "$(tail -n 2 "$DIR/s1.log")" = "$(tail -n 2 "$DIR/s2.log")" ] || fail "sealed=true is not seed 900000001: $(tail -n 2 "$DIR/s1.log") vs $(tail -n 2 "$DIR/s2.log")"
before=$(rows)
"$TP" run "$E" db="$DIR/r.db" run=1 sealed=true record=true episodes=2 lengths=512 > "$DIR/s3.log" 2>&1 || fail "record: $(tail -n 3 "$DIR/s3.log")"
grep -q "^recorded sealed_sampled_score, sealed_sampled_score_se, sealed_score, sealed_score_se at iteration 4 of run 1$" "$DIR/s3.log" || fail "record line: $(tail -n 1 "$DIR/s3.log")"
[ "$(q "SELECT count(*) FROM metrics WHERE run = 1 AND iter = 4 AND key LIKE 'sealed_%' AND env_steps = (SELECT max(env_steps) FROM metrics WHERE run = 1 AND iter = 4)")" = "4" ] || fail "sealed rows not stored at iteration 4"
got=$(q "SELECT printf('%.3f', value) FROM metrics WHERE run = 1 AND key = 'sealed_score'" | tr -d '"')
grep -q "^mean .*: $got ± " "$DIR/s3.log" || fail "stored sealed_score $got is not the printed one: $(cat "$DIR/s3.log")"
"$TP" run "$E" db="$DIR/r.db" run=1 sealed=true record=true episodes=2 lengths=512 > "$DIR/s4.log" 2>&1 || fail "record again: $(tail -n 3 "$DIR/s4.log")"
[ "$(q "SELECT count(*) FROM metrics WHERE key LIKE 'sealed_%'")" = "4" ] || fail "recording twice added rows"
for bad in "sealed=true seed=5:seed cannot be given with sealed=true" "record=true:record=true needs sealed=true" "sealed=1:argument sealed must be true or false"; do
  args=${bad%%:*}; msg=${bad#*:}
  # shellcheck disable=SC2086
  if "$TP" run "$E" db="$DIR/r.db" run=1 $args > "$DIR/bad.log" 2>&1; then fail "$args accepted"; fi
  grep -q "$msg" "$DIR/bad.log" || fail "$args: $(head -n 1 "$DIR/bad.log")"
done
echo "1 passed, 0 failed"
