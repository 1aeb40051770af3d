#!/bin/sh
# Data-parallel `taskphase run` under mpirun (docs/scaling.md), one process-level check per mode:
#   np1     mpirun -np 1 writes exactly the rows of the same run without mpirun;
#   np2     two ranks: one run and one set of rows (every rank's episodes, global instance
#           numbers), the same beta and policy on both ranks (each rank's closing line and the
#           store's phases), the same np and seed twice give identical rows; bad input refused
#           (a method without a data-parallel update, instances not shared evenly, a resume on
#           another rank count) before the store changes;
#   reward  reward phasing (AIRL) on two ranks, on pick-and-place: both ranks end with the same
#           policy and discriminator, the same np and seed give identical rows, mpirun -np 1
#           gives the rows of a run without mpirun, and a finished run extended with budget=
#           (every rank's discriminator restored from the checkpoint) has the rows of a run given
#           that budget from the start; a discriminator batch the ranks cannot share is refused;
#   kill    rank 1 killed with SIGKILL after a checkpoint: the job ends with an error, the store
#           passes integrity_check and keeps the committed iterations, and resume=1 on two ranks
#           finishes the run with the rows of an uninterrupted two-rank run.
# usage: test_mpirun.sh MODE TASKPHASE REPO MPIEXEC
set -eu
MODE=$1
TP=$2
REPO=$3
MPIEXEC=$4
DIR=$(mktemp -d)
[ -n "${TP_KEEP:-}" ] && echo "keeping $DIR"
[ -n "${TP_KEEP:-}" ] || trap 'rm -rf "$DIR"' EXIT

fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
. "$REPO/tests/lua/run_rows.sh"

# Root in containers and CI needs the two variables; --oversubscribe lets 2 ranks run on a
# machine that reports fewer slots; --bind-to none leaves the ranks' threads unpinned.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpi() { np=$1; shift; "$MPIEXEC" -np "$np" --oversubscribe --bind-to none "$@"; }

# A short temporal-phasing run on the tank: behaviour cloning, 10 iterations of 2048 steps (the 4
# instances finish their 2048-step games every 4th iteration, and the schedule checks each such
# window of 4 episodes), evaluations and checkpoints every 3.
ARGS="domain=tank preset=quick env.episode_steps=2048 seed=5 budget=20480 n=4 steps=2048 phase_window=4 pretrain_steps=8192 eval_every=3 eval_episodes=2 checkpoint_every=3 final_eval=2 threads=1"
SCRIPT=$REPO/scripts/temporal.lua

# every_rank LOG K: the K "rank r of K" closing lines agree on everything but the rank.
every_rank() {
  lines=$(grep -c "^rank [0-9]* of $2: " "$1" || true)
  [ "$lines" = "$2" ] || fail "$1 has $lines closing rank lines, expected $2: $(tail -n 5 "$1")"
  distinct=$(grep "^rank [0-9]* of $2: " "$1" | sed 's/^rank [0-9]* of //' | sort -u | wc -l)
  [ "$distinct" = 1 ] || fail "the ranks end differently: $(grep "^rank [0-9]* of $2: " "$1")"
}

case $MODE in
np1)
  "$TP" run "$SCRIPT" $ARGS db="$DIR/ref.db" > "$DIR/ref.log" 2>&1 || fail "the run without mpirun failed: $(tail -n 5 "$DIR/ref.log")"
  mpi 1 "$TP" run "$SCRIPT" $ARGS db="$DIR/np1.db" > "$DIR/np1.log" 2>&1 || fail "the run under mpirun -np 1 failed: $(tail -n 5 "$DIR/np1.log")"
  same_rows "$DIR/ref.db" "$DIR/np1.db"
  [ "$(q "$DIR/ref.db" "SELECT group_concat(idx || ':' || beta || ':' || first_iter, ' ') FROM phases")" = \
    "$(q "$DIR/np1.db" "SELECT group_concat(idx || ':' || beta || ':' || first_iter, ' ') FROM phases")" ] || fail "the phases differ"
  echo "mpirun -np 1: every metric, episode and phase row as without mpirun"
  ;;
np2)
  for k in a b; do
    mpi 2 "$TP" run "$SCRIPT" $ARGS db="$DIR/$k.db" > "$DIR/$k.log" 2>&1 || fail "np=2 run $k failed: $(tail -n 8 "$DIR/$k.log")"
    every_rank "$DIR/$k.log" 2
    [ "$(q "$DIR/$k.db" "SELECT count(*) || ' ' || status FROM runs")" = "1 finished" ] || fail "runs of $k: $(q "$DIR/$k.db" "SELECT id, status FROM runs")"
  done
  same_rows "$DIR/a.db" "$DIR/b.db"
  # One set of rows: each iteration once, 20480 steps over both ranks in 10 iterations.
  [ "$(q "$DIR/a.db" "SELECT count(DISTINCT iter) || ' ' || max(env_steps) FROM metrics WHERE iter > 0")" = "10 20480" ] ||
    fail "iterations and steps: $(q "$DIR/a.db" "SELECT count(DISTINCT iter), max(env_steps) FROM metrics WHERE iter > 0")"
  dup=$(q "$DIR/a.db" "SELECT count(*) FROM (SELECT iter, key FROM metrics GROUP BY run, iter, key HAVING count(*) > 1)")
  [ "$dup" = 0 ] || fail "$dup metric rows are repeated"
  # Training episodes of both ranks: 2 instances each, numbered 1..4 over the run.
  [ "$(q "$DIR/a.db" "SELECT group_concat(instance, ' ') FROM (SELECT DISTINCT instance FROM episodes WHERE json_extract(info, '\$.eval') IS NULL ORDER BY instance)")" = "1 2 3 4" ] ||
    fail "training episodes' instances: $(q "$DIR/a.db" "SELECT DISTINCT instance FROM episodes")"
  [ "$(q "$DIR/a.db" "SELECT json_extract(config, '\$.ranks') FROM runs")" = 2 ] || fail "the run's config does not say 2 ranks"
  # beta rose during the run (a phases row per raise), and both ranks ended on the last one.
  phases=$(q "$DIR/a.db" "SELECT count(*) FROM phases")
  [ "$phases" -ge 2 ] || fail "beta never rose ($phases phases)"
  last=$(q "$DIR/a.db" "SELECT beta FROM phases ORDER BY idx DESC LIMIT 1")
  ranked=$(grep "^rank 0 of 2: " "$DIR/a.log" | sed 's/.*beta \([^,]*\),.*/\1/')
  awk -v a="$last" -v b="$ranked" 'BEGIN { exit !(a + 0 == b + 0) }' || fail "the store's last beta $last, the ranks' $ranked"

  # Refused before anything is written: no data-parallel update, uneven instances, another K.
  if mpi 2 "$TP" run "$REPO/scripts/rnd.lua" domain=tank db="$DIR/bad.db" > "$DIR/bad.log" 2>&1; then fail "RND on 2 ranks was accepted"; fi
  grep -q "data-parallel training (2 MPI ranks) supports the temporal, reward and ppo methods, not rnd" "$DIR/bad.log" || fail "no clear refusal of RND: $(tail -n 5 "$DIR/bad.log")"
  if mpi 2 "$TP" run "$SCRIPT" domain=tank n=3 steps=3072 db="$DIR/bad.db" > "$DIR/bad.log" 2>&1; then fail "n=3 on 2 ranks was accepted"; fi
  grep -q "n=3 instances cannot be shared by 2 ranks" "$DIR/bad.log" || fail "no clear refusal of n=3: $(tail -n 5 "$DIR/bad.log")"
  [ ! -e "$DIR/bad.db" ] || fail "a refused run created its store"
  if "$TP" run "$SCRIPT" db="$DIR/a.db" resume=1 budget=61440 > "$DIR/bad.log" 2>&1; then fail "a 2-rank run resumed on 1"; fi
  grep -q "the run was trained on 2 ranks and this is 1: resume it with mpirun -np 2" "$DIR/bad.log" || fail "no clear refusal of the resume on 1 rank: $(tail -n 5 "$DIR/bad.log")"
  [ "$(q "$DIR/a.db" "SELECT status FROM runs")" = finished ] || fail "the refused resume changed the run"
  echo "np=2: one run, $phases phases, the same beta and policy on both ranks, identical rows twice; bad input refused"
  ;;
reward)
  # 8 iterations of 16 instances x 64 steps (two 50-step episodes each), 4 discriminator steps
  # of 1024 transitions per side each, checkpoints every 3; final_eval=0 so that a finished run
  # extended with budget= compares row for row.
  RARGS="domain=pickplace preset=quick seed=5 eval_every=3 eval_episodes=2 checkpoint_every=3 final_eval=0 threads=1"
  RSCRIPT=$REPO/scripts/reward.lua
  "$TP" run "$RSCRIPT" $RARGS budget=8192 db="$DIR/ref.db" > "$DIR/ref.log" 2>&1 || fail "the run without mpirun failed: $(tail -n 5 "$DIR/ref.log")"
  mpi 1 "$TP" run "$RSCRIPT" $RARGS budget=8192 db="$DIR/np1.db" > "$DIR/np1.log" 2>&1 || fail "reward phasing under mpirun -np 1 failed: $(tail -n 5 "$DIR/np1.log")"
  same_rows "$DIR/ref.db" "$DIR/np1.db"
  for k in a b; do
    mpi 2 "$TP" run "$RSCRIPT" $RARGS budget=8192 db="$DIR/$k.db" > "$DIR/$k.log" 2>&1 || fail "np=2 reward run $k failed: $(tail -n 8 "$DIR/$k.log")"
    every_rank "$DIR/$k.log" 2
    grep -q "^rank 1 of 2: .*, discriminator checksum " "$DIR/$k.log" || fail "no discriminator checksum in the ranks' lines: $(grep '^rank' "$DIR/$k.log")"
  done
  same_rows "$DIR/a.db" "$DIR/b.db"
  # The discriminator trained: 4 steps in each of the 8 iterations, on both ranks' rows.
  [ "$(q "$DIR/a.db" "SELECT CAST(sum(value) AS INTEGER) FROM metrics WHERE key = 'disc_steps'")" = 32 ] ||
    fail "discriminator steps: $(q "$DIR/a.db" "SELECT iter, value FROM metrics WHERE key = 'disc_steps'")"
  # Two ranks are not one: their discriminator saw other samples than the single process's.
  [ "$(q "$DIR/ref.db" "SELECT printf('%.17g', value) FROM metrics WHERE iter = 8 AND key = 'disc_loss'")" != \
    "$(q "$DIR/a.db" "SELECT printf('%.17g', value) FROM metrics WHERE iter = 8 AND key = 'disc_loss'")" ] ||
    fail "the 2-rank run's discriminator loss equals the single process's"
  # Extending a finished 2-rank run restores each rank's discriminator (its own sampling streams).
  # It ends at iteration 3, where the uninterrupted run evaluates and checkpoints as well.
  mpi 2 "$TP" run "$RSCRIPT" $RARGS budget=3072 db="$DIR/c.db" > "$DIR/c1.log" 2>&1 || fail "the short np=2 run failed: $(tail -n 8 "$DIR/c1.log")"
  mpi 2 "$TP" run "$RSCRIPT" resume=1 budget=8192 db="$DIR/c.db" > "$DIR/c2.log" 2>&1 || fail "the extension on 2 ranks failed: $(tail -n 8 "$DIR/c2.log")"
  every_rank "$DIR/c2.log" 2
  same_rows "$DIR/a.db" "$DIR/c.db"
  # A discriminator batch of 1025 transitions cannot be cut in two.
  if mpi 2 "$TP" run "$RSCRIPT" $RARGS budget=2048 airl.batch=1025 db="$DIR/bad.db" > "$DIR/bad.log" 2>&1; then fail "airl.batch=1025 on 2 ranks was accepted"; fi
  grep -q "batch 1025 must be a multiple of the 2 ranks" "$DIR/bad.log" || fail "no clear refusal of airl.batch=1025: $(tail -n 5 "$DIR/bad.log")"
  echo "reward phasing on 2 ranks: one policy and discriminator, identical rows twice, np=1 as without mpirun, the extension row for row"
  ;;
kill)
  mpi 2 "$TP" run "$SCRIPT" $ARGS db="$DIR/ref.db" > "$DIR/ref.log" 2>&1 || fail "the uninterrupted np=2 run failed: $(tail -n 8 "$DIR/ref.log")"
  DB=$DIR/run.db
  mpi 2 "$TP" run "$SCRIPT" $ARGS db="$DB" > "$DIR/killed.log" 2>&1 &
  JOB=$!
  # Rank 1, found among the job's processes (the shell running mpi(), mpirun, the ranks) by the
  # rank Open MPI gives it; then a checkpoint and an iteration past it (so the resume has to
  # replay), and the kill at once.
  victim=""
  for _ in $(seq 1 600); do
    for pid in $(pgrep -P $JOB) $(for c in $(pgrep -P $JOB); do pgrep -P $c; done); do
      if tr '\0' '\n' < /proc/$pid/environ 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=1"; then victim=$pid; fi
    done
    [ -n "$victim" ] && break
    sleep 0.05
  done
  [ -n "$victim" ] || fail "rank 1 not found among the job's processes"
  ready=0
  for _ in $(seq 1 1200); do
    ahead=$(q "$DB" "SELECT (SELECT max(iter) FROM metrics WHERE run = 1) > (SELECT max(iter) FROM checkpoints WHERE run = 1)" 2>/dev/null || echo 0)
    [ "$ahead" = 1 ] && { ready=1; break; }
    kill -0 $JOB 2>/dev/null || break
    sleep 0.02
  done
  [ $ready = 1 ] || fail "the run ended before it could be killed: $(tail -n 5 "$DIR/killed.log")"
  kill -9 "$victim"
  if wait $JOB; then fail "the job whose rank 1 was killed ended without an error"; fi
  grep -q "rank 1 .* exited on signal 9" "$DIR/killed.log" || fail "mpirun did not say which rank died: $(tail -n 5 "$DIR/killed.log")"
  [ "$(q "$DB" "PRAGMA integrity_check")" = ok ] || fail "integrity_check after the kill: $(q "$DB" "PRAGMA integrity_check")"
  logged=$(q "$DB" "SELECT max(iter) FROM metrics WHERE run = 1")
  ckpt=$(q "$DB" "SELECT max(iter) FROM checkpoints WHERE run = 1")
  [ "$logged" -ge "$ckpt" ] && [ "$ckpt" -ge 3 ] || fail "after the kill: iterations to $logged, checkpoint $ckpt"
  [ "$(q "$DB" "SELECT status FROM runs")" != finished ] || fail "the killed run says finished"
  mpi 2 "$TP" run "$SCRIPT" $ARGS db="$DB" resume=1 > "$DIR/resumed.log" 2>&1 || fail "the resume on 2 ranks failed: $(tail -n 8 "$DIR/resumed.log")"
  grep -q "resuming run 1 from iteration $ckpt" "$DIR/resumed.log" || fail "the resume did not start from checkpoint $ckpt: $(head -n 3 "$DIR/resumed.log")"
  every_rank "$DIR/resumed.log" 2
  [ "$(q "$DB" "SELECT count(*) || ' ' || status FROM runs")" = "1 finished" ] || fail "runs after the resume: $(q "$DB" "SELECT id, status FROM runs")"
  same_rows "$DIR/ref.db" "$DB"
  echo "rank 1 killed at iteration $logged (checkpoint $ckpt); the resume on 2 ranks gave the uninterrupted run's rows"
  ;;
*)
  fail "unknown mode '$MODE' (np1, np2 or kill)"
  ;;
esac
echo "1 passed, 0 failed"
