"""The examples of clients/python/examples run against a live server and bridge."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import BRIDGE_STEPS
from peers import DOMAIN, SOURCE_DIR, TAG

EXAMPLES = os.path.join(SOURCE_DIR, "clients/python/examples")


def run(script, *args):
    out = subprocess.run([sys.executable, os.path.join(EXAMPLES, script), "--domain",
                          str(DOMAIN), "--tag", TAG, "--source", "pyenv/0", *args],
                         capture_output=True, text=True, timeout=240, env=os.environ)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


def test_score_frames_records_saves_and_scores(server, bridge, tmp_path):
    saved = tmp_path / "frames.npz"
    out = run("score_frames.py", "--save", str(saved))
    assert f"{BRIDGE_STEPS + 1} frames of left, top, close" in out
    assert "'Open a drawer.': return" in out and "'Close a window.': return" in out
    with np.load(saved) as z:
        assert z["top"].shape == (BRIDGE_STEPS + 1, 64, 64, 3)
    # Scoring the saved frames again gives the same rewards (the plan seed is the same).
    again = run("score_frames.py", "--npz", str(saved))
    assert again.splitlines()[1:] == out.splitlines()[1:]


def test_train_sac_runs_and_reports(server, bridge, tmp_path):
    pytest.importorskip("torch")
    metrics = tmp_path / "eval.jsonl"
    out = run("train_sac.py", "--steps", "200", "--random-steps", "100", "--eval-every", "100",
              "--eval-episodes", "1", "--out", str(metrics))
    rows = [json.loads(line) for line in open(metrics)]
    assert [r["env_steps"] for r in rows] == [0, 100, 200]
    assert rows[-1]["updates"] == 50
    assert all(np.isfinite(r["tevir_return"]) for r in rows)
    assert "TeViR return of the deterministic policy" in out
