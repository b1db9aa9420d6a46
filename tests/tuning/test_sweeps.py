"""Sweeps: the first-fall search equals the full grid, a killed sweep resumes, executors agree, RL Zoo trains."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from nmpc.exceptions import ConfigError
from tuning.cells import CellStore
from tuning.evaluate import main as evaluate_main
from tuning.executor import LocalExecutor, make_executor
from tuning.sweep import SweepSpec, max_recoverable, sweep_cells

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["--env", "ipf_env/IPFPush-v0", "--forces", "0:300:60", "--directions", "2", "--phases", "1", "--seed", "3"]


def comparable(summary: dict) -> dict:
    """A summary without what depends on the run, not on the sweep (wall time, reuse)."""
    return {k: v for k, v in summary.items() if k not in ("wall_time_s", "episodes_reused")}


def test_search_gives_the_full_grids_largest_recovered_push():
    """Stopping each column at its first fall changes no largest recovered push, and skips cells."""
    spec = SweepSpec("ipf_env/IPFPush-v0", (0.0, 80.0, 160.0, 240.0, 320.0), 2, 1, seed=3)
    full = sweep_cells(spec, "hand-tuned", LocalExecutor(1), full_grid=True, progress=False)
    search = sweep_cells(spec, "hand-tuned", LocalExecutor(1), full_grid=False, progress=False)
    assert full.simulated.all() and full.ran == 10
    np.testing.assert_array_equal(max_recoverable(search.success, spec.forces), max_recoverable(full.success, spec.forces))
    assert search.ran < full.ran  # the forces above a first fall were not simulated
    # what search did simulate agrees with the full grid cell by cell
    np.testing.assert_array_equal(search.success[search.simulated], full.success[search.simulated])


def test_killed_sweep_resumes_with_only_the_missing_cells(tmp_path):
    """Kill a sweep after some cells; the rerun reuses them (a torn last line is ignored), runs the
    rest and ends with the same summary as an uninterrupted sweep."""
    args = [sys.executable, "-m", "tuning.evaluate", "--controller", "hand-tuned", *SMALL, "--workers", "1",
            "--full-grid", "--quiet"]
    killed = tmp_path / "killed"
    proc = subprocess.Popen([*args, "--out", str(killed)], cwd=ROOT)
    cells = killed / "cells.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and (not cells.exists() or len(cells.read_text().splitlines()) < 5):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(cells.read_text().splitlines()) - 1
    assert 4 <= done < 12 and not (killed / "summary.json").exists()
    with open(cells, "a") as f:
        f.write('{"key": "1,0,')  # what a kill in the middle of a write leaves
    out = subprocess.run([*args, "--out", str(killed)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert evaluate_main(["--controller", "hand-tuned", *SMALL, "--workers", "1", "--full-grid", "--quiet",
                          "--out", str(tmp_path / "whole")]) == 0
    resumed = json.loads((killed / "summary.json").read_text())
    whole = json.loads((tmp_path / "whole" / "summary.json").read_text())
    assert resumed["episodes_reused"] == done and whole["episodes_reused"] == 0
    assert comparable(resumed) == comparable(whole)
    assert len(cells.read_text().splitlines()) == 1 + 12  # every cell once


def test_a_changed_sweep_is_refused_in_the_same_folder(tmp_path):
    spec = SweepSpec("ipf_env/IPFPush-v0", (0.0, 100.0), 1, 1, seed=0)
    CellStore(tmp_path, spec, "hand-tuned").add((0, 0, 0), True, 6.0)
    assert CellStore(tmp_path, spec, "hand-tuned").cells == {(0, 0, 0): (True, 6.0)}
    with pytest.raises(ConfigError, match="holds another job.*forces"):
        CellStore(tmp_path, SweepSpec("ipf_env/IPFPush-v0", (0.0, 50.0), 1, 1, seed=0), "hand-tuned")
    with pytest.raises(ConfigError, match="controller"):
        CellStore(tmp_path, spec, "learned")


def test_ray_missing_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ConfigError, match=r"pip install"):
        make_executor("ray")
    with pytest.raises(ConfigError, match="--executor ray"):
        make_executor("local", address="auto")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_ray_cluster_gives_the_local_executors_summary(tmp_path, monkeypatch):
    """A Ray head on 127.0.0.1 (started and stopped here) runs the sweep: the same summary.json.

    Loopback only (single-machine mode) and token authentication with a token made for the test."""
    import secrets

    ray_bin = Path(sys.executable).with_name("ray")
    port = free_port()
    for k, v in {"RAY_USAGE_STATS_ENABLED": "0", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_AUTH_MODE": "token",
                 "RAY_AUTH_TOKEN": secrets.token_hex(16)}.items():
        monkeypatch.setenv(k, v)
    env = dict(os.environ)
    subprocess.run([str(ray_bin), "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(port),
                    "--num-cpus", "2", "--include-dashboard", "false", "--disable-usage-stats"],
                   check=True, capture_output=True, env=env, timeout=180)
    try:
        args = ["--controller", "hand-tuned", *SMALL, "--quiet"]
        assert evaluate_main([*args, "--executor", "ray", "--address", f"127.0.0.1:{port}",
                              "--out", str(tmp_path / "ray")]) == 0
    finally:
        subprocess.run([str(ray_bin), "stop", "--force"], capture_output=True, env=env, timeout=120)
    assert evaluate_main([*args, "--workers", "2", "--out", str(tmp_path / "local")]) == 0
    a = json.loads((tmp_path / "ray" / "summary.json").read_text())
    b = json.loads((tmp_path / "local" / "summary.json").read_text())
    assert comparable(a) == comparable(b)


@pytest.mark.slow
def test_rl_zoo_trains_with_the_shipped_hyperparameters(tmp_path):
    """RL Baselines3 Zoo (a client nobody here wrote) trains PPO on a registered id, a few hundred steps."""
    from tuning.config import CONFIG_DIR

    conf = CONFIG_DIR / "rl_zoo" / "ppo.yml"
    out = subprocess.run([sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "ipf_env/IPFPush-v0",
                          "--gym-packages", "ipf_env", "-n", "256", "-conf", str(conf), "--log-folder", str(tmp_path),
                          "--seed", "0", "-params", "n_steps:128", "batch_size:64", "n_epochs:1", "--eval-freq", "-1"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    (model,) = tmp_path.glob("ppo/ipf_env-IPFPush-v0_*/ipf_env-IPFPush-v0.zip")
    assert model.stat().st_size > 1000
