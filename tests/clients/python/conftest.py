"""Fixtures of the Python tests: a tevir-server and a tevir-sim on a private loopback domain."""

import pytest

import peers


@pytest.fixture(scope="module")
def server():
    proc = peers.start("server", peers.server_args())
    yield proc
    peers.stop(proc)


# The bridge's episodes are short, so that a test runs whole ones in seconds.
BRIDGE_STEPS = 20


@pytest.fixture(scope="module")
def bridge():
    proc = peers.start("sim", [peers.SIM_BIN, "--log-level", "warn", "serve", "--prefix", "pyenv",
                               "--envs", "4", "--max-steps", str(BRIDGE_STEPS)])
    yield proc
    peers.stop(proc)
