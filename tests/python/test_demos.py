"""`taskphase demos` and taskphase.load_demos: the trajectories replay bit for bit on make_vec
with the same seed (observations, rewards, the demonstrator's actions), in imitation's layout;
bad requests are refused.
usage: test_demos.py TASKPHASE_BINARY SCRATCH_DIR"""

import os
import subprocess
import sys

import numpy as np

import taskphase
from checks import check, finish

TP, SCRATCH = sys.argv[1], sys.argv[2]


path = os.path.join(SCRATCH, "demos.npz")
for domain, extra in [("pickplace", []), ("tank", ["episode_steps=300"])]:
    r = subprocess.run([TP, "demos", domain, "-n", "6", "--envs", "6", "--seed", "4", "-o", path, *extra],
                       capture_output=True, text=True)
    check(r.returncode == 0 and "6 episodes" in r.stdout, f"{domain}: demos: {r.stderr}")
    trajs = taskphase.load_demos(path)
    check(len(trajs) == 6, f"{domain}: 6 trajectories")
    opts = dict(kv.split("=") for kv in extra)
    opts = {k: int(v) for k, v in opts.items()}
    with taskphase.make_vec(domain, num_envs=6, seed=4, **opts) as env:
        obs, _ = env.reset()
        T = len(trajs[0]["acts"])
        same = all(len(t["acts"]) == T for t in trajs)
        check(same, f"{domain}: equal lengths (all end on the time limit)")
        ok_obs = all(np.array_equal(trajs[i]["obs"][0], obs[i]) for i in range(6))
        ok_act = ok_rew = True
        for t in range(T):
            a = env.demonstrator_actions()
            ok_act &= all(np.array_equal(trajs[i]["acts"][t], a[i]) for i in range(6))
            obs, rew, term, trunc, infos = env.step(np.stack([trajs[i]["acts"][t] for i in range(6)]))
            ok_rew &= all(trajs[i]["rews"][t] == rew[i] for i in range(6))
            last = infos["final_obs"] if infos else obs
            ok_obs &= all(np.array_equal(trajs[i]["obs"][t + 1], last[i]) for i in range(6))
        check(ok_obs and ok_act and ok_rew, f"{domain}: obs {ok_obs}, demonstrator actions {ok_act}, rewards {ok_rew} replay")
        check(all(not t["terminal"] for t in trajs), f"{domain}: time-limit ends are not terminal")
with np.load(path) as z:
    check(z["obs"].shape[0] == z["acts"].shape[0] + 6 and z["indices"].shape == (5,), "imitation's layout")
for args, word in [(["demos", "chess", "-n", "2", "-o", path], "chess"),
                   (["demos", "tank", "-n", "0", "-o", path], "-n"),
                   (["demos", "tank", "-n", "2"], "usage"),
                   (["demos", "tank", "-n", "2", "-o", path, "episode_stepz=3"], "episode_stepz")]:
    r = subprocess.run([TP, *args], capture_output=True, text=True)
    check(r.returncode != 0 and word in r.stderr, f"demos {' '.join(args[1:])}: {r.stderr.strip()}")

finish()
