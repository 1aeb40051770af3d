#!/bin/sh
# scripts/sail.lua through the real shell: a short SAIL run on pick-and-place with tiny sizes logs
# its TD3 losses, the discriminator's loss and accuracy, the imitation reward and the teacher
# buffer; resumed from its last checkpoint with a larger budget it replays exactly what an
# uninterrupted run of that budget logs; bad arguments are refused by name.
# usage: test_sail_script.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
ARGS="domain=pickplace preset=quick seed=3 n=2 steps=200 eval_every=2 eval_episodes=2 checkpoint_every=2 threads=2 final_eval=0 sail.batch=64 sail.demo_batch=16 sail.demo_episodes=4 sail.demo_buffer_size=200 sail.start_steps=300 sail.hidden=32,32 sail.disc_hidden=16,16 sail.disc_batch=32"

fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
. "$(dirname "$0")/run_rows.sh"

# An uninterrupted run of 6 iterations (2 instances x 100 steps each).
"$TP" run "$REPO/scripts/sail.lua" $ARGS budget=1200 db="$DIR/full.db" > "$DIR/full.log" 2>&1 ||
  fail "sail.lua exited with an error: $(tail -n 5 "$DIR/full.log")"
DB=$DIR/full.db
[ "$(q "$DB" "SELECT status || ' ' || domain || ' ' || algorithm FROM runs WHERE id = 1")" = "finished pickplace sail" ] ||
  fail "run 1 is '$(q "$DB" "SELECT status, domain, algorithm FROM runs WHERE id = 1")'"
[ "$(q "$DB" "SELECT json_extract(config, '$.\"sail.batch\"') FROM runs WHERE id = 1")" = "64" ] ||
  fail "the learner's options are not in the run's config"
for key in critic_loss actor_loss q_mean buffer_size updates mean_reward disc_loss disc_acc \
    disc_acc_agent disc_acc_teacher disc_penalty imitation_reward_mean train_reward_mean \
    teacher_size teacher_episodes teacher_worst_return teacher_mean_return teacher_replacements; do
  n=$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = '$key' AND value IS NOT NULL")
  [ "$n" = "6" ] || fail "$key logged $n times, expected once per iteration (6)"
done
# The agent's buffer grows by 200 transitions per iteration; 200 updates and 200 x 10 / 500 = 4
# discriminator steps per iteration from the second on (the first 300 steps are random).
[ "$(q "$DB" "SELECT group_concat(CAST(value AS INTEGER), '/') FROM (SELECT value FROM metrics WHERE run = 1 AND key = 'buffer_size' ORDER BY iter)")" = "200/400/600/800/1000/1200" ] ||
  fail "buffer_size: $(q "$DB" "SELECT group_concat(value, ',') FROM metrics WHERE run = 1 AND key = 'buffer_size'")"
[ "$(q "$DB" "SELECT sum(value) FROM metrics WHERE run = 1 AND key = 'updates'")" = "1000" ] || fail "not 200 updates per iteration after the first"
[ "$(q "$DB" "SELECT group_concat(CAST(value AS INTEGER), '/') FROM (SELECT value FROM metrics WHERE run = 1 AND key = 'disc_steps' ORDER BY iter)")" = "0/4/4/4/4/4" ] ||
  fail "disc_steps: $(q "$DB" "SELECT group_concat(value, ',') FROM metrics WHERE run = 1 AND key = 'disc_steps'")"
# 4 demonstrator episodes of 50 steps (the cube stays on the table), bounded whatever replaces them.
[ "$(q "$DB" "SELECT min(value) || '/' || max(value) FROM metrics WHERE run = 1 AND key = 'teacher_episodes'")" = "4.0/4.0" ] ||
  fail "teacher_episodes: $(q "$DB" "SELECT group_concat(value, ',') FROM metrics WHERE run = 1 AND key = 'teacher_episodes'")"
[ "$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = 'teacher_size' AND value >= 4 AND value <= 200")" = "6" ] ||
  fail "teacher_size: $(q "$DB" "SELECT group_concat(value, ',') FROM metrics WHERE run = 1 AND key = 'teacher_size'")"
[ "$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = 'disc_acc' AND iter > 1 AND value >= 0 AND value <= 1")" = "5" ] ||
  fail "disc_acc: $(q "$DB" "SELECT group_concat(value, ',') FROM metrics WHERE run = 1 AND key = 'disc_acc'")"
[ "$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = 'imitation_reward_mean' AND iter > 1 AND value > 0")" = "5" ] ||
  fail "imitation_reward_mean: $(q "$DB" "SELECT group_concat(value, ',') FROM metrics WHERE run = 1 AND key = 'imitation_reward_mean'")"
[ "$(q "$DB" "SELECT count(*) FROM metrics WHERE run = 1 AND key = 'eval_score'")" = "3" ] || fail "eval_score is not logged every 2 iterations"
[ "$(q "$DB" "SELECT group_concat(iter) FROM checkpoints WHERE run = 1")" = "6" ] || fail "checkpoints at iterations $(q "$DB" "SELECT group_concat(iter) FROM checkpoints WHERE run = 1"), expected only the latest (6)"

# The same run stopped after 4 iterations (its last checkpoint), then resumed to 6.
"$TP" run "$REPO/scripts/sail.lua" $ARGS budget=800 db="$DIR/part.db" > "$DIR/part.log" 2>&1 ||
  fail "the 4-iteration run failed: $(tail -n 5 "$DIR/part.log")"
"$TP" run "$REPO/scripts/sail.lua" $ARGS budget=1200 db="$DIR/part.db" resume=1 > "$DIR/resume.log" 2>&1 ||
  fail "resume failed: $(tail -n 5 "$DIR/resume.log")"
grep -q "resuming run 1 from iteration 4" "$DIR/resume.log" || fail "did not resume from iteration 4: $(head -n 3 "$DIR/resume.log")"
same_rows "$DIR/full.db" "$DIR/part.db"

# bf16 products (where the CPU has them), the discriminator's as well as TD3's: the same rows with
# one and two threads, not fp32's.
BF16="skipped (no AVX-512 BF16 here)"
if "$TP" run "$REPO/scripts/sail.lua" $ARGS budget=800 sail.precision=bf16 db="$DIR/bf2.db" > "$DIR/bf2.log" 2>&1; then
  ARGS1=$(echo "$ARGS" | sed 's/threads=2/threads=1/')
  "$TP" run "$REPO/scripts/sail.lua" $ARGS1 budget=800 sail.precision=bf16 db="$DIR/bf1.db" > "$DIR/bf1.log" 2>&1 ||
    fail "the bf16 run on one thread failed: $(tail -n 5 "$DIR/bf1.log")"
  same_rows "$DIR/bf2.db" "$DIR/bf1.db"
  LOSS="SELECT printf('%.17g', value) FROM metrics WHERE run = 1 AND key = 'disc_loss' AND iter = 4"
  [ "$(q "$DIR/bf2.db" "$LOSS")" != "$(q "$DIR/part.db" "$LOSS")" ] || fail "bf16 gave fp32's discriminator loss"
  BF16="the same on 1 and 2 threads, not fp32's"
else
  grep -q "avx512_bf16\|oneDNN" "$DIR/bf2.log" || fail "the bf16 run failed: $(tail -n 5 "$DIR/bf2.log")"
fi

# The binding itself: taskphase.sail's target clip from the reward range (pick-and-place 0/1:
# [~0, (0.1 * 18.42 + 1) / 0.02]; reach -1/0: [-50, 92.1]), its info, and a checkpoint loaded back
# by taskphase.load_off_policy as a SAIL agent that evaluates and iterates on.
cat > "$DIR/binding.lua" <<'LUA'
local small = { batch = 32, demo_batch = 8, demo_episodes = 2, demo_buffer_size = 100, start_steps = 0,
  hidden = { 16, 16 }, disc_hidden = { 8, 8 }, disc_batch = 16, disc_every = 50, disc_steps = 1, seed = 2 }
local env = taskphase.make("pickplace", { n = 2, seed = 1 })
local a = taskphase.sail(env, small)
local i = a:info()
print(("pickplace %s %.6f %.4f %d %d"):format(i.algorithm, i.target_low, i.target_high, i.demo_buffer_size, #i.disc_hidden))
local st = a:iterate { steps = 100 }
print(("iterate %d %d %d"):format(st.updates, st.disc_steps, st.teacher_episodes))
local b = taskphase.load_off_policy(a:checkpoint(), env)
local eps = taskphase.evaluate("pickplace", { policy = b, episodes = 2, seed = 5 })
local st2 = b:iterate { steps = 100 }
print(("loaded %s %d %d %d"):format(b:info().algorithm, #eps, b:info().iteration, st2.disc_updates))
small.reward_low, small.reward_high = -1, 0
local renv = taskphase.make("reach", { n = 2, seed = 1 })
local r = taskphase.sail(renv, small):info()
print(("reach %.4f %.4f"):format(r.target_low, r.target_high))
LUA
"$TP" run "$DIR/binding.lua" > "$DIR/binding.log" 2>&1 || fail "binding.lua: $(tail -n 5 "$DIR/binding.log")"
expect_line() { grep -qx "$1" "$DIR/binding.log" || fail "expected '$1' in: $(cat "$DIR/binding.log")"; }
expect_line "pickplace sail -0.000000 142.1034 100 2"
expect_line "iterate 100 2 2"
expect_line "loaded sail 2 2 4"
expect_line "reach -50.0000 92.1034"

# Bad input: an unknown learner option, an option out of range, PPO's options and the tank's
# paper preset (its teacher buffer cannot hold 50 whole 20480-step games) are named.
bad() {  # bad EXPECTED ARGS...: the run must fail, its log naming EXPECTED
  expect=$1
  shift
  if "$TP" run "$REPO/scripts/sail.lua" "$@" db="$DIR/bad.db" > "$DIR/bad.log" 2>&1; then
    fail "$* was accepted"
  fi
  grep -q "$expect" "$DIR/bad.log" || fail "$*: $(tail -n 2 "$DIR/bad.log")"
}
bad "unknown config key 'bogus' for taskphase.sail" $ARGS budget=100 sail.bogus=1
bad "'disc_lr' = 2 is out of range; allowed \[0, 1\]" $ARGS budget=100 sail.disc_lr=2
bad "the sail method takes sail.KEY=VALUE" $ARGS budget=100 ppo.lr=1
bad "her.KEY=VALUE: only the her method" $ARGS budget=100 her.batch=1
bad "'demo_buffer_size' = 600000 cannot hold the teacher buffer's 50 whole trajectories of up to 20480 steps" \
  domain=tank preset=paper seed=1 budget=100 final_eval=0
echo "sail.lua: 6 iterations logged; stopped at 4 and resumed, identical to the uninterrupted run; bf16: $BF16; the binding's clip, info and load; bad options named"
echo "1 passed, 0 failed"
