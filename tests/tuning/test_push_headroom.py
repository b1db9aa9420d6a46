"""The push-timed oracle schedule (tuning.push_headroom): the window, the plumbing, the CLI."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import ipf_env  # noqa: F401
from tuning.controllers import ConstantController, PushWindowController, load_controller
from tuning.episodes import PUSH_WINDOW, episode_rows
from tuning.push_headroom import main as push_headroom_main

KWARGS = {"push_force_range": [150.0, 400.0], "episode_duration": 3.0}


def test_the_window_opens_one_period_before_the_onset_and_closes_after_it():
    base, rec = np.zeros(2, np.float32), np.ones(2, np.float32)
    c = PushWindowController(base, rec, window=0.3, period=0.05)
    acted = {}
    c.see({"time": 0.0, "pushes": [{"time": 1.02, "force": (50.0, 0.0, 0.0)}]})
    for k in range(40):
        t = round(0.05 * k, 10)
        c.see({"time": t, "pushes": [{"time": 1.02, "force": (50.0, 0.0, 0.0)}]})
        acted[t] = float(c.act(np.zeros(3))[0])
    # the action at 1.00 holds over 1.00-1.05, which the push at 1.02 falls in; the last one
    # starting inside [1.02, 1.32) is at 1.30
    assert [t for t, a in acted.items() if a == 1.0] == pytest.approx([1.0 + 0.05 * i for i in range(7)])


def test_by_direction_the_later_push_picks_the_sagittal_or_lateral_recovery():
    rec = np.array([[1.0], [2.0]], np.float32)
    c = PushWindowController(np.zeros(1, np.float32), rec, window=0.5, period=0.05)
    pushes = [{"time": 1.0, "force": (-80.0, 30.0, 0.0)}, {"time": 1.3, "force": (10.0, -90.0, 0.0)}]
    acted = []
    for t in (0.9, 1.0, 1.2, 1.3, 1.6, 1.85):
        c.see({"time": t, "pushes": pushes})
        acted.append(float(c.act(np.zeros(3))[0]))
    assert acted == [0.0, 1.0, 1.0, 2.0, 2.0, 0.0]


def test_a_recovery_equal_to_the_base_is_the_constant_and_a_window_acts_its_recovery(tmp_path):
    env = gym.make("ipf_env/IPFPush-v0", **KWARGS)
    base = np.full(env.action_space.shape, 0.2, np.float32)
    period = env.unwrapped.config.replan_period
    seeds = [5, 6, 8]  # pushes at 2.5, 2.2 and 2.1 s of the 3 s episodes
    constant = episode_rows(env, ConstantController(base, "c"), seeds)
    same = episode_rows(env, PushWindowController(base, base.copy(), 1.0, period), seeds)
    assert [(r["fell"], r["time"]) for r in same] == [(r["fell"], r["time"]) for r in constant]
    rec = np.full(env.action_space.shape, -0.5, np.float32)
    path = PushWindowController(base, rec, PUSH_WINDOW + 0.1, period).save(tmp_path / "o.json")
    oracle = load_controller(str(path), env.action_space.shape[0], "ipf_env/IPFPush-v0")
    rows = episode_rows(env, oracle, seeds)
    # the actions in the half second after each onset (the rows' push_action) are the recovery's
    assert all(r["push_action"] is not None and np.allclose(r["push_action"], rec) for r in rows)
    assert not any(np.allclose(r["mean_action"], rec) for r in rows)  # the base acted before the push
    env.close()


def test_the_cli_tunes_saves_and_compares(tmp_path):
    out = tmp_path / "ph"
    args = ["--env", "ipf_env/IPFPush-v0", "--env-kwargs", json.dumps(KWARGS), "--controller", "hand-tuned",
            "--trials", "2", "--episodes", "2", "--eval-episodes", "3", "--workers", "1", "--out", str(out)]
    assert push_headroom_main(args) == 0
    report = json.loads((out / "push_headroom.json").read_text())
    assert len(report["recovery"]) == len(report["base"]) and np.all(np.abs(report["recovery"]) <= 1.0)
    assert report["eval_episodes"] == 3 and report["paired"]["difference"] == pytest.approx(
        report["push_window"]["rate"] - report["robust"]["rate"])
    trials = (out / "trials.jsonl").read_text().splitlines()
    assert len(trials) >= 2  # the header and at least the base's score, kept for a rerun
    before = (out / "push_headroom.json").read_text()
    assert push_headroom_main(args) == 0  # resumed: every trial and episode reused
    assert (out / "trials.jsonl").read_text().splitlines() == trials
    assert json.loads((out / "push_headroom.json").read_text())["recovery"] == json.loads(before)["recovery"]
    assert push_headroom_main([*args[:-2], "--window", "0", "--out", str(out)]) == 2
    both = tmp_path / "both"
    assert push_headroom_main([*args[:-2], "--by-direction", "--out", str(both)]) == 0
    report = json.loads((both / "push_headroom.json").read_text())
    assert np.asarray(report["recovery"]).shape == (2, len(report["base"]))
    oracle = load_controller(str(both / "push_window.json"), len(report["base"]), "ipf_env/IPFPush-v0")
    assert oracle.recovery.shape == (2, len(report["base"]))


def test_the_base_must_be_a_constant():
    from nmpc.exceptions import ConfigError
    from tuning.headroom import robust_constant

    with pytest.raises(ConfigError, match="a constant is needed"):
        robust_constant("ipf_env/IPFPush-v0", {}, "learned")
    names, period, action = robust_constant("ipf_env/IPFPush-v0", {}, "best-constant")
    assert len(names) == action.shape[0] and period == pytest.approx(0.05)
