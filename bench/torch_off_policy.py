#!/usr/bin/env python3
"""The PyTorch peer of `taskphase bench offpolicy`: the same DDPG/TD3 updates, timed the same way.

usage: bench/torch_off_policy.py [--threads N] [--reps N] [--seconds T] [--quick]

Workloads (networks, batches and losses as learners/off_policy_bench.cpp):
  torch_td3_update_256x256x256_b256            TD3: twin critics, target smoothing 0.2 (clip 0.5),
                                               actor and targets every 2nd update, gamma 0.98
  torch_ddpg_her_update_256x256x256_b1024_d128 DDPG as the HER reference with demonstrations:
                                               targets clipped to [0, 50], action penalty 1.0,
                                               q_coef 0.001, cloning loss 0.0078 on the last 128
                                               rows kept by the Q-filter, Polyak 0.95 every update
Both: ReLU MLPs, observation 28, action 4 (tanh), Adam lr 1e-3 (eps 1e-8), float32, the critic
stepped before the actor (SB3/CleanRL order). Prints one `name key=value ...` line per workload.
"""
import argparse
import copy
import time

import torch
import torch.nn as nn

OBS, ACT, HIDDEN = 28, 4, (256, 256, 256)


def mlp(inp, out):
    layers, last = [], inp
    for h in HIDDEN:
        layers += [nn.Linear(last, h), nn.ReLU()]
        last = h
    layers.append(nn.Linear(last, out))
    return nn.Sequential(*layers)


class Learner:
    def __init__(self, twin, batch, demo, her):
        self.actor = mlp(OBS, ACT)
        self.critics = [mlp(OBS + ACT, 1) for _ in range(2 if twin else 1)]
        self.actor_t = copy.deepcopy(self.actor)
        self.critics_t = [copy.deepcopy(c) for c in self.critics]
        for net in [self.actor_t] + self.critics_t:
            for p in net.parameters():
                p.requires_grad_(False)
        self.a_opt = torch.optim.Adam(self.actor.parameters(), lr=1e-3, eps=1e-8)
        self.c_opts = [torch.optim.Adam(c.parameters(), lr=1e-3, eps=1e-8) for c in self.critics]
        self.twin, self.batch, self.demo, self.her = twin, batch, demo, her
        self.delay = 2 if twin else 1
        self.polyak = 0.95 if her else 0.995
        self.updates = 0
        g = torch.Generator().manual_seed(12345)
        self.obs = torch.rand(batch, OBS, generator=g) * 2 - 1
        self.next_obs = torch.rand(batch, OBS, generator=g) * 2 - 1
        self.act = torch.rand(batch, ACT, generator=g) * 2 - 1
        self.rew = torch.where(torch.rand(batch, 1, generator=g) < 0.1, 1.0, 0.0)
        self.term = torch.zeros(batch, 1)

    def update(self):
        gamma = 0.98
        with torch.no_grad():
            a2 = torch.tanh(self.actor_t(self.next_obs))
            if self.twin:
                a2 = (a2 + (0.2 * torch.randn_like(a2)).clamp(-0.5, 0.5)).clamp(-1, 1)
            x2 = torch.cat([self.next_obs, a2], 1)
            q2 = self.critics_t[0](x2)
            for c in self.critics_t[1:]:
                q2 = torch.min(q2, c(x2))
            y = self.rew + gamma * (1 - self.term) * q2
            if self.her:
                y = y.clamp(0.0, 50.0)
        x = torch.cat([self.obs, self.act], 1)
        for c, opt in zip(self.critics, self.c_opts):
            loss = ((c(x) - y) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        self.updates += 1
        if self.updates % self.delay:
            return
        pi = torch.tanh(self.actor(self.obs))
        q_pi = self.critics[0](torch.cat([self.obs, pi], 1))
        if self.her:
            loss = 0.001 * (-q_pi.mean() + 1.0 * (pi ** 2).mean())
            d = self.batch - self.demo
            with torch.no_grad():
                q_demo = self.critics[0](x[d:])
            mask = (q_demo > q_pi[d:]).float()
            loss = loss + 0.0078 * ((mask * (pi[d:] - self.act[d:])) ** 2).sum()
        else:
            loss = -q_pi.mean()
        self.a_opt.zero_grad()
        loss.backward()
        self.a_opt.step()
        with torch.no_grad():
            for net, tgt in [(self.actor, self.actor_t)] + list(zip(self.critics, self.critics_t)):
                for p, pt in zip(net.parameters(), tgt.parameters()):
                    pt.mul_(self.polyak).add_(p, alpha=1 - self.polyak)


def other_load(t0, busy0, cpu0):
    def busy():
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:9]]
        import os
        return (sum(v) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")
    if t0 is None:
        return time.perf_counter(), busy(), time.process_time()
    dt = time.perf_counter() - t0
    other = (busy() - busy0) - (time.process_time() - cpu0)
    return max(0.0, other / dt) if dt > 0 else 0.0


def run(name, learner, reps, seconds):
    for _ in range(3):
        learner.update()
    t0, b0, c0 = other_load(None, None, None)
    rates = []
    for _ in range(reps):
        start, n = time.perf_counter(), 0
        while True:
            learner.update()
            n += 1
            if time.perf_counter() - start >= seconds:
                break
        rates.append(n / (time.perf_counter() - start))
    load = other_load(t0, b0, c0)
    rates.sort()
    ups = rates[len(rates) // 2] if len(rates) % 2 else 0.5 * (rates[len(rates) // 2 - 1] + rates[len(rates) // 2])
    print(f"torch_{name} updates_per_s={ups:.2f} samples_per_s={ups * learner.batch:.0f} "
          f"ms_per_update={1e3 / ups:.3f} threads={torch.get_num_threads()} other_load_cores={load:.2f}",
          flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    if a.quick:
        a.reps, a.seconds = 1, 0.3
    torch.set_num_threads(a.threads)
    torch.manual_seed(12345)
    print(f"# torch={torch.__version__} threads={torch.get_num_threads()}")
    run("td3_update_256x256x256_b256", Learner(True, 256, 0, False), a.reps, a.seconds)
    run("ddpg_her_update_256x256x256_b1024_d128", Learner(False, 1024, 128, True), a.reps, a.seconds)


if __name__ == "__main__":
    main()
