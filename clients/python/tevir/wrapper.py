"""`tevir.RewardWrapper`: TeViR's reward for any env that can render its views."""

import itertools
import os

from . import _tevir

try:
    # A gymnasium.Env, not a gymnasium.Wrapper: Wrapper insists that the wrapped env be a
    # gymnasium.Env, and this wraps any env with Gymnasium's reset and step.
    import gymnasium as _gym
    _Base = _gym.Env
except ImportError:  # Debian 12 has no Gymnasium package
    _gym = None
    _Base = object

_COUNTER = itertools.count()


class RewardWrapper(_Base):
    """Replaces the reward of `env` with the one tevir-server gives its views.

    env: an env with Gymnasium's reset/step (reset(seed=, options=) -> (obs, info),
    step(a) -> (obs, reward, terminated, truncated, info)). views_fn(env) -> {name: H×W×3 uint8
    array or PNG/JPEG bytes}, in the server's view order, called after every reset and step.
    text: the instruction the plan is made from. task: the server's per-task defaults (θ,
    weights; an unknown name takes the defaults). source: this env's name among the server's
    peers (unique per env; one is made up by default). client: a RewardClient to share, else
    one is made from domain, tag, interface, keystore, enclave and topic_prefix.

    The env's own reward moves to info["env_reward"]; info also holds the components (total,
    dist, prog, expl, m, h_star). info["is_success"] from the env, when present, is sent as the
    sparse reward (TeViR+). Errors from the server raise tevir.StatusError, no answer in
    `timeout` raises TimeoutError. With Gymnasium installed the wrapper is a gymnasium.Env,
    with the env's spaces, metadata and render_mode.
    """

    def __init__(self, env, views_fn, text, *, task="custom", source=None, client=None,
                 domain=0, tag="", interface="lo", keystore="", enclave="",
                 topic_prefix="tevir/", timeout=30.0, wait=60.0):
        if not text:
            raise ValueError("RewardWrapper needs the task's instruction (text)")
        self.env = env
        # These are class attributes of gymnasium.Env, so they would hide the env's.
        for name in ("observation_space", "action_space", "metadata", "render_mode", "spec"):
            if hasattr(env, name):
                setattr(self, name, getattr(env, name))
        self.views_fn, self.text, self.task, self.timeout = views_fn, text, task, float(timeout)
        if client is None:
            source = source or f"py-wrap/{os.getpid()}/{next(_COUNTER)}"
            client = _tevir.RewardClient(source, domain=domain, tag=tag, interface=interface,
                                         keystore=keystore, enclave=enclave,
                                         topic_prefix=topic_prefix)
            client.wait_for_server(timeout=wait)
        self.client = client
        self._episode = None
        self._step = 0
        self._done = False

    def __getattr__(self, name):  # what the wrapper lacks is the env's, as with gymnasium.Wrapper
        if name.startswith("_") or name == "env":
            raise AttributeError(name)
        return getattr(self.env, name)

    @property
    def episode(self):
        """The server's number of the current episode (None before reset)."""
        return self._episode

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._end()
        self._episode = self.client.start_episode(self.task, self.text,
                                                  seed=0 if seed is None else int(seed))
        self._step, self._done = 0, False
        # The step-0 Reward waits for the plan, so a failure shows here rather than later.
        r = self.client.reward(self._episode, 0, self.views_fn(self.env), timeout=self.timeout)
        return obs, self._info(info, r)

    def step(self, action):
        if self._episode is None:
            raise RuntimeError("step() before reset()")
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        self._step += 1
        last = bool(terminated or truncated)
        sparse = float(bool(info["is_success"])) if "is_success" in info else None
        r = self.client.reward(self._episode, self._step, self.views_fn(self.env), last=last,
                               sparse=sparse, timeout=self.timeout)
        self._done = last
        info = self._info(info, r)
        info["env_reward"] = env_reward
        return obs, r.total, terminated, truncated, info

    def close(self):
        self._end()
        self.env.close()

    def _end(self):
        if self._episode is not None and not self._done:
            self.client.end_episode(self._episode)
        self._episode = None

    @staticmethod
    def _info(info, r):
        info = dict(info)
        for c in ("total", "dist", "prog", "expl", "m", "h_star"):
            info[c] = getattr(r, c)
        return info
