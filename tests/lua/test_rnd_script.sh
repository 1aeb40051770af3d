#!/bin/sh
# scripts/rnd.lua through the real shell: a short RND run on the tank logs its intrinsic-reward
# statistics, evaluations and checkpoints to the store; resumed from its last checkpoint with a
# larger budget it replays exactly what an uninterrupted run of that budget logs.
# usage: test_rnd_script.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
ARGS="domain=tank preset=quick seed=2 n=4 steps=1024 eval_every=2 eval_episodes=2 checkpoint_every=2 threads=2 final_eval=0 rnd.init_steps=64 env.episode_steps=512"

fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
q() { "$TP" sql --csv "$1" "$2" | tail -n +2; }

# An uninterrupted run of 6 iterations.
"$TP" run "$REPO/scripts/rnd.lua" $ARGS budget=6144 db="$DIR/full.db" > "$DIR/full.log" 2>&1 ||
  fail "rnd.lua exited with an error: $(tail -n 5 "$DIR/full.log")"
DB=$DIR/full.db
[ "$(q "$DB" "SELECT status || ' ' || domain || ' ' || algorithm FROM runs WHERE id = 1")" = "finished tank rnd" ] ||
  fail "run 1 is '$(q "$DB" "SELECT status, domain, algorithm FROM runs WHERE id = 1")'"
[ "$(q "$DB" "SELECT json_extract(config, '$.\"ppo.rnd.int_coef\"') FROM runs WHERE id = 1")" = "1" ] ||
  fail "the RND options are not in the run's config"
for key in int_reward_mean int_reward_std int_error_mean int_return_std int_value_loss \
    int_explained_variance predictor_loss predictor_share rnd_init_steps mean_reward policy_loss; do
  n=$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = '$key' AND value IS NOT NULL")
  [ "$n" = "6" ] || fail "$key logged $n times, expected once per iteration (6)"
done
# The random seeding steps (64 per instance, 4 instances) come before the first update only.
[ "$(q "$DB" "SELECT group_concat(CAST(value AS INTEGER), '/') FROM (SELECT value FROM metrics WHERE run = 1 AND key = 'rnd_init_steps' ORDER BY iter)")" = "256/0/0/0/0/0" ] ||
  fail "rnd_init_steps: $(q "$DB" "SELECT group_concat(value, ',') FROM metrics WHERE run = 1 AND key = 'rnd_init_steps'")"
[ "$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = 'eval_score'")" = "3" ] || fail "eval_score is not logged every 2 iterations"
[ "$(q "$DB" "SELECT count(*) FROM checkpoints WHERE run = 1")" -ge 1 ] || fail "no checkpoint stored"
positive=$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = 'int_reward_mean' AND value > 0")
[ "$positive" = "6" ] || fail "intrinsic rewards are not positive in every iteration"

# The same run stopped after 4 iterations (its last checkpoint), then resumed to 6.
"$TP" run "$REPO/scripts/rnd.lua" $ARGS budget=4096 db="$DIR/part.db" > "$DIR/part.log" 2>&1 ||
  fail "the 4-iteration run failed: $(tail -n 5 "$DIR/part.log")"
"$TP" run "$REPO/scripts/rnd.lua" $ARGS budget=6144 db="$DIR/part.db" resume=1 > "$DIR/resume.log" 2>&1 ||
  fail "resume failed: $(tail -n 5 "$DIR/resume.log")"
grep -q "resuming run 1 from iteration 4" "$DIR/resume.log" || fail "did not resume from iteration 4: $(head -n 3 "$DIR/resume.log")"
VALUES="SELECT iter, key, printf('%.17g', value) FROM metrics WHERE run = 1 AND key NOT LIKE '%seconds%' AND key NOT LIKE '%per_s%' ORDER BY iter, key"
q "$DIR/full.db" "$VALUES" > "$DIR/full.csv"
q "$DIR/part.db" "$VALUES" > "$DIR/part.csv"
[ "$(wc -l < "$DIR/full.csv")" -gt 100 ] || fail "too few metric rows: $(wc -l < "$DIR/full.csv")"
cmp -s "$DIR/full.csv" "$DIR/part.csv" ||
  fail "the resumed run differs from the uninterrupted one: $(diff "$DIR/full.csv" "$DIR/part.csv" | head -n 4)"
echo "rnd.lua: 6 iterations logged; stopped at 4 and resumed, identical to the uninterrupted run"
echo "1 passed, 0 failed"
