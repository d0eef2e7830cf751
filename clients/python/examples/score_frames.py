#!/usr/bin/env python3
"""Score camera frames from numpy with tevir-server (docs/python.md, "Examples").

Frames come from an .npz file (arrays left, top, close of shape T×H×W×3, uint8), or, without
one, are recorded here: one episode of the sim's scripted expert through a running tevir-sim
bridge (SimClient with rewards=False, so nothing is scored while recording). The frames are
then scored twice, under the task's instruction and under another one, and the rewards of
both printed. The default task is in a shared scene (desk-a: a drawer and a window on one
table), where only the text says which object the plan works on.

  build/bin/tevir-server serve --config reward_server/config/default.yaml &
  build/bin/tevir-sim serve --prefix sim --envs 1 &
  PYTHONPATH=build/python python3 clients/python/examples/score_frames.py
"""

import argparse

import numpy as np

import tevir


def record(task, seed, source, domain, tag, save=None):
    """One expert episode's views, as {view: T×H×W×3 uint8}."""
    sim = tevir.SimClient(source, domain=domain, tag=tag, rewards=False)
    sim.wait_for_bridge(timeout=30)
    obs = sim.reset(task, seed=seed)
    frames = {v: [obs["views"][v]] for v in tevir.VIEWS}
    while not obs["last"]:
        obs = sim.step(obs["expert_action"])
        for v in tevir.VIEWS:
            frames[v].append(obs["views"][v])
    sim.close()
    frames = {v: np.stack(f) for v, f in frames.items()}
    if save:
        np.savez_compressed(save, **frames)
    return frames


def score(client, task, text, frames, window=32):
    """The Reward of every frame, as one episode under `text`."""
    episode = client.start_episode(task, text)
    steps = len(frames[tevir.VIEWS[0]])
    views = [{v: frames[v][t] for v in tevir.VIEWS} for t in range(steps)]
    # send() does not wait, so up to `window` steps are in flight at once (the server answers
    # them in order). The server refuses with BUSY more than 64 waiting for one episode's plan.
    pending, rewards = [], []
    for t in range(steps):
        pending.append(client.send(episode, t, views[t], last=(t == steps - 1), timeout=60))
        if len(pending) == window:
            rewards.append(pending.pop(0).result())
    return rewards + [p.result() for p in pending]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--npz", help="frames to score (arrays left, top, close: T×H×W×3 uint8)")
    p.add_argument("--save", help="with no --npz: also write the recorded frames here")
    p.add_argument("--task", default="desk-a-drawer-open", choices=tevir.TASKS)
    p.add_argument("--text", help="the instruction (default: the task's own)")
    p.add_argument("--other-text", default="Close a window.")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--source", default="sim/0", help="the bridge's source to record from")
    p.add_argument("--domain", type=int, default=0)
    p.add_argument("--tag", default="")
    a = p.parse_args()

    if a.npz:
        with np.load(a.npz) as z:
            frames = {v: z[v] for v in tevir.VIEWS}
    else:
        frames = record(a.task, a.seed, a.source, a.domain, a.tag, a.save)
    steps = len(frames[tevir.VIEWS[0]])
    print(f"{steps} frames of {', '.join(tevir.VIEWS)}, {frames['left'].shape[1:]} each")

    client = tevir.RewardClient("example-score-frames", domain=a.domain, tag=a.tag)
    client.wait_for_server(timeout=60)
    text = a.text or tevir.INSTRUCTIONS[a.task]
    for instruction in (text, a.other_text):
        rewards = score(client, a.task, instruction, frames)
        total = np.array([r.total for r in rewards])
        ms = [r.m for r in rewards]
        dist = np.mean([r.dist for r in rewards])
        marks = [ms[int(f * (steps - 1))] for f in (0, .25, .5, .75, 1)]
        print(f"{instruction!r}: return {total.sum():.2f}, dist {dist:.3f} mean, final M "
              f"{ms[-1]}, M at steps 0/25/50/75/100%: {marks}")
    client.close()


if __name__ == "__main__":
    main()
