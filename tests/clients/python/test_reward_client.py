"""The Python module `tevir` against a live tevir-server on a private loopback domain."""

import os
import struct
import subprocess
import threading
import time
import zlib

import numpy as np
import pytest

import tevir

SOURCE_DIR = os.environ.get("TEVIR_SOURCE_DIR", os.getcwd())
SERVER_BIN = os.environ.get("TEVIR_SERVER_BIN", os.path.join(SOURCE_DIR, "build/bin/tevir-server"))
DOMAIN = 170 + 2 * (os.getpid() % 20)
# A domain without a server. Not another tag on DOMAIN: Cyclone keeps one configuration per
# domain and process, so a second participant on DOMAIN would get the first one's tag.
EMPTY_DOMAIN = DOMAIN + 1
TAG = f"pytest-{os.getpid()}"
VIEWS = ("left", "top", "close")


def scene(step, steps=12, side=64):
    """Three views of a drawn scene in which a box moves with the step."""
    y, x = np.mgrid[0:side, 0:side]
    views = {}
    for v, name in enumerate(VIEWS):
        img = np.zeros((side, side, 3), np.uint8)
        img[..., 0] = 60 + 2 * x
        img[..., 1] = 80 + y
        img[..., 2] = 120 + 30 * v
        c = 8 + int((side - 24) * step / max(1, steps - 1))
        img[20 + v * 4:36 + v * 4, c:c + 12] = (200, 40, 30)
        views[name] = img
    return views


def png(img):
    """A PNG file of an H×W×3 uint8 image (stdlib only)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def server():
    config = os.path.join(SOURCE_DIR, "reward_server/config/default.yaml")
    log = open(f"/tmp/tevir-pytest-server-{os.getpid()}.log", "w")
    proc = subprocess.Popen([SERVER_BIN, "serve", "--config", config, "--domain", str(DOMAIN),
                             "--tag", TAG, "--log-level", "warn"], stdout=log, stderr=log)
    yield proc
    proc.terminate()
    proc.wait(timeout=30)
    log.close()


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
