"""taskphase.make_vec: spaces and dtypes of every domain, the Lua path's observations bit for bit,
same-step autoreset as declared, two threads stepping two envs, and bad input refused with
nothing stepped. numpy only; run by ctest (label python) with PYTHONPATH=build/python.
usage: test_vec_env.py TASKPHASE_BINARY"""

import subprocess
import sys
import threading

import numpy as np

import taskphase
from checks import check, finish

TP = sys.argv[1]


# 1. Every domain: shapes, dtypes, spaces, the demonstrator's actions inside the box.
for name in taskphase.domain_names():
    with taskphase.make_vec(name, num_envs=3, threads=2, seed=5) as env:
        obs, infos = env.reset()
        d_obs = env.single_observation_space.shape[0]
        d_act = env.single_action_space.shape[0]
        check(obs.shape == (3, d_obs) and obs.dtype == np.float32, f"{name}: reset obs {obs.shape} {obs.dtype}")
        check(env.observation_space.shape == (3, d_obs), f"{name}: batched observation space")
        check(env.action_space.shape == (3, d_act), f"{name}: batched action space")
        check(env.metadata["autoreset_mode"] is not None, f"{name}: autoreset mode declared")
        a = env.demonstrator_actions()
        check(a.shape == (3, d_act) and a.dtype == np.float32, f"{name}: demonstrator actions {a.shape}")
        lo, hi = env.single_action_space.low, env.single_action_space.high
        check(bool(np.all(a >= lo) and np.all(a <= hi)), f"{name}: demonstrator inside the box")
        obs, r, term, trunc, infos = env.step(a)
        check(obs.shape == (3, d_obs) and r.shape == (3,) and r.dtype == np.float32, f"{name}: step shapes")
        check(term.dtype == np.bool_ and trunc.dtype == np.bool_, f"{name}: flags are bool")

# 2. The same seed gives the Lua path's observations bit for bit (tank, demonstrator actions).
STEPS = 40
lua = (
    'local env = taskphase.make("tank", {n = 4, seed = 9, threads = 1}) '
    'local obs = env:reset() '
    f'for s = 1, {STEPS} do obs = env:step(env:demonstrator()) end '
    'local t = obs:totable() local out = {} '
    'for i = 1, #t do for k = 1, #t[i] do out[#out + 1] = string.format("%a", t[i][k]) end end '
    'print(table.concat(out, " "))'
)
res = subprocess.run([TP, "run", "-e", lua], capture_output=True, text=True)
check(res.returncode == 0, f"Lua path ran: {res.stderr[-300:]}")
if res.returncode == 0:
    lua_obs = np.array([float.fromhex(x) for x in res.stdout.split()], dtype=np.float32)
    with taskphase.make_vec("tank", num_envs=4, threads=2, seed=9) as env:
        obs, _ = env.reset()
        for _ in range(STEPS):
            obs, *_ = env.step(env.demonstrator_actions())
    check(lua_obs.size == 4 * obs.shape[1] and np.array_equal(lua_obs, obs.reshape(-1)),
          "python observations equal the Lua path's bit for bit (2 threads against 1)")

# 3. Same-step autoreset: an ended episode's last observation in infos, the new one returned.
with taskphase.make_vec("pendulum", num_envs=2, threads=1, seed=3) as env:
    env.reset()
    T = env.max_episode_steps
    zeros = np.zeros((2, 1), dtype=np.float32)
    for t in range(T):
        obs, r, term, trunc, infos = env.step(zeros)
        if t < T - 1:
            check(infos == {}, "no final_obs before the time limit")
    check(bool(trunc.all()), "the time limit truncates every instance")
    check(bool(infos["_final_obs"].all()) and infos["final_obs"][0].shape == (obs.shape[1],),
          "final_obs given for every ended instance")
    check(not np.array_equal(infos["final_obs"][0], obs[0]), "the returned obs is the new episode's")
    check(infos["final_info"][1]["length"] == T, "final_info holds the episode's length")

# 4. Two threads step two envs at once (the GIL released while C++ steps), each as it would alone.
def run(seed, out):
    with taskphase.make_vec("tank", num_envs=8, threads=1, seed=seed) as env:
        env.reset()
        for _ in range(200):
            obs, *_ = env.step(env.demonstrator_actions())
        out.append(obs)

alone = []
run(11, alone)
together = [[], []]
threads = [threading.Thread(target=run, args=(11, together[k])) for k in range(2)]
for t in threads:
    t.start()
for t in threads:
    t.join()
check(all(np.array_equal(together[k][0], alone[0]) for k in range(2)), "two envs on two threads")

# 4b. The goal-conditioned view (Fetch convention): the step's reward is compute_reward of the
# goal the step achieved and the episode's desired goal, at every step, episode ends included.
for name in ("pickplace", "slide", "reach"):
    with taskphase.make_vec(name, num_envs=4, threads=2, seed=3, dict_obs=True) as env:
        obs, _ = env.reset()
        g = env.goal_dim
        check(set(obs) == {"observation", "achieved_goal", "desired_goal"}, f"{name}: dict keys")
        check(obs["achieved_goal"].shape == (4, g) and obs["desired_goal"].shape == (4, g), f"{name}: goal shapes")
        check(obs["observation"].shape[1] + g == env._env.obs_dim, f"{name}: observation without the goal")
        ended_seen, agree = 0, True
        for t in range(env.max_episode_steps + 5):
            desired_before = obs["desired_goal"]
            obs, r, term, trunc, infos = env.step(env.demonstrator_actions())
            achieved = np.array([infos["final_obs"][i]["achieved_goal"] if infos and infos["_final_obs"][i]
                                 else obs["achieved_goal"][i] for i in range(4)])
            agree &= bool(np.array_equal(env.compute_reward(achieved, desired_before, None), r))
            if infos:
                ended_seen += int(infos["_final_obs"].sum())
                agree &= all(np.array_equal(infos["final_obs"][i]["desired_goal"], desired_before[i])
                             for i in np.flatnonzero(infos["_final_obs"]))
        check(agree, f"{name}: rewards equal compute_reward at every step")
        check(ended_seen >= 4, f"{name}: episodes ended during the check ({ended_seen})")
        batch = np.zeros((5, 4, g), dtype=np.float32)
        check(env.compute_reward(batch, batch, None).shape == (5, 4), f"{name}: compute_reward keeps leading dims")
        try:
            env.compute_reward(np.zeros((4, g + 1), dtype=np.float32), np.zeros((4, g + 1), dtype=np.float32), None)
            check(False, f"{name}: compute_reward took rows of the wrong width")
        except ValueError as e:
            check(f"rows of {g}" in str(e), f"{name}: compute_reward error: {e}")
try:
    taskphase.make_vec("tank", dict_obs=True)
    check(False, "a dict view of the tank")
except ValueError as e:
    check("not goal-conditioned" in str(e), f"dict view of the tank: {e}")

# 4c. copy=False: the same values as copies, as views the next step overwrites; a closed env's
# views stay readable.
with taskphase.make_vec("tank", num_envs=4, seed=8) as a, taskphase.make_vec("tank", num_envs=4, seed=8, copy=False) as b:
    a.reset(), b.reset()
    same, kept = True, None
    for t in range(30):
        act = a.demonstrator_actions()
        oa, ra, ta, tra, _ = a.step(act)
        ob, rb, tb, trb, _ = b.step(act)
        same &= bool(np.array_equal(oa, ob) and np.array_equal(ra, rb) and np.array_equal(ta, tb) and np.array_equal(tra, trb))
        if t == 10:
            kept, kept_copy = ob, ob.copy()
    check(same, "copy=False gives the values copies give")
    check(not np.array_equal(kept, kept_copy) and np.array_equal(kept, ob), "a view is overwritten by the next step")
    check(ob.dtype == np.float32 and tb.dtype == np.bool_, "views' dtypes")
    b.close()
    check(np.isfinite(kept).all(), "a closed env's view stays readable")

# 5. Bad input: a clear ValueError naming the expected shape, nothing stepped.
with taskphase.make_vec("tank", num_envs=2, threads=1, seed=1) as env:
    env.reset()
    a = env.demonstrator_actions()
    for bad, word in [(a[:1], "shape"), (a.astype(np.float64), "float32"), (a.reshape(-1), "shape")]:
        try:
            env.step(bad)
            check(False, f"bad actions ({word}) were stepped")
        except ValueError as e:
            check("(2, 3)" in str(e), f"the error names the expected shape: {e}")
    nan = a.copy()
    nan[1, 0] = np.nan
    try:
        env.step(nan)
        check(False, "NaN actions were stepped")
    except ValueError as e:
        check("NaN" in str(e) and "nothing was stepped" in str(e), f"NaN error: {e}")
    # nothing stepped: the next good step is the first one, as on a fresh env
    obs1, *_ = env.step(a)
with taskphase.make_vec("tank", num_envs=2, threads=1, seed=1) as fresh:
    fresh.reset()
    obs2, *_ = fresh.step(fresh.demonstrator_actions())
check(np.array_equal(obs1, obs2), "refused steps left the env as it was")
for call, word in [(lambda: taskphase.make_vec("chess"), "known"),
                   (lambda: taskphase.make_vec("tank", episode_stepz=5), "episode_stepz"),
                   (lambda: taskphase.make_vec("tank", num_envs=0), "num_envs")]:
    try:
        call()
        check(False, f"accepted ({word})")
    except ValueError as e:
        check(word in str(e), f"error names {word}: {e}")
env = taskphase.make_vec("tank", num_envs=1)
env.close()
try:
    env.step(np.zeros((1, 3), dtype=np.float32))
    check(False, "a closed env stepped")
except RuntimeError as e:
    check("closed" in str(e), f"closed env: {e}")

finish()
