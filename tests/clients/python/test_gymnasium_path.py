"""tevir with Gymnasium importable: a stand-in module (stand_in/gymnasium), since Debian 12 has no
Gymnasium package. It checks tevir's side of that path: the base classes, the spaces taken
from gymnasium.spaces, the registration of every task, and a RewardWrapper around an env that
is not a gymnasium.Env (gymnasium.Wrapper would refuse it)."""

import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def test_tevir_takes_gymnasium_when_it_imports():
    code = """
import gymnasium, tevir
assert issubclass(tevir.Env, gymnasium.Env)
assert issubclass(tevir.RewardWrapper, gymnasium.Env)
for task in tevir.TASKS:
    entry = gymnasium.registry[f"tevir/{task}"]
    assert entry == {"entry_point": "tevir.env:Env", "kwargs": {"task": task}}, entry
assert tevir.register() is True  # a second time registers nothing twice
assert tevir.env._spaces is gymnasium.spaces  # the env's spaces are Gymnasium's

class Plain:  # not a gymnasium.Env
    metadata = {"render_modes": ["rgb_array"]}
    observation_space = "obs-space"
    def reset(self, *, seed=None, options=None): return 0, {}
    def step(self, a): return 0, 0.0, False, False, {}
    def close(self): pass

class FakeClient:
    def start_episode(self, *a, **k): return 1
    def end_episode(self, e): pass

w = tevir.RewardWrapper(Plain(), lambda e: {}, "Open a drawer.", client=FakeClient())
assert w.observation_space == "obs-space" and w.metadata == Plain.metadata
assert w.render_mode is None
print("ok")
"""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([os.path.join(HERE, "stand_in"),
                                         env.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip() == "ok"
