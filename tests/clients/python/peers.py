"""What the Python tests share: the binaries, a private loopback domain, drawn scenes."""

import os
import struct
import subprocess
import zlib

import numpy as np

SOURCE_DIR = os.environ.get("TEVIR_SOURCE_DIR", os.getcwd())
SERVER_BIN = os.environ.get("TEVIR_SERVER_BIN", os.path.join(SOURCE_DIR, "build/bin/tevir-server"))
SIM_BIN = os.environ.get("TEVIR_SIM_BIN", os.path.join(SOURCE_DIR, "build/bin/tevir-sim"))
DOMAIN = 170 + 2 * (os.getpid() % 20)
# A domain without a server. Not another tag on DOMAIN: Cyclone keeps one configuration per
# domain and process, so a second participant on DOMAIN would get the first one's tag.
EMPTY_DOMAIN = DOMAIN + 1
TAG = f"pytest-{os.getpid()}"
VIEWS = ("left", "top", "close")


def start(name, args):
    """Starts a peer on the test's domain and tag, its output in /tmp/tevir-pytest-NAME-PID.log."""
    log = open(f"/tmp/tevir-pytest-{name}-{os.getpid()}.log", "w")
    proc = subprocess.Popen(args + ["--domain", str(DOMAIN), "--tag", TAG], stdout=log, stderr=log)
    proc.log = log
    return proc


def stop(proc):
    proc.terminate()
    proc.wait(timeout=30)
    proc.log.close()


def server_args():
    return [SERVER_BIN, "serve", "--log-level", "warn", "--config",
            os.path.join(SOURCE_DIR, "reward_server/config/default.yaml")]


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
        crc = struct.pack(">I", zlib.crc32(kind + data))
        return struct.pack(">I", len(data)) + kind + data + crc
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
