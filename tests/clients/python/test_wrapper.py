"""tevir.RewardWrapper on a toy numpy env, rewarded by a live tevir-server."""

import numpy as np
import pytest

import tevir
from peers import DOMAIN, TAG, scene

STEPS = 12


class ToyEnv:
    """A box slides right with the action; success past x = 0.9; STEPS steps an episode."""

    def __init__(self):
        self.x, self.t, self.closed = 0.0, 0, False
        self.label = "toy"  # an attribute the wrapper must pass through

    def reset(self, *, seed=None, options=None):
        self.x, self.t = 0.0, 0
        return np.array([self.x]), {"toy": True}

    def step(self, action):
        self.x = float(np.clip(self.x + 0.1 * float(action[0]), 0.0, 1.0))
        self.t += 1
        return (np.array([self.x]), -1.0, False, self.t >= STEPS,
                {"is_success": self.x > 0.9})

    def close(self):
        self.closed = True


def views(env):
    return scene(round(env.x * (STEPS - 1)), STEPS)


@pytest.fixture
def client(server):
    c = tevir.RewardClient("py-wrapper-shared", domain=DOMAIN, tag=TAG)
    c.wait_for_server(timeout=60)
    yield c
    c.close()


def test_the_reward_is_replaced_and_the_envs_kept(server):
    env = tevir.RewardWrapper(ToyEnv(), views, "Push the box to the right.", domain=DOMAIN,
                              tag=TAG)
    obs, info = env.reset(seed=3)
    assert info["toy"] is True and 0 <= info["m"] <= 8 and np.isfinite(info["total"])
    first = env.episode
    ms, truncated, steps = [info["m"]], False, 0
    while not truncated:
        obs, reward, terminated, truncated, info = env.step([1.0])
        steps += 1
        assert reward == info["total"] and np.isfinite(reward)
        assert info["env_reward"] == -1.0
        assert "is_success" in info
        ms.append(info["m"])
    assert steps == STEPS
    assert all(a <= b for a, b in zip(ms, ms[1:]))
    assert env.label == "toy"  # attributes of the wrapped env show through
    env.reset(seed=4)
    assert env.episode != first
    env.close()
    assert env.env.closed


def test_a_reset_mid_episode_starts_a_fresh_one(client):
    env = tevir.RewardWrapper(ToyEnv(), views, "Push the box to the right.", client=client)
    env.reset()
    env.step([1.0])
    env.step([1.0])
    first = env.episode
    env.reset()
    assert env.episode != first
    _, reward, *_ = env.step([0.5])
    assert np.isfinite(reward)


def test_bad_views_raise_the_servers_status(client):
    env = tevir.RewardWrapper(ToyEnv(), lambda e: {"left": views(e)["left"]},
                              "Push the box to the right.", client=client)
    with pytest.raises(tevir.StatusError) as e:
        env.reset()
    assert e.value.status == "MISSING_VIEW"
    with pytest.raises(ValueError, match="instruction"):
        tevir.RewardWrapper(ToyEnv(), views, "", client=client)
    with pytest.raises(RuntimeError, match="before reset"):
        tevir.RewardWrapper(ToyEnv(), views, "Push.", client=client).step([0.0])
