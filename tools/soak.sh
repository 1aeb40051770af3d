#!/bin/sh
# Long soak of kill-and-resume: for MINUTES, kills a temporal-phasing run on the tank and a
# reward-phasing run on pick-and-place at random moments (tests/lua/test_kill_at_random.sh, a new
# jitter seed each round) and checks every resumed database against its uninterrupted run.
# Stops at the first failure. Not a timed test.
# usage: tools/soak.sh TASKPHASE MINUTES [LOGDIR]
set -eu
TP=$1
MINUTES=$2
LOG=${3:-$(mktemp -d)}
REPO=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$LOG"
end=$(( $(date +%s) + 60 * MINUTES ))
rounds=0 kills=0 replays=0 seed=0
while [ "$(date +%s)" -lt "$end" ]; do
  seed=$((seed + 1))
  for exp in tank pickplace; do
    if [ $exp = tank ]; then
      set -- temporal.lua 40 domain=tank preset=quick budget=163840 n=4 steps=2048 eval_every=3 eval_episodes=2 \
        checkpoint_every=3 threads=2
    else
      set -- reward.lua 20 domain=pickplace preset=quick checkpoint_every=3 threads=2
    fi
    out="$LOG/$exp-$seed.log"
    script=$1 k=$2
    shift 2
    if ! sh "$REPO/tests/lua/test_kill_at_random.sh" "$TP" "$REPO" "$script" "$k" "$seed" "$@" > "$out" 2>&1; then
      echo "FAILED: $exp, jitter seed $seed after $rounds passing rounds ($kills kills); see $out"
      tail -n 5 "$out"
      exit 1
    fi
    line=$(grep " kills (" "$out" | tail -n 1)
    kills=$((kills + ${line%% kills*}))
    r=${line#*(}
    replays=$((replays + ${r%% after*}))
    rounds=$((rounds + 1))
    echo "$(date +%T) $exp seed $seed: $line"
  done
done
echo "soak: $rounds rounds, $kills kills ($replays after the last checkpoint), every resumed database equal to its uninterrupted run, $MINUTES minutes"
