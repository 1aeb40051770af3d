#!/bin/sh
# A full disk during a run, on a small tmpfs the test mounts: the run stops with an error that
# names the database and says the disk is full, every committed iteration is kept (integrity_check
# ok, no gap), and once the file system has room again the run resumes and ends with every metric
# and episode row equal to an uninterrupted run's. A database on a read-only path is refused at
# open with its name. Needs root (mount); exits 77 (skipped) without it.
# usage: test_disk_full.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
MNT=$DIR/small
mkdir -p "$MNT"
cleanup() { umount "$MNT" 2>/dev/null || true; [ -n "${TP_KEEP:-}" ] || rm -rf "$DIR"; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
. "$REPO/tests/lua/run_rows.sh"

if ! mount -t tmpfs -o size=1m tmpfs "$MNT" 2>/dev/null; then
  echo "SKIPPED: mounting a tmpfs needs root"
  exit 77
fi

# A checkpoint after every iteration fills 1 MB within a few iterations.
ARGS="domain=tank preset=quick env.episode_steps=2048 budget=40960 n=4 steps=2048 eval_every=3 eval_episodes=2 checkpoint_every=1 threads=1 final_eval=0 seed=5"

"$TP" run "$REPO/scripts/temporal.lua" $ARGS db="$DIR/ref.db" > "$DIR/ref.log" 2>&1 || fail "uninterrupted run failed: $(tail -n 5 "$DIR/ref.log")"

DB=$MNT/run.db
if "$TP" run "$REPO/scripts/temporal.lua" $ARGS db="$DB" > "$DIR/full.log" 2>&1; then
  fail "the run finished on a 1 MB file system: the test needs a bigger run"
fi
grep -q "database '$DB': database or disk is full" "$DIR/full.log" || fail "the error does not name the database and the full disk: $(grep -v '^\s' "$DIR/full.log" | tail -n 3)"
[ "$(q "$DB" "PRAGMA integrity_check")" = "ok" ] || fail "integrity_check after the full disk"
kept=$(q "$DB" "SELECT count(DISTINCT iter) || ' ' || (max(iter) + 1) FROM metrics WHERE run = 1")
set -- $kept
[ "$1" = "$2" ] || fail "iterations missing after the full disk: $1 distinct of 0..$(($2 - 1))"
[ "$1" -ge 2 ] || fail "only $1 iterations were committed before the disk was full"
# Every committed iteration is the uninterrupted run's, row for row.
q "$DIR/ref.db" "$VALUES" | awk -F, -v n="$1" '$1 < n' > "$DIR/ref.part"
q "$DB" "$VALUES" > "$DIR/run.part"
cmp -s "$DIR/ref.part" "$DIR/run.part" || fail "the committed iterations differ from the uninterrupted run's"
echo "disk full after $1 iterations: $(grep -o "database '[^']*': database or disk is full" "$DIR/full.log")"

# Room again: the run resumes from its last checkpoint and ends as the uninterrupted run did.
mount -o remount,size=64m "$MNT" || fail "cannot grow the tmpfs"
"$TP" run "$REPO/scripts/temporal.lua" $ARGS db="$DB" resume=1 > "$DIR/resume.log" 2>&1 || fail "the resume failed: $(tail -n 5 "$DIR/resume.log")"
[ "$(q "$DB" "SELECT status FROM runs WHERE id = 1")" = "finished" ] || fail "the resumed run did not finish"
same_rows "$DIR/ref.db" "$DB"
echo "resumed once space was back: every metric and episode row as in the uninterrupted run"

# A database on a read-only file system is refused at open, naming it.
umount "$MNT"
mount -t tmpfs -o size=64m tmpfs "$MNT"
cp "$DIR/ref.db" "$MNT/ro.db"
mount -o remount,ro "$MNT"
if "$TP" run "$REPO/scripts/temporal.lua" $ARGS db="$MNT/ro.db" > "$DIR/ro.log" 2>&1; then
  fail "a run on a read-only file system did not fail"
fi
grep -q "$MNT/ro.db" "$DIR/ro.log" || fail "the read-only error does not name the database: $(grep -v '^\s' "$DIR/ro.log" | tail -n 3)"
echo "read-only: $(grep -v '^\s' "$DIR/ro.log" | grep "$MNT/ro.db" | head -n 1)"
# Reading it still works: queries open read-only.
[ "$(q "$MNT/ro.db" "SELECT status FROM runs WHERE id = 1")" = "finished" ] || fail "a query on the read-only database failed"
echo "1 passed, 0 failed"
