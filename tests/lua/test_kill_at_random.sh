#!/bin/sh
# Kills a run with SIGKILL at several random moments (rollout, update, store commit, checkpoint
# write: wherever it happens to be), resumes it each time, and compares the final database with
# an uninterrupted run of the same seed: every metric and episode row identical, no iteration
# missing or repeated, PRAGMA integrity_check ok after every kill, and at least one kill after
# iterations that were logged past the last checkpoint (so the resume had to replay them). Until
# such a kill has landed, the kill follows the first iteration past the checkpoint at once (no
# jitter) and extra kills are allowed: a random moment alone lands on a checkpointed iteration
# often enough (the iteration after a checkpoint also evaluates) to leave nothing replayed.
# usage: test_kill_at_random.sh TASKPHASE REPO SCRIPT KILLS SEED ARGS...
set -eu
TP=$1
REPO=$2
SCRIPT=$3
KILLS=$4
SEED=$5
shift 5
ARGS="$* seed=$SEED"
DIR=$(mktemp -d)
[ -n "${TP_KEEP:-}" ] && echo "keeping $DIR"
[ -n "${TP_KEEP:-}" ] || trap 'rm -rf "$DIR"' EXIT

fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
. "$REPO/tests/lua/run_rows.sh"

"$TP" run "$REPO/scripts/$SCRIPT" $ARGS db="$DIR/ref.db" > "$DIR/ref.log" 2>&1 || fail "uninterrupted run failed: $(tail -n 5 "$DIR/ref.log")"

# A cheap pseudo-random jitter (0-399 ms) from the seed and the kill count, so a failure
# reproduces with the same SEED.
jitter() { awk -v s="$SEED" -v k="$1" 'BEGIN { srand(s * 1000 + k); printf "%.3f", rand() * 0.4 }'; }

DB=$DIR/run.db
kills=0
replays=0
logged=-1
resume=""
while [ $kills -lt "$KILLS" ] || { [ $replays -eq 0 ] && [ $kills -lt $((KILLS + 5)) ]; }; do
  "$TP" run "$REPO/scripts/$SCRIPT" $ARGS db="$DB" $resume > "$DIR/seg$kills.log" 2>&1 &
  PID=$!
  # Wait until this segment has committed an iteration past both the latest checkpoint and what
  # the previous segments logged (rows left after a kill are there until the resume rewinds
  # them), then a random moment more.
  ready=0
  for _ in $(seq 1 600); do
    ahead=$(q "$DB" "SELECT (SELECT max(iter) FROM metrics WHERE run = 1) > max($logged, (SELECT max(iter) FROM checkpoints WHERE run = 1))" 2>/dev/null || echo 0)
    [ "$ahead" = "1" ] && { ready=1; break; }
    kill -0 $PID 2>/dev/null || break
    sleep 0.01
  done
  if [ $ready -eq 0 ]; then
    wait $PID || fail "segment $kills ended with an error: $(tail -n 5 "$DIR/seg$kills.log")"
    break  # the run finished before it could be killed again
  fi
  [ $replays -gt 0 ] && sleep "$(jitter $kills)"
  kill -9 $PID 2>/dev/null || true
  wait $PID 2>/dev/null || true
  kills=$((kills + 1))
  [ "$(q "$DB" "PRAGMA integrity_check")" = "ok" ] || fail "integrity_check after kill $kills: $(q "$DB" "PRAGMA integrity_check")"
  logged=$(q "$DB" "SELECT max(iter) FROM metrics WHERE run = 1")
  ckpt=$(q "$DB" "SELECT max(iter) FROM checkpoints WHERE run = 1")
  [ "$logged" -gt "$ckpt" ] && replays=$((replays + 1))
  echo "kill $kills: iterations logged to $logged, last checkpoint $ckpt"
  resume="resume=1"
done
# The last segment runs to the end.
status=$(q "$DB" "SELECT status FROM runs WHERE id = 1")
if [ "$status" != "finished" ]; then
  "$TP" run "$REPO/scripts/$SCRIPT" $ARGS db="$DB" resume=1 > "$DIR/last.log" 2>&1 || fail "the last resume failed: $(tail -n 5 "$DIR/last.log")"
fi
[ "$kills" -ge 1 ] || fail "the run was never killed"
[ "$replays" -ge 1 ] || fail "no kill landed after the last checkpoint: nothing was replayed"
[ "$(q "$DB" "SELECT status || ' ' || count(*) FROM runs")" = "finished 1" ] || fail "runs: $(q "$DB" "SELECT id, status FROM runs")"
[ "$(q "$DB" "PRAGMA integrity_check")" = "ok" ] || fail "integrity_check at the end"

same_rows "$DIR/ref.db" "$DB"
iters=$(q "$DB" "SELECT count(DISTINCT iter) || ' ' || (max(iter) - min(iter) + 1) FROM metrics WHERE run = 1")
set -- $iters
[ "$1" = "$2" ] || fail "iterations missing: $1 distinct over a span of $2"
echo "$kills kills ($replays after the last checkpoint), $1 iterations, every metric and episode row as in the uninterrupted run"
echo "1 passed, 0 failed"
