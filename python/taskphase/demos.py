"""Demonstrations in imitation's trajectory layout (written by `taskphase demos`, read by demos=PATH)."""

import numpy as np


def load_demos(path):
    """The trajectories of `path` as a list of dicts: obs (T + 1, obs_dim), acts (T, act_dim),
    rews (T,), terminal (bool), and achieved_goals (T + 1, goal_dim) where the file has them (the
    goal-conditioned arm tasks); the layout of imitation's .npz (obs splits one row later per
    trajectory than acts)."""
    with np.load(path) as z:
        idx = z["indices"]
        acts = np.split(z["acts"], idx)
        rews = np.split(z["rews"], idx) if "rews" in z else [np.zeros(len(a), np.float32) for a in acts]
        obs_idx = idx + np.arange(1, len(idx) + 1)
        obs = np.split(z["obs"], obs_idx)
        goals = np.split(z["achieved_goals"], obs_idx) if "achieved_goals" in z else None
        terminal = z["terminal"]
    if not (len(acts) == len(obs) == len(terminal)):
        raise ValueError(f"{path}: obs, acts and terminal disagree on the number of trajectories")
    out = []
    for j, (o, a, r, t) in enumerate(zip(obs, acts, rews, terminal)):
        if len(o) != len(a) + 1:
            raise ValueError(f"{path}: a trajectory's obs must have one row more than its acts")
        traj = {"obs": o, "acts": a, "rews": r, "terminal": bool(t)}
        if goals is not None:
            traj["achieved_goals"] = goals[j]
        out.append(traj)
    return out


def save_demos(path, trajectories, domain=None):
    """Writes `trajectories` (dicts as load_demos returns them; rews and achieved_goals optional)
    to `path` in the layout `taskphase demos` writes and demos=PATH reads: float32 obs, acts,
    rews, achieved_goals, bool terminal, int64 indices and the domain's name. Raises ValueError for
    trajectories that do not fit that layout."""
    if not trajectories:
        raise ValueError("save_demos: no trajectories")
    obs, acts, rews, goals, terminal = [], [], [], [], []
    has_goals = "achieved_goals" in trajectories[0]
    for j, t in enumerate(trajectories):
        o = np.asarray(t["obs"], np.float32)
        a = np.asarray(t["acts"], np.float32)
        if a.ndim != 2 or len(a) < 1 or o.ndim != 2 or len(o) != len(a) + 1:
            raise ValueError(f"save_demos: trajectory {j}: acts must be (T >= 1, act_dim) and obs (T + 1, obs_dim)")
        r = np.asarray(t.get("rews", np.zeros(len(a))), np.float32)
        if r.shape != (len(a),):
            raise ValueError(f"save_demos: trajectory {j}: rews must be ({len(a)},)")
        if ("achieved_goals" in t) != has_goals:
            raise ValueError(f"save_demos: trajectory {j}: achieved_goals in some trajectories only")
        if has_goals:
            g = np.asarray(t["achieved_goals"], np.float32)
            if g.ndim != 2 or len(g) != len(o):
                raise ValueError(f"save_demos: trajectory {j}: achieved_goals must have one row per obs row")
            goals.append(g)
        obs.append(o), acts.append(a), rews.append(r), terminal.append(bool(t.get("terminal", False)))
    arrays = {
        "obs": np.concatenate(obs),
        "acts": np.concatenate(acts),
        "rews": np.concatenate(rews),
        "terminal": np.array(terminal, dtype=bool),
        "indices": np.cumsum([len(a) for a in acts[:-1]], dtype=np.int64),
    }
    if has_goals:
        arrays["achieved_goals"] = np.concatenate(goals)
    if domain is not None:
        arrays["domain"] = np.array(domain.encode())
    for k in ("obs", "acts", "rews"):
        if not np.all(np.isfinite(arrays[k])):
            raise ValueError(f"save_demos: {k} holds a non-finite value")
    np.savez(path, **arrays)
