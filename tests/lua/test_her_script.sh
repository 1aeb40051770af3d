#!/bin/sh
# scripts/her.lua through the real shell: a short HER-with-demonstrations run on pick-and-place
# logs its losses, Q values, buffer sizes and evaluations; resumed from its last checkpoint with
# a larger budget it replays exactly what an uninterrupted run of that budget logs; bad arguments
# are refused by name. On the tank (the enemy flag as the goal), a short run with demonstration
# resets resumes the same way, and its final evaluation plays the 20480-step games.
# usage: test_her_script.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
ARGS="domain=pickplace preset=quick seed=3 eval_every=2 eval_episodes=2 checkpoint_every=2 threads=2 final_eval=0 her.batch=64 her.demo_batch=16 her.demo_episodes=4"

fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
. "$(dirname "$0")/run_rows.sh"

# An uninterrupted run of 6 iterations (2 instances x 50 steps each).
"$TP" run "$REPO/scripts/her.lua" $ARGS budget=600 db="$DIR/full.db" > "$DIR/full.log" 2>&1 ||
  fail "her.lua exited with an error: $(tail -n 5 "$DIR/full.log")"
DB=$DIR/full.db
[ "$(q "$DB" "SELECT status || ' ' || domain || ' ' || algorithm FROM runs WHERE id = 1")" = "finished pickplace her" ] ||
  fail "run 1 is '$(q "$DB" "SELECT status, domain, algorithm FROM runs WHERE id = 1")'"
[ "$(q "$DB" "SELECT json_extract(config, '$.\"her.batch\"') FROM runs WHERE id = 1")" = "64" ] ||
  fail "the learner's options are not in the run's config"
for key in critic_loss actor_loss q_mean q_pi_mean target_mean bc_loss q_filter_share buffer_size \
    demo_buffer_size updates mean_reward; do
  n=$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = '$key' AND value IS NOT NULL")
  [ "$n" = "6" ] || fail "$key logged $n times, expected once per iteration (6)"
done
# 4 demonstrator episodes of 50 steps; the agent's buffer grows by 100 transitions per iteration;
# 40 updates per iteration (updates_per_step 0.4).
[ "$(q "$DB" "SELECT group_concat(CAST(value AS INTEGER), '/') FROM (SELECT value FROM metrics WHERE run = 1 AND key = 'buffer_size' ORDER BY iter)")" = "100/200/300/400/500/600" ] ||
  fail "buffer_size: $(q "$DB" "SELECT group_concat(value, ',') FROM metrics WHERE run = 1 AND key = 'buffer_size'")"
[ "$(q "$DB" "SELECT min(value) || '/' || max(value) FROM metrics WHERE run = 1 AND key = 'demo_buffer_size'")" = "200.0/200.0" ] ||
  fail "demo_buffer_size: $(q "$DB" "SELECT group_concat(value, ',') FROM metrics WHERE run = 1 AND key = 'demo_buffer_size'")"
[ "$(q "$DB" "SELECT sum(value) FROM metrics WHERE run = 1 AND key = 'updates'")" = "240" ] || fail "not 40 updates per iteration"
[ "$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = 'eval_score'")" = "3" ] || fail "eval_score is not logged every 2 iterations"
[ "$(q "$DB" "SELECT group_concat(iter) FROM checkpoints WHERE run = 1")" = "6" ] || fail "checkpoints at iterations $(q "$DB" "SELECT group_concat(iter) FROM checkpoints WHERE run = 1"), expected only the latest (6)"

# The same run stopped after 4 iterations (its last checkpoint), then resumed to 6.
"$TP" run "$REPO/scripts/her.lua" $ARGS budget=400 db="$DIR/part.db" > "$DIR/part.log" 2>&1 ||
  fail "the 4-iteration run failed: $(tail -n 5 "$DIR/part.log")"
"$TP" run "$REPO/scripts/her.lua" $ARGS budget=600 db="$DIR/part.db" resume=1 > "$DIR/resume.log" 2>&1 ||
  fail "resume failed: $(tail -n 5 "$DIR/resume.log")"
grep -q "resuming run 1 from iteration 4" "$DIR/resume.log" || fail "did not resume from iteration 4: $(head -n 3 "$DIR/resume.log")"
same_rows "$DIR/full.db" "$DIR/part.db"

# Bad input: an unknown learner option and PPO's options are named.
if "$TP" run "$REPO/scripts/her.lua" $ARGS budget=100 her.bogus=1 db="$DIR/bad.db" > "$DIR/bad.log" 2>&1; then
  fail "her.bogus=1 was accepted"
fi
grep -q "unknown config key 'bogus' for taskphase.her" "$DIR/bad.log" || fail "her.bogus: $(tail -n 2 "$DIR/bad.log")"
if "$TP" run "$REPO/scripts/her.lua" $ARGS budget=100 ppo.lr=1 db="$DIR/bad.db" > "$DIR/bad.log" 2>&1; then
  fail "ppo.lr=1 was accepted"
fi
grep -q "the her method takes her.KEY=VALUE" "$DIR/bad.log" || fail "ppo.lr: $(tail -n 2 "$DIR/bad.log")"
# The tank: 128-step games (2 instances x one game per iteration), 4 demonstration games, half of
# the ended episodes continued from a demonstration state (VecEnv::restore with the goal in the
# observation), resumed through env:load_state (the part run skips the final evaluation, which the
# resumed one plays at the same iteration as the uninterrupted run).
TANK="domain=tank preset=quick seed=2 eval_every=2 eval_episodes=2 checkpoint_every=2 threads=2 env.episode_steps=128 steps=256 her.batch=64 her.demo_batch=16 her.demo_episodes=4 her.demo_resets=0.5"
"$TP" run "$REPO/scripts/her.lua" $TANK final_eval=2 budget=1024 db="$DIR/tank.db" > "$DIR/tank.log" 2>&1 ||
  fail "her.lua on the tank exited with an error: $(tail -n 5 "$DIR/tank.log")"
DB=$DIR/tank.db
[ "$(q "$DB" "SELECT json_extract(config, '$.\"env.flag_goal\"') FROM runs WHERE id = 1")" = "1" ] ||
  fail "the tank run's env has no flag_goal: $(q "$DB" "SELECT config FROM runs")"
[ "$(q "$DB" "SELECT sum(value) FROM metrics WHERE run = 1 AND key = 'demo_starts'")" != "0.0" ] ||
  fail "no tank episode continued from a demonstration state"
[ "$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = 'final_eval_score'")" = "1" ] ||
  fail "the tank run has no final evaluation"
grep -q "final evaluation, 2 episodes (20480-step games)" "$DIR/tank.log" || fail "final evaluation: $(tail -n 4 "$DIR/tank.log")"
"$TP" run "$REPO/scripts/her.lua" $TANK final_eval=0 budget=512 db="$DIR/tank_part.db" > "$DIR/tank_part.log" 2>&1 ||
  fail "the 2-iteration tank run failed: $(tail -n 5 "$DIR/tank_part.log")"
"$TP" run "$REPO/scripts/her.lua" $TANK final_eval=2 budget=1024 db="$DIR/tank_part.db" resume=1 > "$DIR/tank_resume.log" 2>&1 ||
  fail "tank resume failed: $(tail -n 5 "$DIR/tank_resume.log")"
same_rows "$DIR/tank.db" "$DIR/tank_part.db"

echo "her.lua: 6 iterations logged; stopped at 4 and resumed, identical to the uninterrupted run; bad options named; the tank with its flag goal likewise"
echo "1 passed, 0 failed"
