#!/usr/bin/env python3
"""SAC in PyTorch on tevir.Env, rewarded only by TeViR (docs/python.md, "Examples").

The agent sees the sim's low-dimensional state; its reward is the served TeViR reward, which
comes from the camera views alone. No environment reward is used. Every --eval-every env
steps the deterministic policy (the actor's mean) runs --eval-episodes episodes on held-out
seeds, and a line reports its TeViR return, the sim's hand-written (shaped) return, which the
agent never sees, and its success rate. --out writes those lines as JSON.

  build/bin/tevir-server serve --config reward_server/config/default.yaml &
  build/bin/tevir-sim serve --prefix sim --envs 1 &
  PYTHONPATH=build/python python3 clients/python/examples/train_sac.py --steps 20000
"""

import argparse
import json
import time

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

import tevir


def mlp(inputs, outputs, hidden):
    return nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                         nn.ReLU(), nn.Linear(hidden, outputs))


class Actor(nn.Module):
    """A tanh-squashed Gaussian policy."""

    def __init__(self, obs_dim, act_dim, hidden):
        super().__init__()
        self.net = mlp(obs_dim, 2 * act_dim, hidden)

    def forward(self, obs, deterministic=False):
        mean, log_std = self.net(obs).chunk(2, dim=-1)
        if deterministic:
            return torch.tanh(mean), None
        std = log_std.clamp(-5, 2).exp()
        u = mean + std * torch.randn_like(mean)
        a = torch.tanh(u)
        log_prob = (torch.distributions.Normal(mean, std).log_prob(u)
                    - torch.log(1 - a.pow(2) + 1e-6)).sum(-1)
        return a, log_prob


class Sac:
    def __init__(self, obs_dim, act_dim, hidden=128, lr=3e-4, gamma=0.99, tau=0.005):
        self.actor = Actor(obs_dim, act_dim, hidden)
        self.q = nn.ModuleList([mlp(obs_dim + act_dim, 1, hidden) for _ in range(2)])
        self.q_target = nn.ModuleList([mlp(obs_dim + act_dim, 1, hidden) for _ in range(2)])
        self.q_target.load_state_dict(self.q.state_dict())
        self.log_alpha = torch.tensor(np.log(0.1), requires_grad=True)
        self.target_entropy = -float(act_dim)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr)
        self.q_opt = torch.optim.Adam(self.q.parameters(), lr)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr)
        self.gamma, self.tau = gamma, tau

    def act(self, obs, deterministic=False):
        with torch.no_grad():
            a, _ = self.actor(torch.as_tensor(obs, dtype=torch.float32)[None], deterministic)
        return a[0].numpy()

    def update(self, o, a, r, o2):
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            a2, logp2 = self.actor(o2)
            q2 = torch.min(*[q(torch.cat([o2, a2], -1)) for q in self.q_target]).squeeze(-1)
            # Meta-World's episodes end by time only: always bootstrap.
            target = r + self.gamma * (q2 - alpha * logp2)
        q_loss = sum(F.mse_loss(q(torch.cat([o, a], -1)).squeeze(-1), target) for q in self.q)
        self.q_opt.zero_grad()
        q_loss.backward()
        self.q_opt.step()
        a_new, logp = self.actor(o)
        q_new = torch.min(*[q(torch.cat([o, a_new], -1)) for q in self.q]).squeeze(-1)
        actor_loss = (alpha * logp - q_new).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        alpha_loss = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
        self.alpha_opt.zero_grad()
        alpha_loss.backward()
        self.alpha_opt.step()
        with torch.no_grad():
            for p, pt in zip(self.q.parameters(), self.q_target.parameters()):
                pt.mul_(1 - self.tau).add_(self.tau * p)
        return float(q_loss)


def evaluate(env, agent, episodes, first_seed):
    """Mean TeViR return, mean shaped return and success rate of the deterministic policy."""
    tevir_ret, shaped_ret, success = [], [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=first_seed + k)
        ret, shaped, ever, truncated = 0.0, 0.0, False, False
        while not truncated:
            obs, r, _, truncated, info = env.step(agent.act(obs, deterministic=True))
            ret += r
            shaped += info["shaped"] or 0.0
            ever |= info["is_success"]
        tevir_ret.append(ret)
        shaped_ret.append(shaped)
        success.append(float(ever))
    return float(np.mean(tevir_ret)), float(np.mean(shaped_ret)), float(np.mean(success))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", default="drawer-open", choices=tevir.TASKS)
    p.add_argument("--steps", type=int, default=20000, help="training env steps")
    p.add_argument("--random-steps", type=int, default=2000)
    p.add_argument("--utd", type=float, default=0.5, help="updates per env step")
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--hidden", type=int, default=128)
    p.add_argument("--eval-every", type=int, default=5000)
    p.add_argument("--eval-episodes", type=int, default=3)
    p.add_argument("--progress-feature", action="store_true", help="append M_t/8 to the state")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--source", default="sim/0")
    p.add_argument("--domain", type=int, default=0)
    p.add_argument("--tag", default="")
    p.add_argument("--out", help="write the evaluations here as JSON lines")
    a = p.parse_args()

    torch.set_num_threads(1)  # the server and the bridge need the other cores
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    env = tevir.Env(a.task, source=a.source, domain=a.domain, tag=a.tag,
                    progress_feature=a.progress_feature)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    agent = Sac(obs_dim, act_dim, a.hidden)
    buf_o = np.zeros((a.steps, obs_dim), np.float32)
    buf_a = np.zeros((a.steps, act_dim), np.float32)
    buf_r = np.zeros(a.steps, np.float32)
    buf_o2 = np.zeros((a.steps, obs_dim), np.float32)
    out = open(a.out, "w") if a.out else None
    start, updates, debt, episode = time.time(), 0, 0.0, 0

    def report(step):
        t_ret, s_ret, succ = evaluate(env, agent, a.eval_episodes, 5000)
        row = {"env_steps": step, "tevir_return": t_ret, "shaped_return": s_ret,
               "success_rate": succ, "updates": updates, "wall_s": time.time() - start}
        print(f"step {step:6d}  eval: TeViR return {t_ret:7.2f}  shaped return {s_ret:7.2f}  "
              f"success {succ:.2f}  ({row['wall_s']:.0f} s)", flush=True)
        if out:
            out.write(json.dumps(row) + "\n")
            out.flush()
        return row

    first = report(0)
    obs, _ = env.reset(seed=int(rng.integers(1 << 31)))
    for t in range(a.steps):
        act = (rng.uniform(-1, 1, act_dim) if t < a.random_steps else agent.act(obs))
        obs2, r, _, truncated, _ = env.step(act)
        buf_o[t], buf_a[t], buf_r[t], buf_o2[t] = obs, act, r, obs2
        obs = obs2
        if truncated:
            episode += 1
            obs, _ = env.reset(seed=int(rng.integers(1 << 31)))
        if t >= a.random_steps:
            debt += a.utd
            while debt >= 1:
                i = rng.integers(0, t + 1, a.batch)
                agent.update(*(torch.as_tensor(x[i]) for x in (buf_o, buf_a, buf_r, buf_o2)))
                updates += 1
                debt -= 1
        if (t + 1) % 1000 == 0:
            rate = (t + 1) / (time.time() - start)
            eta = (a.steps - t - 1) / rate
            print(f"step {t + 1:6d}/{a.steps}  {rate:5.1f} steps/s  ETA {eta:4.0f} s  "
                  f"episodes {episode}  updates {updates}", flush=True)
        if (t + 1) % a.eval_every == 0 or t + 1 == a.steps:
            last = report(t + 1)
            # The evaluation used the env: training goes on with a fresh episode.
            obs, _ = env.reset(seed=int(rng.integers(1 << 31)))
    print(f"TeViR return of the deterministic policy: {first['tevir_return']:.2f} at step 0, "
          f"{last['tevir_return']:.2f} after {a.steps} steps; success {last['success_rate']:.2f}")
    env.close()


if __name__ == "__main__":
    main()
