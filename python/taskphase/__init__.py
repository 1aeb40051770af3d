"""taskphase from Python: the batched C++ domains as a gymnasium-style vector environment.

    import taskphase
    with taskphase.make_vec("tank", num_envs=64, threads=2, seed=1) as env:
        obs, infos = env.reset()
        obs, rewards, terminations, truncations, infos = env.step(env.demonstrator_actions())

gymnasium is used when it is importable (spaces.Box, vector.VectorEnv); without it the module
stands alone with a small compatible Box.
"""

import numpy as np

from . import _core

__all__ = ["make_vec", "domain_names", "VecEnv", "GoalVecEnv", "Box", "Dict", "results", "load_policy", "load_demos", "save_demos"]

try:  # gymnasium is optional (it is not a Debian package)
    import gymnasium as _gym

    Box = _gym.spaces.Box
    _VectorEnvBase = _gym.vector.VectorEnv
    try:
        _SAME_STEP = _gym.vector.AutoresetMode.SAME_STEP
    except AttributeError:  # gymnasium 1.0 named the mode by a string
        _SAME_STEP = "SameStep"
except ImportError:  # pragma: no cover - depends on the machine
    _gym = None
    _VectorEnvBase = object
    _SAME_STEP = "SameStep"

    class Box:
        """The part of gymnasium.spaces.Box this module needs: bounds, shape, dtype, sample."""

        def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
            self.dtype = np.dtype(dtype)
            self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), shape or np.shape(low)).copy()
            self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.low.shape).copy()
            self.shape = self.low.shape
            self._rng = np.random.default_rng(seed)

        def seed(self, seed=None):
            self._rng = np.random.default_rng(seed)

        def sample(self):
            return self._rng.uniform(self.low, self.high).astype(self.dtype)

        def contains(self, x):
            x = np.asarray(x)
            return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

        def __repr__(self):
            return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


def domain_names():
    """The domains make_vec knows."""
    return list(_core.domain_names())


class VecEnv(_VectorEnvBase):
    """num_envs instances of one taskphase domain, stepped together in C++.

    The engine resets an instance in the step its episode ends (gymnasium's same-step autoreset):
    that step returns the first observation of the new episode, and infos["final_obs"][i] (with
    the mask infos["_final_obs"]) the last one of the episode that ended; infos["final_info"][i]
    holds that episode's return, length and the domain's episode statistics.
    """

    metadata = {"autoreset_mode": _SAME_STEP, "render_modes": []}

    def __init__(self, name, num_envs=1, threads=1, seed=1, copy=True, **domain_options):
        self._copy = bool(copy)
        if name not in _core.domain_names():
            raise ValueError(f"unknown domain '{name}'; known: {', '.join(_core.domain_names())}")
        self._env = _core.VecEnv(name, int(num_envs), int(seed), int(threads), dict(domain_options))
        self.name = name
        self.num_envs = self._env.num_envs
        self.single_observation_space = Box(
            np.array(self._env.obs_low, dtype=np.float32), np.array(self._env.obs_high, dtype=np.float32),
            dtype=np.float32)
        self.single_action_space = Box(
            np.array(self._env.act_low, dtype=np.float32), np.array(self._env.act_high, dtype=np.float32),
            dtype=np.float32)
        self.observation_space = Box(
            np.tile(self.single_observation_space.low, (self.num_envs, 1)),
            np.tile(self.single_observation_space.high, (self.num_envs, 1)), dtype=np.float32)
        self.action_space = Box(
            np.tile(self.single_action_space.low, (self.num_envs, 1)),
            np.tile(self.single_action_space.high, (self.num_envs, 1)), dtype=np.float32)
        self.spec = None
        self.render_mode = None
        self.closed = False
        self.episode_keys = list(self._env.episode_keys)
        self.max_episode_steps = self._env.max_episode_steps

    # ---- gymnasium's VectorEnv interface ----
    def reset(self, *, seed=None, options=None):
        if options:
            raise ValueError("reset() takes no options (every instance is reset)")
        if seed is not None and (int(seed) < 0 or int(seed) > 2**53):
            raise ValueError("seed must be in [0, 2^53]")
        obs = self._env.reset(None if seed is None else int(seed))
        self._env.episodes()  # episodes cut short by the reset are not reported
        return obs, {}

    def step(self, actions):
        obs, rewards, terminations, truncations, final = self._env.step(np.asarray(actions), self._copy)
        infos = {}
        ended = terminations | truncations
        if ended.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            final_info = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ended):
                # Views of the engine's buffers (copy=False) would change with the next step.
                final_obs[i] = final[i] if self._copy else final[i].copy()
            for ep in self._env.episodes():
                final_info[ep["instance"]] = ep
            infos = {"final_obs": final_obs, "_final_obs": ended.copy(),
                     "final_info": final_info, "_final_info": ended.copy()}
        return obs, rewards, terminations, truncations, infos

    def close(self, **kwargs):
        self._env.close()
        self.closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    @property
    def unwrapped(self):
        return self

    # ---- beyond gymnasium ----
    def demonstrator_actions(self):
        """The domain's scripted demonstrator's action for every instance's current state."""
        return self._env.demonstrate()

    def achieved_goal(self):
        """Goal-conditioned arm tasks: the goal each instance achieved by the last step."""
        return self._env.achieved_goal()

    @property
    def demo_random_prob(self):
        """The share of the demonstrator's steps replaced by a random action in temporal phasing."""
        return self._env.demo_random_prob

    def __repr__(self):
        return f"taskphase.VecEnv({self.name!r}, num_envs={self.num_envs})"


if _gym is not None:
    Dict = _gym.spaces.Dict
else:

    class Dict:
        """The part of gymnasium.spaces.Dict this module needs: named subspaces."""

        def __init__(self, spaces):
            self.spaces = dict(spaces)

        def __getitem__(self, key):
            return self.spaces[key]

        def keys(self):
            return self.spaces.keys()

        def __repr__(self):
            return "Dict(" + ", ".join(f"{k}: {v}" for k, v in self.spaces.items()) + ")"


class GoalVecEnv(VecEnv):
    """A goal-conditioned arm task (pickplace, slide, reach) in the Fetch convention that
    Stable-Baselines3's HER replay buffer relies on: observations are dicts of `observation` (the
    state without the goal), `achieved_goal` and `desired_goal`, and compute_reward gives the
    task's reward of any (achieved, desired) pairs."""

    def __init__(self, name, num_envs=1, threads=1, seed=1, copy=True, **domain_options):
        super().__init__(name, num_envs=num_envs, threads=threads, seed=seed, copy=copy, **domain_options)
        g = self._env.goal_dim
        if g == 0:
            self.close()
            raise ValueError(f"domain '{name}' is not goal-conditioned (goal tasks: pickplace, slide, reach)")
        self.goal_dim = g
        low, high = self.single_observation_space.low, self.single_observation_space.high
        inf = np.full(g, np.inf, dtype=np.float32)
        self.single_observation_space = Dict({
            "observation": Box(low[:-g], high[:-g], dtype=np.float32),
            "achieved_goal": Box(-inf, inf, dtype=np.float32),
            "desired_goal": Box(low[-g:], high[-g:], dtype=np.float32),
        })
        self.observation_space = Dict({
            k: Box(np.tile(v.low, (self.num_envs, 1)), np.tile(v.high, (self.num_envs, 1)), dtype=np.float32)
            for k, v in self.single_observation_space.spaces.items()})

    def _split(self, obs, achieved):
        g = self.goal_dim
        return {"observation": obs[..., :-g], "achieved_goal": achieved, "desired_goal": obs[..., -g:]}

    def reset(self, *, seed=None, options=None):
        obs, infos = super().reset(seed=seed, options=options)
        return self._split(obs, self._env.current_achieved_goal()), infos

    def step(self, actions):
        # The goals achieved by this step, read before the autoreset (for the ended instances'
        # final observations), then the current states' (the new episodes' for those).
        obs, rewards, terminations, truncations, infos = super().step(actions)
        if infos:
            step_goal = self._env.achieved_goal()
            final = infos["final_obs"]
            for i in np.flatnonzero(infos["_final_obs"]):
                final[i] = self._split(final[i], step_goal[i])
        return self._split(obs, self._env.current_achieved_goal()), rewards, terminations, truncations, infos

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """The task's reward of each (achieved, desired) pair; any leading shape, rows of goal_dim."""
        a = np.asarray(achieved_goal, dtype=np.float32)
        r = self._env.compute_reward(a, np.asarray(desired_goal, dtype=np.float32))
        return r.reshape(a.shape[:-1])


def make_vec(name, num_envs=1, threads=1, seed=1, dict_obs=False, copy=True, **domain_options):
    """num_envs instances of domain `name` (tank, pickplace, slide, reach, pendulum) on `threads`
    threads; instance i's episode k is seeded from (seed, i, k) whatever the thread count.
    domain_options are the domain's own (docs/tank.md, docs/arm.md), e.g. episode_steps=2048.
    dict_obs=True gives a goal-conditioned arm task as a GoalVecEnv (observation, achieved_goal,
    desired_goal, and compute_reward). copy=False returns step()'s arrays as views of the engine's
    buffers, without a copy: valid until the next step or reset overwrites them."""
    cls = GoalVecEnv if dict_obs else VecEnv
    return cls(name, num_envs=num_envs, threads=threads, seed=seed, copy=copy, **domain_options)


def results(db):
    """runs, metrics and episodes of a results database as pandas DataFrames (read-only)."""
    from .results import results as _results

    return _results(db)


def load_policy(path):
    """An agent written by `taskphase export DB RUN[@ITER] -o agent.npz`, its forward pass in numpy."""
    from .policy import load_policy as _load

    return _load(path)


def load_demos(path):
    """Trajectories written by `taskphase demos DOMAIN -n EPISODES -o demos.npz` (imitation's layout)."""
    from .demos import load_demos as _load

    return _load(path)


def save_demos(path, trajectories, domain=None):
    """Trajectories (dicts of obs, acts[, rews, terminal, achieved_goals]) written for demos=PATH."""
    from .demos import save_demos as _save

    return _save(path, trajectories, domain)
