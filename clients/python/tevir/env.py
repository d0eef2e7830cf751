"""`tevir.Env`: a tevir-sim task with Gymnasium's interface, rewarded by tevir-server.

The bridge (`tevir-sim serve`) renders the views and sends them to the reward server itself;
the env drives one of the bridge's sources and waits for each step's Reward. The agent sees
the low-dimensional state, the views, or both; the reward comes from the views only.
"""

import numpy as np

from . import _tevir

try:  # Gymnasium's spaces and base class when it is installed, ours otherwise.
    import gymnasium as _gym
    from gymnasium import spaces as _spaces
    _Base = _gym.Env
except ImportError:  # Debian 12 has no Gymnasium package
    _gym = None
    from . import spaces as _spaces
    _Base = object

# The tasks of tevir-sim (docs/sim.md); tests/clients/python/test_env.py checks the list
# against the bridge's own.
TASKS = (
    "button-press-topdown", "button-press", "coffee-button", "door-close", "door-open",
    "drawer-close", "drawer-open", "handle-press-side", "handle-press", "window-close",
    "window-open", "desk-a-drawer-open", "desk-a-window-close", "desk-a-button-press-topdown",
    "desk-b-drawer-close", "desk-b-window-open", "desk-b-button-press",
)
# Each task's own instruction (docs/sim.md); a shared-scene task speaks its skill's.
_SKILL_TEXT = {
    "button-press-topdown": "Press a button from the top.", "button-press": "Press a button.",
    "coffee-button": "Push a button on the coffee machine.", "door-close": "Close a door.",
    "door-open": "Open a door.", "drawer-close": "Close a drawer.",
    "drawer-open": "Open a drawer.", "handle-press-side": "Press a handle down sideways.",
    "handle-press": "Press a handle down.", "window-close": "Close a window.",
    "window-open": "Open a window.",
}
INSTRUCTIONS = {t: _SKILL_TEXT[t.split("-", 2)[2] if t.startswith("desk-") else t] for t in TASKS}
VIEWS = ("left", "top", "close")  # the bridge's three cameras, in the server's order
STATE_DIM = 11                   # hand xyz, gripper, object xyz, task joint, goal xyz (docs/sim.md)
ACTION_DIM = 4                   # dx, dy, dz, gripper in [-1, 1]
_COMPONENTS = ("total", "dist", "prog", "expl")


class Env(_Base):
    """One environment of a running tevir-sim bridge, rewarded by a running tevir-server.

    task: one of TASKS. source: the bridge's source to drive ("<prefix>/<i>"; one Env per
    source). text: the instruction the plan is made from ("" for the task's own).
    obs: "state" (a float64 vector), "views" (a dict of H×W×3 uint8 images) or "both" (a dict
    with "state" and the views). reward: "total" (TeViR), "dist", "prog", "expl", "shaped" (the
    sim's hand-written reward), "sparse" (success 0/1), or a callable (tevir.Reward, obs dict)
    -> float. progress_feature: append M_t / horizon (the plan pointer, from the Reward; the
    served plans have 8 frames) to the state. view_size: the bridge's --size (64 by default).
    max_steps: 0 for the bridge's.
    domain, tag, interface, keystore, enclave, topic_prefix: as for RewardClient.

    step() returns terminated=False (Meta-World's tasks do not end at success) and
    truncated=True at the episode's last step; info holds is_success, the reward's components
    (total, dist, prog, expl, m, h_star), shaped, expert_action (the sim's scripted expert's
    action for this state), the episode and step. A server that answers
    an error raises tevir.StatusError; none that answers within `timeout` raises TimeoutError.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 80}

    def __init__(self, task="drawer-open", *, source="sim/0", text="", obs="state",
                 reward="total", progress_feature=False, horizon=8, view_size=64, max_steps=0,
                 domain=0, tag="", interface="lo", keystore="", enclave="",
                 topic_prefix="tevir/", timeout=30.0, wait=60.0, render_mode=None):
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r} (known: {', '.join(TASKS)})")
        if obs not in ("state", "views", "both"):
            raise ValueError(f"obs must be 'state', 'views' or 'both', got {obs!r}")
        if not callable(reward) and reward not in _COMPONENTS + ("shaped", "sparse"):
            raise ValueError(f"unknown reward {reward!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task, self.text, self.obs_mode, self.reward_mode = task, text, obs, reward
        self.progress_feature, self.view_size = bool(progress_feature), int(view_size)
        self.horizon = int(horizon)
        self.max_steps, self.timeout, self.render_mode = int(max_steps), float(timeout), render_mode
        self._sim = _tevir.SimClient(source, domain=domain, tag=tag, interface=interface,
                                     keystore=keystore, enclave=enclave,
                                     topic_prefix=topic_prefix, rewards=True)
        self._sim.wait_for_bridge(timeout=wait)
        self._sim.wait_for_server(timeout=wait)
        self._latest = None
        self._progress = 0.0
        self._rng = np.random.default_rng()

        state_dim = STATE_DIM + (1 if self.progress_feature else 0)
        state_space = _spaces.Box(-np.inf, np.inf, shape=(state_dim,), dtype=np.float64)
        view_space = _spaces.Box(0, 255, shape=(self.view_size, self.view_size, 3),
                                 dtype=np.uint8)
        if obs == "state":
            self.observation_space = state_space
        elif obs == "views":
            self.observation_space = _spaces.Dict({v: view_space for v in VIEWS})
        else:
            self.observation_space = _spaces.Dict(
                {"state": state_space, **{v: view_space for v in VIEWS}})
        self.action_space = _spaces.Box(-1.0, 1.0, shape=(ACTION_DIM,), dtype=np.float32)

    @property
    def source(self):
        return self._sim.source

    @property
    def episode(self):
        return self._sim.episode

    def reset(self, *, seed=None, options=None):
        """Starts an episode; returns (obs, info). seed None draws one."""
        if seed is None:
            seed = int(self._rng.integers(0, 2**63))
        else:
            self._rng = np.random.default_rng(seed)
        if _gym is not None:
            super().reset(seed=seed)
        options = options or {}
        o = self._sim.reset(self.task, seed=int(seed), max_steps=self.max_steps,
                            text=options.get("text", self.text), timeout=self.timeout)
        self._check_views(o)
        # The step-0 Reward waits for the episode's plan, so errors (a plan that failed) come
        # at reset rather than at the first step.
        r = self._sim.reward(timeout=self.timeout)
        self._progress = r.m / self.horizon
        self._latest = o
        return self._observation(o), self._info(o, r)

    def step(self, action):
        """Applies `action`; returns (obs, reward, terminated, truncated, info)."""
        if self._latest is None:
            raise RuntimeError("step() before reset()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (ACTION_DIM,):
            raise ValueError(f"the action must have {ACTION_DIM} values, got shape {a.shape}")
        o = self._sim.step(np.clip(a, -1.0, 1.0), timeout=self.timeout)
        r = self._sim.reward(timeout=self.timeout)
        self._progress = r.m / self.horizon
        self._latest = o
        return (self._observation(o), self._reward(r, o), False, bool(o["last"]),
                self._info(o, r))

    def render(self):
        """The latest views side by side (H × 3W × 3 uint8), or None before reset()."""
        if self._latest is None:
            return None
        return np.concatenate([self._latest["views"][v] for v in VIEWS], axis=1)

    def close(self):
        if self._sim is not None:
            self._sim.close()
            self._sim = None

    def _check_views(self, o):
        for v in VIEWS:
            image = o["views"].get(v)
            if not isinstance(image, np.ndarray) or image.shape != (self.view_size,) * 2 + (3,):
                shape = getattr(image, "shape", type(image).__name__)
                raise ValueError(f"view {v!r} of {self.source} is {shape}, not "
                                 f"{self.view_size}×{self.view_size}×3: is the bridge's --size "
                                 f"{self.view_size}? (view_size=)")

    def _state(self, o):
        s = np.asarray(o["state"], dtype=np.float64)
        return np.append(s, self._progress) if self.progress_feature else s

    def _observation(self, o):
        if self.obs_mode == "state":
            return self._state(o)
        views = {v: o["views"][v] for v in VIEWS}
        return views if self.obs_mode == "views" else {"state": self._state(o), **views}

    def _reward(self, r, o):
        if callable(self.reward_mode):
            return float(self.reward_mode(r, o))
        if self.reward_mode == "shaped":
            return float(o["shaped"] or 0.0)
        if self.reward_mode == "sparse":
            return float(o["success"])
        return float(getattr(r, self.reward_mode))

    @staticmethod
    def _info(o, r):
        info = {"is_success": bool(o["success"]), "episode": o["episode"], "step": o["step"],
                "shaped": o["shaped"], "expert_action": o["expert_action"], "m": r.m,
                "h_star": r.h_star, "status": r.status}
        for c in _COMPONENTS:
            info[c] = getattr(r, c)
        return info


def register():
    """Registers tevir/<task> for every task with Gymnasium (done on import when it imports)."""
    if _gym is None:
        return False
    for task in TASKS:
        env_id = f"tevir/{task}"
        if env_id not in _gym.registry:
            _gym.register(id=env_id, entry_point="tevir.env:Env", kwargs={"task": task})
    return True
