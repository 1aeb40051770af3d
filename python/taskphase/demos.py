"""Demonstrations in imitation's trajectory layout (written by `taskphase demos`)."""

import numpy as np


def load_demos(path):
    """The trajectories of `path` as a list of dicts: obs (T + 1, obs_dim), acts (T, act_dim),
    rews (T,), terminal (bool); the layout of imitation's .npz (obs splits one row later per
    trajectory than acts)."""
    with np.load(path) as z:
        idx = z["indices"]
        acts = np.split(z["acts"], idx)
        rews = np.split(z["rews"], idx)
        obs = np.split(z["obs"], idx + np.arange(1, len(idx) + 1))
        terminal = z["terminal"]
    if not (len(acts) == len(obs) == len(terminal)):
        raise ValueError(f"{path}: obs, acts and terminal disagree on the number of trajectories")
    out = []
    for o, a, r, t in zip(obs, acts, rews, terminal):
        if len(o) != len(a) + 1:
            raise ValueError(f"{path}: a trajectory's obs must have one row more than its acts")
        out.append({"obs": o, "acts": a, "rews": r, "terminal": bool(t)})
    return out
