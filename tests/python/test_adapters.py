"""taskphase.sb3.VecEnvAdapter keeps SB3's VecEnv contract (dones, terminal_observation,
TimeLimit.truncated) without SB3 installed; taskphase.results reads a results database written by
the real shell into pandas DataFrames, read-only.
usage: test_adapters.py TASKPHASE_BINARY SCRATCH_DIR"""

import os
import subprocess
import sys

import numpy as np

import taskphase
from checks import check, finish
from taskphase.sb3 import VecEnvAdapter

TP, SCRATCH = sys.argv[1], sys.argv[2]


# SB3's contract on the pendulum's time limit (every instance ends on the same step).
venv = VecEnvAdapter(taskphase.make_vec("pendulum", num_envs=3, seed=2))
check(venv.num_envs == 3 and venv.action_space.shape == (1,), "spaces are the single instance's")
venv.seed(4)
obs = venv.reset()
check(obs.shape == (3, venv.observation_space.shape[0]), "reset returns the observations alone")
T = venv.get_attr("max_episode_steps")[0]
for t in range(T):
    obs, rewards, dones, infos = venv.step(np.zeros((3, 1), dtype=np.float32))
    if t < T - 1:
        check(not dones.any() and infos == [{}, {}, {}], f"step {t}: nothing ended")
check(dones.all(), "the time limit ends every instance")
check(all(i["TimeLimit.truncated"] for i in infos), "a time-limit end is TimeLimit.truncated")
check(all(i["terminal_observation"].shape == obs[0].shape for i in infos), "terminal_observation")
check(all(i["episode"]["l"] == T for i in infos), "episode length in infos")
check(venv.env_is_wrapped(object) == [False] * 3, "env_is_wrapped")
venv.close()

# A database written by the shell, read back as DataFrames.
db = os.path.join(SCRATCH, "results.db")
if os.path.exists(db):
    os.remove(db)
lua = (
    f'local db <close> = taskphase.store.open("{db}") '
    'local run = db:new_run{name = "py", domain = "tank", algorithm = "temporal", seed = 3, '
    'experiment = "adapters", config = {lr = 0.5}} '
    'run:log(1, {eval_score = -1.5, beta = 0.25}, {env_steps = 100, episodes = {{ret = 2, length = 7, score = 1}}}) '
    'run:log(2, {eval_score = 0.5}, {env_steps = 200}) '
    'run:finish()'
)
res = subprocess.run([TP, "run", "-e", lua], capture_output=True, text=True)
check(res.returncode == 0, f"shell wrote the database: {res.stderr[-300:]}")
r = taskphase.results(db)
check(list(r.runs["name"]) == ["py"] and r.runs["seed"][0] == 3, "runs")
check(r.runs["experiment_name"][0] == "adapters" and r.runs["status"][0] == "finished", "run's experiment and status")
m = r.metrics[r.metrics["key"] == "eval_score"]
check(list(m["iter"]) == [1, 2] and list(m["value"]) == [-1.5, 0.5] and list(m["env_steps"]) == [100, 200],
      "metrics in long form")
check(len(r.episodes) == 1 and r.episodes["ret"][0] == 2 and r.episodes["length"][0] == 7, "episodes")
try:
    taskphase.results(os.path.join(SCRATCH, "missing.db"))
    check(False, "a missing database was opened")
except Exception as e:  # sqlite3.OperationalError: read-only mode never creates the file
    check(not os.path.exists(os.path.join(SCRATCH, "missing.db")), f"no file created ({e})")

finish()
