#!/bin/sh
# The main job of README's first command on a small budget: it must exit 0, say where the results
# are, and leave a finished temporal-phasing run on the tank with its curriculum and evaluations.
# usage: test_quickstart.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
DB=$DIR/quickstart.db
# 42 iterations of 16 x 512 steps: the 20480-step games of the quick preset end at iteration 40,
# so training episodes (train_score_300) exist.
BUDGET=344064

fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
q() { "$TP" sql --csv "$DB" "$1" | tail -n +2; }

status=0
"$TP" run "$REPO/scripts/quickstart.lua" budget=$BUDGET db="$DB" > "$DIR/out.log" 2> "$DIR/err.log" || status=$?
[ "$status" -eq 0 ] || fail "quickstart exited with $status: $(tail -n 5 "$DIR/err.log")"
grep -q "results are in $DB (run 1)" "$DIR/out.log" || fail "no 'results are in' line: $(tail -n 5 "$DIR/out.log")"
grep -q "taskphase sql $DB" "$DIR/out.log" || fail "the queries to ask are not printed"

[ "$(q "SELECT status || ' ' || domain || ' ' || algorithm FROM runs WHERE id = 1")" = "finished tank temporal" ] ||
  fail "run 1 is '$(q "SELECT status, domain, algorithm FROM runs WHERE id = 1")'"
[ "$(q "SELECT count(*) FROM runs")" = "1" ] || fail "more than one run"
steps=$(q "SELECT max(env_steps) FROM metrics WHERE run = 1")
[ "$steps" -ge $BUDGET ] || fail "only $steps environment steps of $BUDGET"
# Behaviour cloning (beta = 0), then the curriculum from beta = 0.1, never going back down, and
# every logged iteration belongs to a phase.
[ "$(q "SELECT group_concat(beta, '/') FROM (SELECT beta FROM phases WHERE run = 1 AND idx < 2 ORDER BY idx)")" = "0.0/0.1" ] ||
  fail "the first phases are not beta 0 then 0.1: $(q "SELECT group_concat(beta, '/') FROM phases WHERE run = 1")"
down=$(q "SELECT count(*) FROM phases a JOIN phases b ON b.run = a.run AND b.idx = a.idx + 1 WHERE a.run = 1 AND b.beta < a.beta")
[ "$down" = "0" ] || fail "beta went down $down time(s)"
orphans=$(q "SELECT count(DISTINCT m.iter) FROM metrics m WHERE m.run = 1 AND m.iter > 0 AND NOT EXISTS
  (SELECT 1 FROM phases p WHERE p.run = 1 AND m.iter BETWEEN p.first_iter AND coalesce(p.last_iter, m.iter))")
[ "$orphans" = "0" ] || fail "$orphans iterations outside every phase"
for key in eval_score final_eval_score train_score_300 beta train_steps_per_s; do
  n=$(q "SELECT count(*) FROM metrics WHERE run = 1 AND key = '$key' AND value IS NOT NULL")
  [ "$n" -ge 1 ] || fail "no $key logged"
done
[ "$(q "SELECT count(*) FROM episodes WHERE run = 1")" -ge 1 ] || fail "no episodes logged"
echo "quickstart: finished run, $steps steps, $(q "SELECT count(*) FROM phases WHERE run = 1") phase(s)"
echo "1 passed, 0 failed"
