"""`taskphase export` and taskphase.load_policy: the numpy forward pass gives the C++ agent's
mean actions to 1e-5 on 1000 states, for a shared tanh trunk, separate ReLU networks and a
network without observation normalisation; bad requests are refused by name.
usage: test_export.py TASKPHASE_BINARY REPO SCRATCH_DIR"""

import os
import subprocess
import sys

import numpy as np

import taskphase
from checks import check, finish

TP, REPO, SCRATCH = sys.argv[1], sys.argv[2], sys.argv[3]


def run(*args):
    return subprocess.run([TP, *args], capture_output=True, text=True, cwd=SCRATCH)


# The C++ agent's mean actions on 1008 states the demonstrator visits (16 instances, 63 steps),
# printed exactly; the first 1000 are compared.
CPP_ACTIONS = """
package.path = "{repo}/scripts/?.lua;" .. package.path
local checkpoint = require("lib.checkpoint")
local db <close> = taskphase.store.open("{db}")
local _, blob = db:latest_checkpoint(1)
local env = taskphase.make("pickplace", {{n = 16, seed = 5, threads = 1}})
local agent = taskphase.load(checkpoint.unpack(blob).agent, env)
local obs = env:reset()
local out = {{}}
for s = 1, 63 do
  local a = agent:act(obs, {{deterministic = true}})
  local o, at = obs:totable(), a:totable()
  for i = 1, #o do
    for k = 1, #o[i] do out[#out + 1] = string.format("%a", o[i][k]) end
    for k = 1, #at[i] do out[#out + 1] = string.format("%a", at[i][k]) end
  end
  obs = env:step(env:demonstrator())
end
print(table.concat(out, " "))
"""

for label, extra in [("shared tanh", []), ("separate relu", ["ppo.topology=separate", "ppo.activation=relu"]),
                     ("no normalisation", ["ppo.norm_obs=false"])]:
    db = os.path.join(SCRATCH, "export.db")
    for f in (db, db + "-wal", db + "-shm"):
        if os.path.exists(f):
            os.remove(f)
    r = run("run", os.path.join(REPO, "scripts/ppo.lua"), "domain=pickplace", "preset=quick", "budget=20000",
            "seed=2", f"db={db}", "quiet=true", *extra)
    check(r.returncode == 0, f"{label}: training run: {r.stderr[-300:]}")
    npz = os.path.join(SCRATCH, "agent.npz")
    r = run("export", db, "1", "-o", npz)
    check(r.returncode == 0 and "wrote" in r.stdout, f"{label}: export: {r.stderr}")
    pol = taskphase.load_policy(npz)
    check(pol.domain == "pickplace" and pol.source.endswith(":1@20"), f"{label}: domain and source: {pol}")
    r = run("run", "-e", CPP_ACTIONS.format(repo=REPO, db=db))
    check(r.returncode == 0, f"{label}: C++ actions: {r.stderr[-300:]}")
    vals = np.array([float.fromhex(x) for x in r.stdout.split()], dtype=np.float32)
    rows = vals.reshape(-1, pol.obs_dim + pol.act_dim)[:1000]
    obs, cpp = rows[:, :pol.obs_dim], rows[:, pol.obs_dim:]
    diff = float(np.max(np.abs(pol.act(obs) - cpp)))
    check(diff <= 1e-5, f"{label}: numpy forward within 1e-5 of the C++ mean actions (max {diff:.2e})")
    print(f"{label}: max |numpy - C++| = {diff:.2e} over {len(obs)} states")
    check(float(np.std(cpp)) > 1e-3, f"{label}: the actions vary over the states")

# Bad requests.
db = os.path.join(SCRATCH, "export.db")
for args, word in [(["export", db, "7", "-o", "x.npz"], "no run 7"),
                   (["export", db, "1@abc", "-o", "x.npz"], "RUN@ITER"),
                   (["export", db, "1"], "usage"),
                   (["export", os.path.join(SCRATCH, "none.db"), "1", "-o", "x.npz"], "none.db")]:
    r = run(*args)
    check(r.returncode != 0 and word in r.stderr, f"export {' '.join(args[1:])}: {r.stderr.strip()}")
check(not os.path.exists(os.path.join(SCRATCH, "x.npz")), "no file after a refused export")
try:
    taskphase.load_policy(os.path.join(SCRATCH, "agent.npz")).act(np.zeros((2, 3)))
    check(False, "act() took observations of the wrong width")
except ValueError as e:
    check("(n, 28)" in str(e), f"act() error: {e}")

finish()
