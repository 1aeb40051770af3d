"""PPO in one file, CleanRL's ppo_continuous_action.py style, in PyTorch on taskphase.make_vec.

The defaults are the pendulum settings of scripts/reference.lua (rl-baselines3-zoo's: 4 envs x
1024 steps, gamma 0.9, lambda 0.95, 10 epochs of minibatches of 64, lr 1e-3, clip 0.2, no entropy
bonus, separate (64, 64) tanh actor and critic, gradient norm 0.5, no normalisation), so that
`taskphase run scripts/reference.lua algo=ppo` is the same algorithm in C++ (bench/python_peer.sh
runs both). Prints one JSON line: env-steps/s and the deterministic policy's mean return over
fresh episodes.

  PYTHONPATH=build/python /usr/bin/python3 examples/cleanrl_ppo.py --domain pendulum --seed 1
"""

import argparse
import json
import time

import numpy as np
import torch
import torch.nn as nn

import taskphase


def parse():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--domain", default="pendulum")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--num-steps", type=int, default=1024, help="steps per env per update")
    p.add_argument("--total-timesteps", type=int, default=100_000)
    p.add_argument("--learning-rate", type=float, default=1e-3)
    p.add_argument("--gamma", type=float, default=0.9)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--update-epochs", type=int, default=10)
    p.add_argument("--minibatch-size", type=int, default=64)
    p.add_argument("--clip-coef", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--hidden", type=int, nargs="+", default=[64, 64])
    p.add_argument("--threads", type=int, default=1, help="engine threads (torch uses one)")
    p.add_argument("--eval-episodes", type=int, default=100)
    return p.parse_args()


def mlp(sizes, out_gain):
    layers = []
    for i in range(len(sizes) - 1):
        lin = nn.Linear(sizes[i], sizes[i + 1])
        last = i == len(sizes) - 2
        nn.init.orthogonal_(lin.weight, out_gain if last else np.sqrt(2))
        nn.init.constant_(lin.bias, 0.0)
        layers += [lin] if last else [lin, nn.Tanh()]
    return nn.Sequential(*layers)


class Agent(nn.Module):
    def __init__(self, obs_dim, act_dim, hidden):
        super().__init__()
        self.critic = mlp([obs_dim, *hidden, 1], 1.0)
        self.actor_mean = mlp([obs_dim, *hidden, act_dim], 0.01)
        self.actor_logstd = nn.Parameter(torch.zeros(1, act_dim))

    def value(self, x):
        return self.critic(x)

    def action_and_value(self, x, action=None):
        mean = self.actor_mean(x)
        dist = torch.distributions.Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.critic(x)


def evaluate(agent, domain, episodes, seed, threads):
    """The mean action's return over `episodes` fresh episodes (seeds apart from training's)."""
    with taskphase.make_vec(domain, num_envs=episodes, threads=threads, seed=seed + 10_000) as env:
        obs, _ = env.reset()
        lo, hi = env.single_action_space.low, env.single_action_space.high
        ret = np.zeros(episodes)
        done = np.zeros(episodes, dtype=bool)
        while not done.all():
            with torch.no_grad():
                a = agent.actor_mean(torch.as_tensor(obs)).numpy()
            obs, r, term, trunc, _ = env.step(np.clip(a, lo, hi).astype(np.float32))
            ret += np.where(done, 0.0, r)
            done |= term | trunc
    return float(ret.mean())


def main():
    args = parse()
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    env = taskphase.make_vec(args.domain, num_envs=args.num_envs, threads=args.threads, seed=args.seed)
    obs_dim = env.single_observation_space.shape[0]
    act_dim = env.single_action_space.shape[0]
    lo, hi = env.single_action_space.low, env.single_action_space.high
    agent = Agent(obs_dim, act_dim, args.hidden)
    opt = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)
    N, T = args.num_envs, args.num_steps
    obs_buf = torch.zeros((T, N, obs_dim))
    act_buf = torch.zeros((T, N, act_dim))
    logp_buf, rew_buf, done_buf, val_buf = (torch.zeros((T, N)) for _ in range(4))
    # With same-step autoreset the value after a time-limit end bootstraps from the final
    # observation, as the C++ learner does (terminations are not bootstrapped).
    final_val = torch.zeros((T, N))
    obs, _ = env.reset(seed=args.seed)
    obs = torch.as_tensor(obs)
    steps, updates, t0 = 0, 0, time.perf_counter()
    while steps < args.total_timesteps:
        for t in range(T):
            obs_buf[t] = obs
            with torch.no_grad():
                a, logp, _, v = agent.action_and_value(obs)
            act_buf[t], logp_buf[t], val_buf[t] = a, logp, v.flatten()
            nxt, r, term, trunc, infos = env.step(np.clip(a.numpy(), lo, hi).astype(np.float32))
            rew_buf[t] = torch.as_tensor(r)
            done_buf[t] = torch.as_tensor(term | trunc, dtype=torch.float32)
            final_val[t] = 0.0
            if infos and trunc.any():
                idx = np.flatnonzero(trunc & ~term)
                if len(idx):
                    fo = torch.as_tensor(np.stack([infos["final_obs"][i] for i in idx]))
                    with torch.no_grad():
                        final_val[t, idx] = agent.value(fo).flatten()
            obs = torch.as_tensor(nxt)
        steps += T * N
        with torch.no_grad():
            next_val = agent.value(obs).flatten()
            adv = torch.zeros((T, N))
            last = torch.zeros(N)
            for t in reversed(range(T)):
                nv = next_val if t == T - 1 else val_buf[t + 1]
                nonterm = 1.0 - done_buf[t]
                delta = rew_buf[t] + args.gamma * (nv * nonterm + final_val[t]) - val_buf[t]
                last = delta + args.gamma * args.gae_lambda * nonterm * last
                adv[t] = last
            ret = adv + val_buf
        b_obs, b_act = obs_buf.reshape(-1, obs_dim), act_buf.reshape(-1, act_dim)
        b_logp, b_adv, b_ret = logp_buf.reshape(-1), adv.reshape(-1), ret.reshape(-1)
        B = T * N
        for _ in range(args.update_epochs):
            perm = torch.randperm(B)
            for s in range(0, B, args.minibatch_size):
                mb = perm[s:s + args.minibatch_size]
                _, newlogp, ent, newv = agent.action_and_value(b_obs[mb], b_act[mb])
                ratio = (newlogp - b_logp[mb]).exp()
                a_mb = b_adv[mb]
                a_mb = (a_mb - a_mb.mean()) / (a_mb.std() + 1e-8)
                pg = torch.max(-a_mb * ratio, -a_mb * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)).mean()
                v_loss = 0.5 * ((newv.flatten() - b_ret[mb]) ** 2).mean()
                loss = pg - args.ent_coef * ent.mean() + args.vf_coef * v_loss
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                opt.step()
        updates += 1
    wall = time.perf_counter() - t0
    env.close()
    result = {"domain": args.domain, "seed": args.seed, "env_steps": steps, "updates": updates,
              "wall_s": round(wall, 2), "env_steps_per_s": round(steps / wall, 1),
              "eval_return": evaluate(agent, args.domain, args.eval_episodes, args.seed, args.threads)}
    print(json.dumps(result))


if __name__ == "__main__":
    main()
