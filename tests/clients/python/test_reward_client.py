"""The Python module `tevir` against a live tevir-server on a private loopback domain."""

import threading
import time

import numpy as np
import pytest

import tevir
from peers import DOMAIN, EMPTY_DOMAIN, TAG, png, scene


@pytest.fixture
def client(server, request):
    c = tevir.RewardClient(f"py-{request.node.name}", domain=DOMAIN, tag=TAG)
    status = c.wait_for_server(timeout=60)
    assert status["server_id"]
    yield c
    c.close()


def test_an_episode_is_rewarded_step_by_step(client):
    episode = client.start_episode("drawer-open", "Open a drawer.", seed=3)
    rewards = []
    for t in range(12):
        r = client.reward(episode, t, scene(t), last=(t == 11))
        assert isinstance(r, tevir.Reward)
        rewards.append(r)
    assert [r.step for r in rewards] == list(range(12))
    assert all(r.status == "OK" and r.episode == episode for r in rewards)
    assert all(np.isfinite([r.total, r.dist, r.prog, r.expl]).all() for r in rewards)
    assert all(0 <= r.m <= 8 for r in rewards)
    assert all(a.m <= b.m for a, b in zip(rewards, rewards[1:]))  # the pointer never goes back
    assert "tevir.Reward(step=11" in repr(rewards[-1])
    # The episode ended with its last step: more is refused, with the server's status.
    with pytest.raises(tevir.StatusError) as e:
        client.reward(episode, 12, scene(0))
    assert e.value.status == "EPISODE_ENDED"


def test_send_returns_at_once_and_png_views_are_taken(client):
    episode = client.start_episode("drawer-open", "Open a drawer.")
    pending = [client.send(episode, t, {k: png(v) for k, v in scene(t).items()}) for t in range(5)]
    results = [p.result() for p in pending]
    assert [r.step for r in results] == list(range(5))
    assert all(p.done() for p in pending)  # taken results count as done
    with pytest.raises(ValueError):
        pending[0].result()  # taken already


def test_bad_input_is_refused_with_a_reason(client):
    episode = client.start_episode("drawer-open", "Open a drawer.")
    views = scene(0)
    with pytest.raises(ValueError, match="dtype must be uint8"):
        client.reward(episode, 0, {**views, "left": views["left"].astype(np.float32)})
    with pytest.raises(ValueError, match="shape must be"):
        client.reward(episode, 0, {**views, "left": views["left"][..., 0]})
    with pytest.raises(ValueError, match="neither PNG nor JPEG"):
        client.reward(episode, 0, {**views, "left": b"not an image"})
    small = {k: v[:32, :32].copy() for k, v in views.items()}
    with pytest.raises(tevir.StatusError) as e:
        client.reward(episode, 0, small)
    assert e.value.status == "BAD_IMAGE"
    with pytest.raises(tevir.StatusError) as e:
        client.reward(episode, 1, {"left": views["left"]})
    assert e.value.status == "MISSING_VIEW"
    assert "top" in e.value.server_message
    # The episode goes on after refused steps.
    assert client.reward(episode, 2, views).status == "OK"


def test_no_server_is_a_timeout_error():
    c = tevir.RewardClient("py-lonely", domain=EMPTY_DOMAIN, tag=TAG)
    with pytest.raises(TimeoutError):
        c.wait_for_server(timeout=0.5)
    episode = c.start_episode("drawer-open", "Open a drawer.")
    with pytest.raises(TimeoutError):
        c.reward(episode, 0, scene(0), timeout=0.5)
    c.close()


def test_waiting_releases_the_gil():
    c = tevir.RewardClient("py-gil", domain=EMPTY_DOMAIN, tag=TAG)
    ticks = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks[0] += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    before = ticks[0]
    with pytest.raises(TimeoutError):
        c.wait_for_server(timeout=0.5)
    during = ticks[0] - before
    stop.set()
    t.join()
    c.close()
    assert during > 50  # the other thread ran while this one waited on DDS
