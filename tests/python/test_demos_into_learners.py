"""demos=PATH: demonstrations written by `taskphase demos`, rewritten by taskphase.save_demos, and
rewritten as imitation saves them (numpy.savez_compressed, float64, pickled infos) train reward
phasing (AIRL and its warm start) and HER to bit-identical results; a changed file changes them;
HER's demonstration buffer holds the file's transitions; bad files are refused before a run exists.
usage: test_demos_into_learners.py TASKPHASE_BINARY SOURCE_DIR SCRATCH_DIR"""

import os
import sqlite3
import subprocess
import sys

import numpy as np

import taskphase
from checks import check, finish

TP, SRC, SCRATCH = sys.argv[1], sys.argv[2], sys.argv[3]
os.makedirs(SCRATCH, exist_ok=True)
path = lambda name: os.path.join(SCRATCH, name)

r = subprocess.run([TP, "demos", "slide", "-n", "12", "--seed", "3", "-o", path("c.npz")],
                   capture_output=True, text=True)
check(r.returncode == 0, f"taskphase demos: {r.stderr}")
trajs = taskphase.load_demos(path("c.npz"))
steps = sum(len(t["acts"]) for t in trajs)
check(all("achieved_goals" in t and t["achieved_goals"].shape == (len(t["obs"]), 3) for t in trajs),
      "slide's trajectories carry an achieved goal beside every observation")
taskphase.save_demos(path("py.npz"), trajs, domain="slide")
with np.load(path("c.npz")) as z:
    d = dict(z)
np.savez_compressed(path("imitation.npz"), obs=d["obs"].astype(np.float64), acts=d["acts"].astype(np.float64),
                    rews=d["rews"].astype(np.float64), terminal=d["terminal"], indices=d["indices"],
                    achieved_goals=d["achieved_goals"], infos=np.array([{}] * len(d["acts"]), dtype=object))
d["obs"][5] += 0.01
np.savez(path("changed.npz"), **d)


def run(script, demos, db, *extra):
    if os.path.exists(db):
        os.remove(db)
    domain = [] if any(e.startswith("domain=") for e in extra) else ["domain=slide"]
    r = subprocess.run([TP, "run", os.path.join(SRC, "scripts", script), *domain, f"demos={demos}",
                        "threads=1", f"db={db}", "quiet=true", *extra], capture_output=True, text=True)
    return r


def metrics(db):
    with sqlite3.connect(db) as c:
        rows = c.execute("SELECT iter, key, value FROM metrics WHERE key NOT LIKE '%seconds%' AND key NOT LIKE "
                         "'%per_s%' AND key <> 'wall_s' ORDER BY iter, key").fetchall()
    return rows


# Reward phasing: its discriminator's demonstrations and its behaviour-cloning warm start.
got = {}
for name in ["c", "py", "imitation", "changed"]:
    r = run("reward.lua", path(name + ".npz"), path(name + "_rp.db"), "budget=16384")
    check(r.returncode == 0, f"reward phasing with {name}.npz: {r.stderr.strip()[-300:]}")
    got[name] = metrics(path(name + "_rp.db")) if r.returncode == 0 else []
check(len(got["c"]) > 50 and got["c"] == got["py"], "save_demos' file trains reward phasing as taskphase demos' does")
check(got["c"] == got["imitation"], "an imitation-style file (compressed, float64, pickled infos) trains it the same")
check(got["c"] != got["changed"], "a changed observation changes the run (the file is what is read)")

# HER: its demonstration buffer from the file (all trajectories, then the first 5).
for extra, want in [([], steps), (["her.demo_episodes=5"], sum(len(t["acts"]) for t in trajs[:5]))]:
    r = run("her.lua", path("py.npz"), path("her.db"), "budget=200", *extra)
    check(r.returncode == 0, f"her {extra}: {r.stderr.strip()[-300:]}")
    if r.returncode == 0:
        with sqlite3.connect(path("her.db")) as c:
            size = c.execute("SELECT value FROM metrics WHERE key = 'demo_buffer_size' ORDER BY iter LIMIT 1").fetchone()
        check(size is not None and int(size[0]) == want, f"her {extra}: demonstration buffer {size} == {want}")

# Refusals, each before a run is stored.
nogoal = {k: v for k, v in d.items() if k != "achieved_goals"}
np.savez(path("nogoal.npz"), **nogoal)
bad = dict(d)
bad["acts"] = bad["acts"].copy()
bad["acts"][2, 1] = np.nan
np.savez(path("nan.npz"), **bad)
short = dict(d)
short["indices"] = short["indices"][:-1]
np.savez(path("short.npz"), **short)
for script, file, extra, word in [
        ("reward.lua", "missing.npz", [], "cannot open"),
        ("reward.lua", "nan.npz", [], "non-finite"),
        ("reward.lua", "short.npz", [], "split points"),
        ("reward.lua", "c.npz", ["domain=pickplace"], "holds demonstrations of slide"),
        ("her.lua", "nogoal.npz", [], "achieved_goals"),
        ("her.lua", "c.npz", ["her.demo_episodes=40"], "holds 12 trajectories"),
        ("her.lua", "c.npz", ["her.demo_resets=0.5"], "simulator states"),
        ("sail.lua", "c.npz", [], "SAIL"),
        ("ppo.lua", "c.npz", [], "pretrain_steps")]:
    db = path("refused.db")
    r = run(script, path(file), db, "budget=200", *extra)
    runs = 0
    if os.path.exists(db):
        with sqlite3.connect(db) as c:
            runs = c.execute("SELECT count(*) FROM runs").fetchone()[0]
        os.remove(db)
    check(r.returncode != 0 and word in r.stderr and runs == 0,
          f"{script} demos={file} {extra}: refused with '{word}': {r.stderr.strip().splitlines()[0] if r.stderr else ''}")

finish()
