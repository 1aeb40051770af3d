"""Stable-Baselines3's VecEnv interface over taskphase.make_vec, importable without SB3.

    from taskphase.sb3 import VecEnvAdapter
    venv = VecEnvAdapter(taskphase.make_vec("pendulum", num_envs=8))
    # PPO("MlpPolicy", venv) with stable_baselines3 installed

SB3 resets finished environments in the step and puts the last observation of the episode in
infos[i]["terminal_observation"], with infos[i]["TimeLimit.truncated"] for a time-limit end:
exactly what the engine's same-step autoreset gives.
"""

import numpy as np

try:  # pragma: no cover - depends on the machine
    from stable_baselines3.common.vec_env import VecEnv as _Base
except ImportError:
    _Base = object


class VecEnvAdapter(_Base):
    def __init__(self, env):
        self.env = env
        self.num_envs = env.num_envs
        self.observation_space = env.single_observation_space
        self.action_space = env.single_action_space
        self.render_mode = None
        self._actions = None
        self._seed = None
        self.reset_infos = [{} for _ in range(self.num_envs)]

    def reset(self):
        obs, _ = self.env.reset(seed=self._seed)
        self._seed = None
        return obs

    def seed(self, seed=None):
        self._seed = seed
        return [seed for _ in range(self.num_envs)]

    def step_async(self, actions):
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, rewards, terminations, truncations, infos = self.env.step(self._actions)
        dones = terminations | truncations
        out = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            out[i]["terminal_observation"] = infos["final_obs"][i]
            out[i]["TimeLimit.truncated"] = bool(truncations[i] and not terminations[i])
            ep = infos["final_info"][i]
            if ep is not None:
                out[i]["episode"] = {"r": ep["return"], "l": ep["length"]}
        return obs, rewards, dones, out

    def step(self, actions):
        self.step_async(actions)
        return self.step_wait()

    def close(self):
        self.env.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.env, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        raise AttributeError("the instances of a taskphase environment share their attributes")

    def env_method(self, method_name, *args, indices=None, **kwargs):
        raise AttributeError("a taskphase environment has no per-instance methods")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices
