#!/bin/sh
# The C++ learner against a PyTorch peer on the same environment, in one sitting:
# examples/cleanrl_ppo.py (CleanRL-style PPO on taskphase.make_vec) and `taskphase run`:
#   pendulum: scripts/reference.lua algo=ppo (rl-baselines3-zoo's settings, 100 k steps) against
#             the example's defaults (the same settings), seeds 1-3: env-steps/s and the final
#             evaluation (the mean action over 100 fresh episodes);
#   tank:     the quick PPO preset's learner (scripts/ppo.lua, 16 x 512 steps per update, (128,
#             128) separate tanh networks, 3 epochs of 1024) against the example with the same
#             settings, BUDGET env steps each: env-steps/s of training.
# One thread each (torch and the engine), one process at a time.
# usage: bench/python_peer.sh [BUILD_DIR] [TANK_BUDGET]   (docs/benchmarks.md)
set -eu
cd "$(dirname "$0")/.."
BUILD=${1:-build}
BUDGET=${2:-163840}
TP=$BUILD/shell/taskphase
PY=/usr/bin/python3
export PYTHONPATH=$BUILD/python
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
echo "# $(uname -n) $(lscpu | sed -n 's/^Model name: *//p') $(nproc) cores; $(date -u +%Y-%m-%dT%H:%MZ); $($TP --version)"
for s in 1 2 3; do
  "$TP" run scripts/reference.lua algo=ppo seed=$s db="$DIR/ref$s.db" threads=1 quiet=true > "$DIR/cpp.txt" 2>&1
  "$TP" sql --csv "$DIR/ref$s.db" "SELECT (SELECT env_steps FROM metrics WHERE key = 'train_steps_per_s' ORDER BY iter DESC LIMIT 1), (SELECT round(value, 1) FROM metrics WHERE key = 'train_steps_per_s' ORDER BY iter DESC LIMIT 1), (SELECT round(value, 1) FROM metrics WHERE key = 'final_eval_return')" |
    tail -n 1 | awk -F, -v s=$s '{print "pendulum taskphase seed=" s " env_steps=" $1 " env_steps_per_s=" $2 " eval_return=" $3}'
  "$PY" examples/cleanrl_ppo.py --domain pendulum --seed $s > "$DIR/py.json"
  "$PY" -c "import json,sys; r=json.load(open(sys.argv[1])); print(f\"pendulum torch_peer seed={r['seed']} env_steps={r['env_steps']} env_steps_per_s={r['env_steps_per_s']} eval_return={r['eval_return']:.1f}\")" "$DIR/py.json"
done
"$TP" run scripts/ppo.lua domain=tank preset=quick seed=1 threads=1 budget=$BUDGET eval_every=100000 final_eval=1 \
  db="$DIR/tank.db" quiet=true > "$DIR/tank.txt" 2>&1
"$TP" sql --csv "$DIR/tank.db" "SELECT env_steps, round(env_steps / value, 2), round(value, 1) FROM metrics WHERE key = 'train_steps_per_s' ORDER BY iter DESC LIMIT 1" |
  tail -n 1 | awk -F, '{print "tank taskphase env_steps=" $1 " wall_s=" $2 " env_steps_per_s=" $3}'
"$PY" examples/cleanrl_ppo.py --domain tank --seed 1 --num-envs 16 --num-steps 512 --total-timesteps $BUDGET \
  --hidden 128 128 --update-epochs 3 --minibatch-size 1024 --learning-rate 3e-4 --gamma 0.99 --gae-lambda 0.94 \
  --clip-coef 0.3 --ent-coef 0.005 --eval-episodes 1 > "$DIR/tank.json"
"$PY" -c "import json,sys; r=json.load(open(sys.argv[1])); print(f\"tank torch_peer env_steps={r['env_steps']} wall_s={r['wall_s']} env_steps_per_s={r['env_steps_per_s']}\")" "$DIR/tank.json"
