"""tevir.Env and tevir.SimClient against a live tevir-sim bridge and tevir-server."""

import os
import subprocess

import numpy as np
import pytest

import tevir
from conftest import BRIDGE_STEPS
from peers import DOMAIN, EMPTY_DOMAIN, SIM_BIN, SOURCE_DIR, TAG


def make(source, **kwargs):
    return tevir.Env(kwargs.pop("task", "drawer-open"), source=f"pyenv/{source}", domain=DOMAIN,
                     tag=TAG, **kwargs)


def test_the_task_list_is_the_bridges():
    out = subprocess.run([SIM_BIN, "eval", "--task", "no-such-task"], capture_output=True,
                         text=True)
    assert out.returncode != 0
    known = out.stderr.split("known: all, single, shared, or ")[1].split(")")[0]
    assert tuple(known.split(", ")) == tevir.TASKS
    # The instructions are those of docs/sim.md's task table.
    with open(os.path.join(SOURCE_DIR, "docs/sim.md")) as f:
        rows = [line.split("|") for line in f if line.count("|") == 3]
    table = {r[1].strip(): r[2].strip() for r in rows if r[1].strip() in tevir.TASKS}
    assert len(table) == 11
    assert all(tevir.INSTRUCTIONS[t] == text for t, text in table.items())
    assert tevir.INSTRUCTIONS["desk-b-window-open"] == "Open a window."


def test_an_episode_with_gymnasiums_interface(server, bridge):
    env = make(0)
    assert env.observation_space.shape == (tevir.STATE_DIM,)
    assert env.action_space.shape == (tevir.ACTION_DIM,)
    assert (env.action_space.low == -1).all() and (env.action_space.high == 1).all()
    obs, info = env.reset(seed=5)
    assert obs.shape == (tevir.STATE_DIM,) and obs.dtype == np.float64
    assert info["step"] == 0 and info["is_success"] is False
    episode = info["episode"]
    env.action_space.seed(1)
    steps, ms = 0, [info["m"]]
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        assert terminated is False
        assert isinstance(reward, float) and np.isfinite(reward)
        assert reward == info["total"]
        assert info["episode"] == episode and info["step"] == steps
        assert isinstance(info["is_success"], bool)
        assert 0 <= info["shaped"] <= 10
        assert info["expert_action"].shape == (4,)
        assert obs.shape == (tevir.STATE_DIM,)
        ms.append(info["m"])
        if truncated:
            break
    assert steps == BRIDGE_STEPS
    assert all(a <= b for a, b in zip(ms, ms[1:]))  # the pointer never goes back
    # A new episode has a new number; the same seed starts from the same state.
    first, _ = env.reset(seed=5)
    again, info2 = env.reset(seed=5)
    assert info2["episode"] != episode
    np.testing.assert_array_equal(first, again)
    other, _ = env.reset(seed=6)
    assert not np.array_equal(first, other)
    env.close()


def test_views_both_and_the_progress_feature(server, bridge):
    env = make(1, obs="both", progress_feature=True)
    obs, info = env.reset(seed=2)
    assert set(obs) == {"state", *tevir.VIEWS}
    assert obs["state"].shape == (tevir.STATE_DIM + 1,)
    assert obs["state"][-1] == info["m"] / 8
    for v in tevir.VIEWS:
        assert obs[v].shape == (64, 64, 3) and obs[v].dtype == np.uint8
        assert obs[v].std() > 1  # a rendered scene, not a blank image
    assert obs in env.observation_space
    # The hand moves: the views change.
    for _ in range(5):
        moved, *_ = env.step([0.0, 1.0, 0.0, 0.0])
    assert np.abs(moved["close"].astype(int) - obs["close"].astype(int)).sum() > 0
    assert env.render().shape == (64, 192, 3)
    env.close()
    views_only = make(1, obs="views")
    obs, _ = views_only.reset(seed=2)
    assert set(obs) == set(tevir.VIEWS)
    views_only.close()


def test_reward_modes(server, bridge):
    shaped = make(2, reward="shaped")
    shaped.reset(seed=1)
    _, reward, _, _, info = shaped.step([0, 0, 0, 0])
    assert reward == info["shaped"]
    shaped.close()
    custom = make(2, reward=lambda r, o: 10 * r.dist + o["step"])
    custom.reset(seed=1)
    _, reward, _, _, info = custom.step([0, 0, 0, 0])
    assert reward == pytest.approx(10 * info["dist"] + 1)
    custom.close()
    with pytest.raises(ValueError, match="unknown reward"):
        make(2, reward="nonsense")


def test_the_expert_through_the_env(server, bridge):
    # The sim's scripted expert, fed back through step(), moves the task towards success:
    # its hand-written reward grows.
    env = make(3, task="button-press-topdown")
    _, info = env.reset(seed=4)
    shaped = [info["shaped"]]
    truncated = False
    while not truncated:
        _, _, _, truncated, info = env.step(info["expert_action"])
        shaped.append(info["shaped"])
    assert shaped[-1] > shaped[0]
    env.close()


def test_bad_arguments_are_refused(server, bridge):
    with pytest.raises(ValueError, match="unknown task"):
        make(0, task="no-such-task")
    with pytest.raises(ValueError, match="obs must be"):
        make(0, obs="pixels")
    env = make(0)
    with pytest.raises(RuntimeError, match="before reset"):
        env.step([0, 0, 0, 0])
    env.reset(seed=1)
    with pytest.raises(ValueError, match="4 values"):
        env.step([0, 0, 0])
    env.close()
    wrong_size = make(0, view_size=128)
    with pytest.raises(ValueError, match="--size"):
        wrong_size.reset(seed=1)
    wrong_size.close()
    # The bridge refuses a bad action with its own status; the env goes on after it.
    sim = tevir.SimClient("pyenv/0", domain=DOMAIN, tag=TAG, rewards=False)
    sim.wait_for_bridge(timeout=30)
    obs = sim.reset("drawer-open", seed=1)
    assert obs["step"] == 0 and len(obs["state"]) == tevir.STATE_DIM
    with pytest.raises(tevir.StatusError) as e:
        sim.step([float("nan"), 0, 0, 0])
    assert e.value.server_message
    assert sim.step([0, 0, 0, 0])["step"] == 1
    with pytest.raises(ValueError, match="rewards=False"):
        sim.reward()
    sim.close()


def test_no_bridge_is_a_timeout_error():
    with pytest.raises(TimeoutError):
        tevir.Env("drawer-open", source="pyenv/0", domain=EMPTY_DOMAIN, tag=TAG, wait=0.5)


def test_gymnasium_registration():
    try:
        import gymnasium
    except ImportError:
        assert tevir.register() is False  # nothing to register with
        pytest.skip("Gymnasium is not installed (Debian 12 has no package)")
    assert tevir.register() is True
    assert "tevir/drawer-open" in gymnasium.registry
