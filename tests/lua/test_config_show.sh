#!/bin/sh
# config=show prints the configuration a run would store (the preset with the arguments applied)
# without running or creating a database: equal, key for key, to the stored config of the same
# run made for real; bad arguments are refused by name as without it; config=help lists every
# argument the unknown-argument error knows. Two tiny real runs, a few seconds in Release.
# usage: test_config_show.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
cd "$DIR"
S=$REPO/scripts

# 1. The quick tank preset, printed: sorted keys of the stored form, and no database anywhere.
"$TP" run "$S/temporal.lua" domain=tank preset=quick config=show db="$DIR/x.db" > show.log 2>&1 ||
  fail "config=show: $(cat show.log)"
[ "$(head -n 1 show.log)" = "{" ] && [ "$(tail -n 1 show.log)" = "}" ] || fail "not one JSON object: $(cat show.log)"
for line in '"method": "temporal"' '"domain": "tank"' '"n": 16' '"ppo.hidden": [128,128]' '"phase_window": 10' \
    '"pretrain_steps": 131072' '"bc.loss": "nll_clipped"'; do
  grep -qF "  $line" show.log || fail "no '$line' in: $(cat show.log)"
done
sed -n 's/^  "\([^"]*\)".*/\1/p' show.log > keys
sort -c keys || fail "keys not sorted: $(cat keys | tr '\n' ' ')"
[ ! -e x.db ] && [ ! -e results.db ] || fail "config=show created a database"

# 2. Command-line overrides are merged into the preset's tables.
"$TP" run "$S/reward.lua" domain=slide n=8 ppo.hidden=64,64 ppo.lr=0.5 env.end_on_fall=true anneal.lr=1e-05 \
  config=show > over.log 2>&1 || fail "overrides: $(cat over.log)"
for line in '"n": 8' '"ppo.hidden": [64,64]' '"ppo.lr": 0.5' '"ppo.minibatch": 4096' '"env.end_on_fall": true' \
    '"anneal.lr": 1e-05' '"anneal.after": 0.75' '"airl.warmup": 20'; do
  grep -qF "  $line" over.log || fail "no '$line' in: $(cat over.log)"
done

# 3. Equal to what a real run of the same arguments stores, and to what its resume would run with.
cat > stored.lua <<'LUA'
local db = taskphase.store.open(arg.db)
print(db:query("SELECT config FROM runs WHERE id = ?1", arg.run)[1].config)
LUA
one_line() { tr -d '\n' < "$1" | sed 's/^{  /{/; s/,  "/,"/g; s/": /":/g'; }
run=0
for args in "ppo.lua domain=pickplace ppo.hidden=16,16" "reward.lua domain=pickplace pretrain_steps=0 airl.lr=1e-4 anneal.lr=1e-5"; do
  run=$((run + 1))
  set -- $args
  script=$1
  shift
  "$TP" run "$S/$script" "$@" n=1 steps=64 budget=64 eval_every=100 eval_episodes=1 final_eval=0 threads=1 quiet=true \
    db=r.db > real.log 2>&1 || fail "$args: $(tail -n 3 real.log)"
  "$TP" run "$S/$script" "$@" n=1 steps=64 budget=64 eval_every=100 eval_episodes=1 final_eval=0 threads=1 quiet=true \
    db=r.db config=show > shown.log 2>&1 || fail "$args config=show: $(cat shown.log)"
  "$TP" run stored.lua db=r.db run=$run > stored.log 2>&1 || fail "reading the stored config: $(cat stored.log)"
  [ "$(one_line shown.log)" = "$(cat stored.log)" ] ||
    fail "$args: config=show printed $(one_line shown.log), the run stored $(cat stored.log)"
  "$TP" run "$S/$script" resume=$run db=r.db config=show > resumed.log 2>&1 || fail "resume config=show: $(cat resumed.log)"
  [ "$(one_line resumed.log)" = "$(cat stored.log)" ] || fail "resume=$run config=show printed $(one_line resumed.log)"
done

# 4. Bad arguments are refused with their usual messages; nothing is created.
bad() {
  expect=$1
  shift
  if "$TP" run "$S/temporal.lua" "$@" config=show db="$DIR/bad.db" > bad.log 2>&1; then fail "$* config=show was accepted"; fi
  grep -qF "$expect" bad.log || fail "$*: $(head -n 2 bad.log)"
  [ ! -e bad.db ] || fail "$*: a database was created"
}
bad "unknown argument 'budgett'" budgett=5
bad "argument phase_every must be an integer >= 1, with reward phasing" phase_every=3
bad "argument n=0 must be a positive integer" n=0
bad "steps=1000 must be a multiple of n=3" steps=1000 n=3
bad "domain = 'chess' is not allowed" domain=chess
bad "resume=1: no run with id 1 in $DIR/bad.db" resume=1
if "$TP" run "$S/temporal.lua" config=bogus > bad.log 2>&1; then fail "config=bogus was accepted"; fi
grep -qF "argument config must be show" bad.log || fail "config=bogus: $(head -n 2 bad.log)"

# 5. config=help lists every argument the unknown-argument error names.
"$TP" run "$S/sail.lua" config=help > help.log 2>&1 || fail "config=help: $(cat help.log)"
"$TP" run "$S/sail.lua" budgett=5 > bad.log 2>&1 || true
known=$(sed -n "s/.*unknown argument 'budgett'; known: //p" bad.log)
[ -n "$known" ] || fail "no known list: $(head -n 1 bad.log)"
for name in $(echo "$known" | tr ',' ' '); do
  grep -qE "^  $name(=|\.KEY=VALUE)" help.log || fail "config=help does not list $name: $(cat help.log)"
done
echo "1 passed, 0 failed"
