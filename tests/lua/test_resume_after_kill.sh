#!/bin/sh
# A phasing run killed with SIGKILL keeps every finished iteration and resumes from its last
# checkpoint; the replayed iterations reproduce the killed run's values exactly.
# usage: test_resume_after_kill.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
DB=$DIR/run.db
ARGS="domain=tank preset=quick env.episode_steps=2048 seed=3 db=$DB budget=40960 n=4 steps=2048 eval_every=3 eval_episodes=2 checkpoint_every=2 threads=1"

fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }

"$TP" run "$REPO/scripts/temporal.lua" $ARGS > "$DIR/first.log" 2>&1 &
PID=$!
n=0
for _ in $(seq 1 1200); do
  n=$("$TP" sql --csv "$DB" "SELECT count(DISTINCT iter) FROM metrics WHERE run = 1 AND iter > 0" 2>/dev/null | tail -n 1 || echo 0)
  [ "${n:-0}" -ge 7 ] 2>/dev/null && break
  kill -0 $PID 2>/dev/null || fail "the run ended before it could be killed: $(tail -n 3 "$DIR/first.log")"
  sleep 0.1
done
kill -9 $PID
wait $PID 2>/dev/null || true
[ "$n" -ge 7 ] || fail "only $n iterations were logged"

# Timing keys differ between runs; everything else must be replayed exactly.
VALUES="SELECT iter, key, printf('%.17g', value) FROM metrics WHERE run = 1 AND key NOT LIKE '%seconds%' AND key NOT LIKE '%per_s%' ORDER BY iter, key"
"$TP" sql --csv "$DB" "$VALUES" > "$DIR/before.csv"
"$TP" sql --csv "$DB" "SELECT iter, count(*) FROM episodes WHERE run = 1 GROUP BY iter ORDER BY iter" > "$DIR/episodes_before.csv"
killed_iters=$("$TP" sql --csv "$DB" "SELECT max(iter) FROM metrics WHERE run = 1" | tail -n 1)

# Opening the store finds the dead writer and marks its run interrupted.
"$TP" -e "local db = taskphase.store.open('$DB'); print(db:query('SELECT status FROM runs WHERE id = 1')[1].status)" > "$DIR/status"
[ "$(cat "$DIR/status")" = "interrupted" ] || fail "status after SIGKILL is '$(cat "$DIR/status")', expected interrupted"

"$TP" run "$REPO/scripts/temporal.lua" $ARGS resume=1 > "$DIR/second.log" 2>&1 || fail "resume failed: $(tail -n 5 "$DIR/second.log")"
grep -q "resuming run 1 from iteration" "$DIR/second.log" || fail "the second run did not resume"
status=$("$TP" sql --csv "$DB" "SELECT status FROM runs WHERE id = 1" | tail -n 1)
[ "$status" = "finished" ] || fail "status after resume is '$status'"

"$TP" sql --csv "$DB" "$VALUES" > "$DIR/after.csv"
"$TP" sql --csv "$DB" "SELECT iter, count(*) FROM episodes WHERE run = 1 GROUP BY iter ORDER BY iter" > "$DIR/episodes_after.csv"
# Every row the killed run had finished is present, with the same value, after the resume.
missing=$(grep -v -x -F -f "$DIR/after.csv" "$DIR/before.csv" | wc -l)
[ "$missing" -eq 0 ] || fail "$missing metric rows of the killed run changed or vanished: $(grep -v -x -F -f "$DIR/after.csv" "$DIR/before.csv" | head -n 3)"
missing=$(grep -v -x -F -f "$DIR/episodes_after.csv" "$DIR/episodes_before.csv" | wc -l)
[ "$missing" -eq 0 ] || fail "episode counts of finished iterations changed"
final_iter=$("$TP" sql --csv "$DB" "SELECT max(iter) FROM metrics WHERE run = 1" | tail -n 1)
[ "$final_iter" -gt "$killed_iters" ] || fail "the resumed run did not go past iteration $killed_iters"
echo "killed at iteration $killed_iters, resumed to $final_iter; all finished iterations kept and replayed identically"
echo "1 passed, 0 failed"
