"""A PPO agent exported by `taskphase export DB RUN[@ITER] -o agent.npz`, run in numpy."""

import numpy as np


class Policy:
    """The exported actor: normalise the observation as the C++ agent does, then its MLP.

    act(obs) gives the mean actions (the C++ agent's deterministic actions); sample(obs, rng)
    adds exp(log_std) Gaussian noise."""

    def __init__(self, path):
        with np.load(path) as z:
            a = {k: z[k] for k in z.files}
        text = lambda k: a[k].item().decode()
        if text("format") != "taskphase-agent-1":
            raise ValueError(f"{path}: not a taskphase agent (format {text('format')!r})")
        self.domain, self.source = text("domain"), text("source")
        self.activation, self.topology = text("activation"), text("topology")
        self.obs_dim, self.act_dim = int(a["obs_dim"]), int(a["act_dim"])
        self.normalize_obs = bool(a["normalize_obs"])
        self.obs_clip = np.float32(a["obs_clip"])
        self.obs_offset, self.obs_scale = a["obs_offset"], a["obs_scale"]
        self.log_std = a["log_std"]
        names = text("layers").split()
        layers = lambda prefix: [(a[n + ".W"], a[n + ".b"]) for n in names if n.startswith(prefix + ".")]
        if self.topology == "shared":
            self._trunk, self._head = layers("trunk"), layers("mean_head")
        else:
            self._trunk, self._head = [], layers("actor")
        if not self._head:
            raise ValueError(f"{path}: no actor layers")
        if self.activation not in ("tanh", "relu"):
            raise ValueError(f"{path}: unknown activation {self.activation!r}")

    def _act_fn(self, x):
        return np.tanh(x) if self.activation == "tanh" else np.maximum(x, 0)

    def act(self, obs):
        """Mean actions, float32 (n, act_dim), for raw observations (n, obs_dim)."""
        x = np.asarray(obs, dtype=np.float32)
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise ValueError(f"act() takes (n, {self.obs_dim}) observations, got shape {x.shape}")
        if self.normalize_obs:
            x = np.clip((x - self.obs_offset) * self.obs_scale, -self.obs_clip, self.obs_clip)
        h = x.astype(np.float64)
        for w, b in self._trunk:  # the shared trunk activates every layer
            h = self._act_fn(h @ w.T.astype(np.float64) + b)
        for k, (w, b) in enumerate(self._head):  # the head's last layer is linear
            h = h @ w.T.astype(np.float64) + b
            if k + 1 < len(self._head):
                h = self._act_fn(h)
        return h.astype(np.float32)

    def sample(self, obs, rng):
        mean = self.act(obs)
        return (mean + np.exp(self.log_std) * rng.standard_normal(mean.shape)).astype(np.float32)

    def __repr__(self):
        return f"taskphase.Policy({self.domain}, {self.topology}, from {self.source})"


def load_policy(path):
    return Policy(path)
