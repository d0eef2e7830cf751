"""A stand-in for Gymnasium's API (Debian 12 has no package), for test_gymnasium_path.py only.

It has what tevir reads of Gymnasium: Env (with reset(seed=) and the class attributes
metadata, render_mode, spec), Wrapper (which, as Gymnasium's does, refuses an env that is not an
Env), spaces.Box and spaces.Dict, register() and registry.
"""

from . import spaces  # noqa: F401  (tevir reads gymnasium.spaces)


class Env:
    metadata = {"render_modes": []}
    render_mode = None
    spec = None

    def reset(self, *, seed=None, options=None):
        self._seeded = seed


class Wrapper(Env):
    def __init__(self, env):
        assert isinstance(env, Env), f"Expected env to be a `gymnasium.Env` but got {type(env)}"
        self.env = env


registry = {}


def register(id, entry_point, kwargs=None):
    if id in registry:
        raise ValueError(f"{id} is registered already")
    registry[id] = {"entry_point": entry_point, "kwargs": kwargs or {}}
