"""tuning: tiny train / evaluate / compare runs, resume after a kill, config errors, baselines."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from nmpc.exceptions import ConfigError
from tuning.config import parse_train_config
from tuning.controllers import ConstantController, load_controller
from tuning.sweep import SweepSpec, max_recoverable, parse_forces, run_episode, run_sweep, wilson

ROOT = Path(__file__).resolve().parents[2]

TINY = {
    "name": "tiny", "env": "ipf_env/IPFPush-v0", "n_envs": 2, "total_timesteps": 1024, "checkpoint_freq": 256,
    "eval": {"n_episodes": 2, "freq": 512, "seed": 5}, "ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
}


def test_bad_config_names_the_field():
    """A bad training config raises ConfigError naming the field."""
    with pytest.raises(ConfigError, match="ppo.batch_size"):
        parse_train_config({**TINY, "ppo": {"batch_size": 0}})
    with pytest.raises(ConfigError, match="algorithm"):
        parse_train_config({**TINY, "algorithm": "dqn"})
    with pytest.raises(ConfigError, match="learning_rat"):
        parse_train_config({**TINY, "ppo": {"learning_rat": 1e-3}})


@pytest.mark.slow
def test_tiny_training_run(tmp_path):
    """A 1024-step PPO run writes policy, checkpoints, eval log, TensorBoard and the resolved config."""
    from tuning.train import train

    model = train(parse_train_config(TINY), tmp_path / "run", progress=False)
    run = tmp_path / "run"
    assert model.num_timesteps == 1024
    for name in ("policy.zip", "best_model.zip", "config.yaml", "algorithm.txt", "eval/evaluations.npz"):
        assert (run / name).exists(), name
    assert len(list((run / "checkpoints").glob("rl_model_*_steps.zip"))) == 4
    assert list((run / "tb").rglob("events.out.tfevents.*"))
    assert yaml.safe_load((run / "config.yaml").read_text())["total_timesteps"] == 1024
    ctl = load_controller(str(run / "policy.zip"), 5)
    env = gym.make("ipf_env/IPFPush-v0")
    obs, _ = env.reset(seed=0)
    assert env.action_space.contains(np.asarray(ctl.act(obs), np.float32))


@pytest.mark.slow
def test_resume_after_kill(tmp_path):
    """A run killed after a checkpoint resumes from it and ends at total_timesteps."""
    cfg = {**TINY, "total_timesteps": 2048}
    cfg_path = tmp_path / "cfg.yaml"
    cfg_path.write_text(yaml.safe_dump(cfg))
    run = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "tuning.train", "--config", str(cfg_path), "--out", str(run),
                             "--no-progress"], cwd=ROOT)
    deadline = time.time() + 120
    while time.time() < deadline and not list((run / "checkpoints").glob("rl_model_768_steps.zip")):
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    saved = sorted(int(p.stem.split("_")[2]) for p in (run / "checkpoints").glob("rl_model_*_steps.zip"))
    assert saved and saved[-1] < 2048 and not (run / "policy.zip").exists()
    # a torn newer checkpoint (what a kill mid-save without atomic writes leaves) is skipped
    whole = (run / "checkpoints" / f"rl_model_{saved[-1]}_steps.zip").read_bytes()
    (run / "checkpoints" / "rl_model_1792_steps.zip").write_bytes(whole[: len(whole) // 2])
    out = subprocess.run([sys.executable, "-m", "tuning.train", "--resume", str(run), "--no-progress"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert f"({saved[-1]} steps)" in out.stdout and "skipping unreadable checkpoint" in out.stderr
    from stable_baselines3 import PPO

    assert PPO.load(str(run / "policy.zip")).num_timesteps == 2048


def test_init_policy_starts_from_the_saved_parameters(tmp_path):
    """Fine-tuning (``init_policy``): a model with another seed takes every parameter of the saved
    policy (a .zip or a folder with policy.zip); a missing one is a ConfigError naming the field."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from tuning.train import load_init_policy, make_model

    venv = DummyVecEnv([lambda: gym.make("ipf_env/IPFPush-v0")])
    a = make_model(parse_train_config({**TINY, "seed": 0}), venv, tmp_path)
    a.save(str(tmp_path / "policy.zip"))
    b = make_model(parse_train_config({**TINY, "seed": 1}), venv, tmp_path)
    pa, pb = a.policy.state_dict(), b.policy.state_dict()
    assert any(not torch.equal(pa[k], pb[k]) for k in pa)
    load_init_policy(b, str(tmp_path))
    pb = b.policy.state_dict()
    assert all(torch.equal(pa[k], pb[k]) for k in pa)
    with pytest.raises(ConfigError, match="init_policy"):
        load_init_policy(b, str(tmp_path / "nowhere.zip"))
    venv.close()


def test_refuses_to_overwrite_a_run(tmp_path):
    """Starting a run into a folder that has checkpoints asks for --resume."""
    from tuning.train import train

    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "rl_model_256_steps.zip").write_bytes(b"")
    with pytest.raises(ConfigError, match="--resume"):
        train(parse_train_config(TINY), tmp_path, progress=False)


def test_hand_tuned_is_the_env_with_action_zero():
    """Evaluating 'hand-tuned' runs exactly the environment with action 0."""
    env = gym.make("ipf_env/IPFPush-v0")
    push = {"time": 2.0, "duration": 0.1, "force": [0.0, 140.0, 0.0]}
    ctl = load_controller("hand-tuned", 5)
    ok, t_end = run_episode(env, ctl, push, seed=3)
    obs, _ = env.reset(seed=3, options={"pushes": [push]})
    while True:
        obs, _, term, trunc, info = env.step(np.zeros(5, np.float32))
        if term or trunc:
            break
    assert ok == (not info["fallen"]) and t_end == pytest.approx(info["time"])


def test_sweep_statistics():
    """Max recoverable force uses the largest force with every smaller one recovered; Wilson CI brackets."""
    forces = (0.0, 50.0, 100.0, 150.0)
    success = np.array([[[1, 1]], [[1, 1]], [[0, 1]], [[1, 0]]], bool)  # (forces, 1 direction, 2 phases)
    np.testing.assert_allclose(max_recoverable(success, forces), [[50.0, 100.0]])
    lo, hi = wilson(8, 10)
    assert lo < 0.8 < hi
    assert parse_forces("0:100:25") == (0.0, 25.0, 50.0, 75.0, 100.0)
    with pytest.raises(ValueError, match="LO:HI:STEP"):
        parse_forces("0-100")


@pytest.mark.slow
def test_tiny_evaluate_and_compare(tmp_path):
    """Tiny evaluate and compare runs write their JSON, CSV, tables and plots."""
    from tuning.compare import main as compare_main

    const = ConstantController(np.array([0.0, 0.0, 0.0, -0.5, 0.0], np.float32), "stepping-down").save(tmp_path / "c.json")
    args = ["--forces", "0:200:100", "--directions", "2", "--phases", "1", "--workers", "1", "--quiet", "--full-grid"]
    assert compare_main(["--controllers", "hand-tuned", str(const), "--out", str(tmp_path / "cmp")] + args) == 0
    out = tmp_path / "cmp"
    for f in ("comparison.md", "comparison.json", "success_vs_force.png", "max_force_polar.png",
              "hand-tuned/summary.json", "hand-tuned/results.csv"):
        assert (out / f).exists(), f
    s = json.loads((out / "hand-tuned" / "summary.json").read_text())
    assert set(s["max_recoverable_force_N"]["per_direction"]) == {"0", "180"}
    assert s["episodes"] == 6 and s["seeds"]["base"] == 0
    rows = (out / "hand-tuned" / "results.csv").read_text().splitlines()
    assert len(rows) == 7


def test_sweep_is_deterministic():
    """The same sweep twice gives the same outcomes (every episode seeded)."""
    spec = SweepSpec("ipf_env/IPFPush-v0", (120.0,), 2, 1, seed=4)
    a = run_sweep(spec, "hand-tuned", workers=1, progress=False)
    b = run_sweep(spec, "hand-tuned", workers=1, progress=False)
    np.testing.assert_array_equal(a, b)


def test_sweep_takes_nested_env_kwargs():
    """An env kwarg whose value is a dict (``tracking={...}``) is a valid sweep setting (the
    per-worker env cache keys on its canonical JSON, not on the unhashable dict)."""
    from tuning.sweep import run_cell

    spec = SweepSpec("ipf_env/IPFPush-v0", (50.0,), 1, 1, seed=0, env_kwargs=(("tracking", {}),))
    assert run_cell(spec, "hand-tuned", 0, 0, 0)[0]


def test_residual_policy_applies_its_offset(tmp_path):
    """A policy saved with offset.json acts as clip(offset + policy action); shipped names resolve per env."""
    from stable_baselines3 import PPO

    from tuning.controllers import OffsetAction, PolicyController, shipped

    env = OffsetAction(gym.make("ipf_env/IPFPush-v0"), [0.9, 0.0, 0.0, 0.0, -0.9])
    assert np.allclose(env.action(np.array([0.5, 0, 0, 0, -0.5], np.float32)), [1.0, 0, 0, 0, -1.0])
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=16, seed=0, device="cpu")
    model.save(str(tmp_path / "policy.zip"))
    (tmp_path / "algorithm.txt").write_text("ppo\n")
    (tmp_path / "offset.json").write_text(json.dumps({"offset": [0.9, 0.0, 0.0, 0.0, -0.9]}))
    ctl = PolicyController(tmp_path / "policy.zip")
    obs, _ = env.reset(seed=0)
    raw, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(ctl.act(obs), np.clip(np.array([0.9, 0, 0, 0, -0.9]) + raw, -1, 1), rtol=1e-6)
    assert shipped("ipf_env/IPFPushPointFeet-v0", "learned").parts[-3:] == ("IPFPushPointFeet-v0", "learned", "policy.zip")
    with pytest.raises(ConfigError, match="nothing shipped"):
        load_controller("learned", 5, "ipf_env/NoSuchEnv-v0")


def test_shipped_controllers_load():
    """The shipped best-constant and learned controllers of IPFPush-v0 load and act in the box."""
    env = gym.make("ipf_env/IPFPush-v0")
    obs, _ = env.reset(seed=0)
    for name in ("best-constant", "learned"):
        ctl = load_controller(name, 5, "ipf_env/IPFPush-v0")
        a = np.asarray(ctl.act(obs), np.float32)
        assert a.shape == (5,) and np.all(np.abs(a) <= 1.0)


def test_controllers_carry_the_env_kwargs_they_were_trained_with(tmp_path):
    """A policy's config.yaml names its NMPC and timing action; sweeps build its env with them, a
    clashing --env-kwargs is refused, and @KEY=VALUE adds kwargs to any controller."""
    from tuning.controllers import controller_env_kwargs, split_spec
    from tuning.evaluate import with_controller_kwargs

    assert split_spec("hand-tuned@nmpc=finite_feet_timing,adjust_timing=true") == (
        "hand-tuned", {"nmpc": "finite_feet_timing", "adjust_timing": True})
    with pytest.raises(ConfigError, match="push_force_range"):
        split_spec("hand-tuned@push_force_range=[0,1]")
    (tmp_path / "policy.zip").write_bytes(b"")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"env_kwargs": {
        "nmpc": "finite_feet_timing", "adjust_timing": True, "push_force_range": [80.0, 320.0]}}))
    policy = str(tmp_path / "policy.zip")
    assert controller_env_kwargs(policy, "ipf_env/IPFPush-v0") == {"nmpc": "finite_feet_timing", "adjust_timing": True}
    spec = SweepSpec("ipf_env/IPFPush-v0", (0.0,), 1, 1, seed=0, env_kwargs=(("walking", False),))
    merged = dict(with_controller_kwargs(spec, policy).env_kwargs)
    assert merged == {"walking": False, "nmpc": "finite_feet_timing", "adjust_timing": True}
    clash = SweepSpec("ipf_env/IPFPush-v0", (0.0,), 1, 1, seed=0, env_kwargs=(("nmpc", "finite_feet"),))
    with pytest.raises(ConfigError, match="nmpc = 'finite_feet'"):
        with_controller_kwargs(clash, policy)
    # the spec with its kwargs runs: hand-tuned with the timing action at 0 in a 6-action env
    timed = with_controller_kwargs(SweepSpec("ipf_env/IPFPush-v0", (50.0,), 1, 1, seed=0),
                                   "hand-tuned@nmpc=finite_feet_timing,adjust_timing=true")
    assert run_sweep(timed, "hand-tuned@nmpc=finite_feet_timing,adjust_timing=true", workers=1,
                     progress=False).all()


def test_every_shipped_training_config_is_valid():
    """Each configs/tuning/*.yaml parses, and an init_policy it names is shipped or is the output
    of another shipped config (runs/tuning/<name>/policy.zip)."""
    from tuning.config import CONFIG_DIR, load_train_config

    configs = {p.stem: load_train_config(p) for p in sorted(CONFIG_DIR.glob("*.yaml"))}
    assert {"ppo", "ppo_coman_timing", "ppo_coman_timing_finetune"} <= set(configs)
    names = {c.name for c in configs.values()}
    for stem, cfg in configs.items():
        if cfg.init_policy:
            p = Path(cfg.init_policy)
            made_by = p.parts[:2] == ("runs", "tuning") and p.parent.name in names
            assert (ROOT / p).exists() or made_by, (stem, cfg.init_policy)


def test_best_constant_searches_the_timing_action_too(tmp_path):
    """With adjust_timing the constant has one entry per action: the weight groups and the timing."""
    from tuning.best_constant import main as best_main

    out = tmp_path / "bc"
    kwargs = '{"nmpc": "finite_feet_timing", "adjust_timing": true, "episode_duration": 1.0}'
    assert best_main(["--env", "ipf_env/IPFPush-v0", "--env-kwargs", kwargs, "--trials", "2", "--episodes", "2",
                      "--workers", "1", "--out", str(out)]) == 0
    saved = json.loads((out / "constant.json").read_text())
    assert saved["groups"][-1] == "timing" and len(saved["action"]) == len(saved["groups"]) == 6
