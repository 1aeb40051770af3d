#!/bin/sh
# init=PATH:RUN[@ITER]: a new run whose agent starts from another run's network. With lr 0 and frozen
# observation statistics the new run's policy is the source's (the same evaluation, game for
# game); the new run records where it started; a source that is missing, absent, of another
# domain or of another network shape, and init= with pretrain_steps=, are refused by name before
# the new run's store changes; a resumed fine-tune goes on from its own checkpoint.
# usage: test_init_from.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
. "$REPO/tests/lua/run_rows.sh"
S=$REPO/scripts/temporal.lua
COMMON="domain=tank env.episode_steps=2048 steps=2048 n=4 eval_every=2 eval_episodes=1 checkpoint_every=2 final_eval=0 ppo.hidden=32,32 threads=1"
"$TP" run "$S" $COMMON budget=8192 seed=2 db="$DIR/src.db" > "$DIR/src.log" 2>&1 || fail "source run: $(tail -n 3 "$DIR/src.log")"
# The fine-tune: plain PPO from the source's network, learning nothing (lr 0, statistics frozen).
P=$REPO/scripts/ppo.lua
FROZEN="ppo.lr=0 ppo.norm_obs_update=false"
"$TP" run "$P" $COMMON budget=8192 seed=9 $FROZEN init="$DIR/src.db:1" db="$DIR/ft.db" > "$DIR/ft.log" 2>&1 || fail "fine-tune run: $(tail -n 3 "$DIR/ft.log")"
grep -q "the agent starts from the network of $DIR/src.db:1@4" "$DIR/ft.log" || fail "no start line: $(head -n 3 "$DIR/ft.log")"
[ "$(q "$DIR/ft.db" "SELECT json_extract(config, '\$.init') FROM runs WHERE id = 1")" = "$DIR/src.db:1@4" ] || fail "the run's config does not say where it started"
# PATH:RUN@ITER: the source's latest checkpoint at or before ITER (checkpoints at 2 and 4).
"$TP" run "$P" $COMMON budget=2048 seed=9 $FROZEN init="$DIR/src.db:1@3" db="$DIR/ft_at.db" > "$DIR/ft_at.log" 2>&1 || fail "fine-tune @3: $(tail -n 3 "$DIR/ft_at.log")"
[ "$(q "$DIR/ft_at.db" "SELECT json_extract(config, '\$.init') FROM runs WHERE id = 1")" = "$DIR/src.db:1@2" ] || fail "init=...@3 did not start from the checkpoint at iteration 2"
E=$REPO/scripts/evaluate.lua
"$TP" run "$E" db="$DIR/src.db" run=1 episodes=2 lengths=512 > "$DIR/e_src.log" 2>&1 || fail "evaluate source: $(tail -n 3 "$DIR/e_src.log")"
"$TP" run "$E" db="$DIR/ft.db" run=1 episodes=2 lengths=512 > "$DIR/e_ft.log" 2>&1 || fail "evaluate fine-tune: $(tail -n 3 "$DIR/e_ft.log")"
tail -n +2 "$DIR/e_src.log" > "$DIR/a"; tail -n +2 "$DIR/e_ft.log" > "$DIR/b"
cmp -s "$DIR/a" "$DIR/b" || fail "the frozen fine-tune plays other games than its source: $(diff "$DIR/a" "$DIR/b" | head -n 4)"
# A fresh agent of the same seed and options is another policy (the check above can fail).
"$TP" run "$P" $COMMON budget=8192 seed=9 $FROZEN db="$DIR/fresh.db" > "$DIR/fresh.log" 2>&1 || fail "fresh run: $(tail -n 3 "$DIR/fresh.log")"
"$TP" run "$E" db="$DIR/fresh.db" run=1 episodes=2 lengths=512 > "$DIR/e_fresh.log" 2>&1 || fail "evaluate fresh: $(tail -n 3 "$DIR/e_fresh.log")"
tail -n +2 "$DIR/e_fresh.log" > "$DIR/c"
if cmp -s "$DIR/a" "$DIR/c"; then fail "a fresh agent plays the source's games: the comparison proves nothing"; fi
# A fine-tune that learns (lr as the preset's), extended by resume=: its own checkpoint, not the source.
"$TP" run "$P" $COMMON seed=9 budget=4096 init="$DIR/src.db:1" db="$DIR/ft2.db" > "$DIR/ft2.log" 2>&1 || fail "learning fine-tune: $(tail -n 3 "$DIR/ft2.log")"
"$TP" run "$P" resume=1 budget=8192 db="$DIR/ft2.db" > "$DIR/ft2r.log" 2>&1 || fail "resumed fine-tune: $(tail -n 3 "$DIR/ft2r.log")"
"$TP" run "$P" $COMMON budget=8192 seed=9 init="$DIR/src.db:1" db="$DIR/ft3.db" > "$DIR/ft3.log" 2>&1 || fail "uninterrupted fine-tune: $(tail -n 3 "$DIR/ft3.log")"
V="SELECT iter, key, printf('%.17g', value) FROM metrics WHERE key NOT LIKE '%seconds%' AND key NOT LIKE '%per_s%' ORDER BY iter, key"
[ "$(q "$DIR/ft2.db" "$V")" = "$(q "$DIR/ft3.db" "$V")" ] || fail "the resumed fine-tune differs from the uninterrupted one"
# Refusals, each before the new store is created.
bad() {
  expect=$1; shift
  if "$TP" run "$P" $COMMON budget=8192 seed=9 "$@" db="$DIR/bad.db" > "$DIR/bad.log" 2>&1; then fail "accepted: $*"; fi
  grep -q "$expect" "$DIR/bad.log" || fail "$*: $(head -n 2 "$DIR/bad.log")"
  [ ! -e "$DIR/bad.db" ] || { q "$DIR/bad.db" "SELECT count(*) FROM runs" | grep -qx 0 || fail "$*: a refused run was stored"; }
}
bad "init=$DIR/none.db:1: no results database at $DIR/none.db" init="$DIR/none.db:1"
bad "init=$DIR/src.db:7: no run with id 7" init="$DIR/src.db:7"
bad "must be PATH:RUN" init="$DIR/src.db"
bad "run 1 has no checkpoint at or before iteration 1" init="$DIR/src.db:1@1"
bad "is not this learner's (obs" init="$DIR/src.db:1" ppo.topology=shared
bad "init= and pretrain_steps=" init="$DIR/src.db:1" pretrain_steps=2048
if "$TP" run "$P" domain=pickplace budget=2048 init="$DIR/src.db:1" db="$DIR/bad2.db" > "$DIR/bad.log" 2>&1; then fail "a tank source for pickplace was accepted"; fi
grep -q "run 1 was trained on tank, this run is on pickplace" "$DIR/bad.log" || fail "domain: $(head -n 2 "$DIR/bad.log")"
echo "1 passed, 0 failed"
