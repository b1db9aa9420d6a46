"""Gymnasium environments: API checks, determinism, equivalence with the scenario runner, soak, SB3."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from ipf_env.core.pushes import Push
from ipf_env.envs.push_recovery import PushEnvConfig
from nmpc.exceptions import ConfigError

FAST_IDS = ["ipf_env/IPFPush-v0", "ipf_env/IPFPushPointFeet-v0", "ipf_env/ComanPush-v0"]


@pytest.mark.parametrize("env_id", FAST_IDS)
def test_gymnasium_check_env(env_id):
    """Gymnasium's env checker passes without any warning."""
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", FAST_IDS)
def test_sb3_check_env(env_id):
    """Stable-Baselines3's env checker passes without any warning."""
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, warn=True)


def test_make_without_import():
    """The module:id form imports ipf_env itself."""
    env = gym.make("ipf_env:ipf_env/IPFPush-v0")
    assert env.unwrapped.dt == pytest.approx(0.05)
    assert env.spec.max_episode_steps is None  # the env truncates itself (test_episode_length_follows_the_config)


def test_episode_length_follows_the_config():
    """Truncation after episode_duration in simulated time, whatever the replan period: 120 steps
    of 0.05 s, 240 of 0.025 s, 180 of 0.05 s for 9 s (a registered TimeLimit of 120 steps used to end
    the last two at 3 s and 6 s)."""
    for kwargs, steps in (({}, 120), ({"replan_period": 0.025}, 240), ({"episode_duration": 9.0}, 180)):
        env = gym.make("ipf_env/IPFPush-v0", push_force_range=(0.0, 0.0), **kwargs)
        env.reset(seed=0)
        n, done = 0, False
        while not done:
            _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
            n += 1
            done = term or trunc
        assert (n, trunc, term) == (steps, True, False)
        assert info["time"] == pytest.approx(kwargs.get("episode_duration", 6.0))


def run_episode(env, seed: int, actions: np.ndarray):
    obs, info = env.reset(seed=seed)
    traj, pushes = [obs], info["pushes"]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        traj.append(np.append(obs, r))
        if term or trunc:
            break
    return np.concatenate(traj), pushes, info


@pytest.mark.parametrize("env_id", FAST_IDS)
def test_reset_seed_reproduces_episode(env_id):
    """Two fresh instances, reset(seed=7), the same actions: identical observations, rewards and
    pushes over the whole episode, through its (randomly drawn) push; and the same instance
    again after another episode. Another seed draws another push."""
    # onsets early enough that the episode reaches the push (the point-foot IPF with Table II
    # falls by itself at about 2.2 s; the robot's clock starts at 1.2 s, after its weight shift)
    onsets = (0.6, 1.0) if "PointFeet" in env_id else (1.5, 2.0)
    a, b = gym.make(env_id, push_onset_range=onsets), gym.make(env_id, push_onset_range=onsets)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, size=(120, a.action_space.shape[0])).astype(np.float32)
    first = run_episode(a, 7, actions)
    (push,) = first[1]
    assert first[2]["time"] > push["time"] + push["duration"]  # the episode went through the push
    assert np.linalg.norm(push["force"]) > 0
    other = run_episode(a, 8, actions)
    assert other[1] != first[1]
    for again in (run_episode(b, 7, actions), run_episode(a, 7, actions)):
        np.testing.assert_array_equal(again[0], first[0])
        assert again[1] == first[1]


def test_reward_terms_are_recomputed_from_the_state():
    """Each reward term recomputed from the plant state, the action and the documented rule, with
    distinct weights so that a term computed with the wrong weight or quantity shows; the terms
    sum to the reward, the falling step included."""
    weights = dict(alive_bonus=1.3, velocity_weight=0.7, upright_weight=2.1, action_weight=0.37, fall_penalty=55.0)
    env = gym.make("ipf_env/IPFPush-v0", walking=True, step_length=0.15, step_duration=0.8,
                   pushes=[{"time": 1.5, "duration": 0.2, "force": [0.0, 500.0, 0.0]}], **weights)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    rng = np.random.default_rng(2)
    v_ref = np.array([0.15 / 0.8, 0.0])
    for _ in range(120):
        a = rng.uniform(-0.5, 0.5, 5).astype(np.float32)
        _, r, term, trunc, info = env.step(a)
        st = sim.plant_state()
        off = st.com - sim.support
        fell = bool(np.hypot(off[0], off[1]) > 0.35 or off[2] < 0.25 or not np.all(np.isfinite(st.com)))
        expected = {
            "alive": 0.0 if fell else 1.3,
            "velocity": -0.7 * float(np.sum((st.com_vel[:2] - v_ref) ** 2)),
            "upright": -2.1 * float(np.sum(st.angles ** 2)),
            "action": -0.37 * float(np.mean(a.astype(float) ** 2)),
            "fall": -55.0 if fell else 0.0,
        }
        for k, v in expected.items():
            assert info[f"reward_{k}"] == pytest.approx(v, rel=1e-9, abs=1e-12), k
        assert r == pytest.approx(sum(expected.values()), rel=1e-12)
        assert info["fallen"] == fell == term
        if term or trunc:
            break
    assert term and not info["is_success"] and info["reward_fall"] == -55.0
    assert expected["velocity"] < 0 and expected["upright"] < 0
    assert "solve_time_ms" in info


@pytest.mark.parametrize("env_id,plant", [("ipf_env/IPFPush-v0", "ipf"), ("ipf_env/ComanPush-v0", "coman")])
def test_action_zero_is_the_scenario_runner(env_id, plant):
    """Action 0 reproduces the scenario runner (hand-tuned Table II) for the same pushes."""
    from ipf_env.scenarios.runner import run_scenario

    push = {"time": 1.9, "duration": 0.1, "force": [90.0, 40.0, 0.0]}
    env = gym.make(env_id, pushes=[push])
    env.reset(seed=0)
    coms, times = [], []
    for _ in range(60):
        _, _, term, trunc, info = env.step(np.zeros(5, np.float32))
        coms.append(env.unwrapped.sim.plant_state().com.copy())
        times.append(info["time"])
        if term or trunc:
            break
    scenario = PushEnvConfig(plant=plant).scenario(duration=times[-1]).model_copy(update={"pushes": (Push(**push),)})
    result = run_scenario(scenario)
    t = result.trajectory["t"]
    for when, com in zip(times, coms):
        i = int(np.argmin(np.abs(t - when)))
        assert abs(t[i] - when) < 1e-9
        np.testing.assert_allclose(result.trajectory["com"][i], com, atol=1e-9)
    assert result.summary["fell"] == info["fallen"]


@pytest.mark.slow
@pytest.mark.parametrize("env_id", FAST_IDS)
def test_soak_random_and_extreme_actions(env_id):
    """2,000 steps of random and extreme actions: no exception, no NaN, episodes end cleanly."""
    env = gym.make(env_id)
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=3)
    n_episodes = 0
    for k in range(2000):
        if k % 3 == 0:
            a = rng.choice([-1.0, 1.0], size=env.action_space.shape).astype(np.float32)
        else:
            a = rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        assert env.observation_space.contains(obs)
        if term or trunc:
            n_episodes += 1
            obs, _ = env.reset()
    assert n_episodes >= 5


@pytest.mark.slow
@pytest.mark.parametrize("env_id", FAST_IDS)
def test_ppo_smoke(env_id):
    """SB3 PPO collects 256 steps on the environment and updates its policy from them."""
    import torch
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", gym.make(env_id), n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu")
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=256)
    assert model.num_timesteps == 256
    assert any(not torch.equal(a, b) for a, b in zip(before, model.policy.parameters()))  # it did update


@pytest.mark.slow
def test_vector_envs():
    """gym.make_vec and SB3's SubprocVecEnv both run the environment."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = gym.make_vec("ipf_env/IPFPush-v0", num_envs=2, vectorization_mode="sync")
    venv.reset(seed=0)
    venv.step(np.zeros((2, 5), np.float32))
    venv.close()
    # subprocesses start fresh: the "module:id" form makes them import ipf_env
    sb = make_vec_env("ipf_env:ipf_env/IPFPush-v0", n_envs=2, vec_env_cls=SubprocVecEnv, seed=0)
    sb.reset()
    obs, r, done, info = sb.step(np.zeros((2, 5), np.float32))
    assert obs.shape == (2, 25)
    sb.close()


@pytest.mark.parametrize("kwargs,fragment", [
    ({"log_range": -1.0}, "log_range"),
    ({"adjusted_weights": ["alpha_cx", "nope"]}, "adjusted_weights"),
    ({"push_force_range": (100.0, 10.0)}, "push_force_range"),
    ({"feet": "hoof"}, "feet"),
    ({"plant": "coman"}, "plant"),
    ({"plant": "ipf_ideal", "_id": "ipf_env/ComanPush-v0"}, "plant"),
    ({"pushes": [{"time": 1.0, "force": [1.0, 0.0, 0.0]}]}, "pushes.0.duration"),
    ({"replan_speed": 3}, "replan_speed"),
    ({"tracking": {"lift": 0.03}}, "tracking"),
])
def test_bad_kwargs_name_the_field(kwargs, fragment):
    """Every kwarg is validated; the error names it."""
    env_id = kwargs.pop("_id", "ipf_env/IPFPush-v0")
    with pytest.raises(ConfigError, match=fragment):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize("tracking,path,allowed", [
    ({"settle_fractoin": 0.1}, "tracking.settle_fractoin", "settle_fraction"),
    ({"wbc": {"w_coop": 3.0}}, "tracking.wbc.w_coop", "w_cop"),
    ({"settle_fraction": 0.7}, "tracking.settle_fraction", None),
])
def test_a_bad_nested_option_fails_at_make_naming_its_path(tracking, path, allowed):
    """A mistyped or out-of-range nested option fails when the env's kwargs are parsed (before any
    simulation is built), naming the kwarg path and, for an unknown key, the names allowed there."""
    with pytest.raises(ConfigError) as e:
        gym.make("ipf_env/ComanPush-v0", tracking=tracking)
    message = str(e.value)
    assert "environment kwargs" in message and path in message and "push_env" not in message
    if allowed:
        assert allowed in message.split("allowed:")[1]


def test_point_feet_robot_settings_are_the_shipped_scenario_s():
    """One source: the point-foot robot env takes the shipped passage scenario's NMPC overrides and
    tracking options; a user's tracking option goes on top of them, nested ones included."""
    from ipf_env.core.scenario import load_scenario

    shipped = load_scenario("coman_passage_point_feet")
    sc = PushEnvConfig(plant="coman", feet="point").scenario()
    assert sc.nmpc_overrides == shipped.nmpc_overrides and sc.tracking == shipped.tracking
    mine = PushEnvConfig(plant="coman", feet="point", tracking={"wbc": {"w_cop": 3.0}}).scenario().tracking
    assert mine.wbc.w_cop == 3.0 and mine.wbc.period == shipped.tracking.wbc.period == 0.004


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["ipf_env/IPFPush-v0", "ipf_env/ComanPush-v0"])
def test_rgb_render_and_record_video(tmp_path, env_id):
    """render_mode='rgb_array' returns frames, and Gymnasium's RecordVideo writes an MP4."""
    from gymnasium.wrappers import RecordVideo

    env = gym.make(env_id, render_mode="rgb_array", render_width=320, render_height=240)
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    for _ in range(10):
        env.step(np.zeros(5, np.float32))
    env.close()
    assert list((tmp_path / "videos").glob("*.mp4"))


def test_weight_groups():
    """The action maps to Table II x 10^(a log_range) on its group; 'all' adjusts 18 weights."""
    env = gym.make("ipf_env/IPFPush-v0", log_range=2.0)
    w = env.unwrapped.weights_for(np.array([0.5, 0, 0, 0, -1.0]))
    base = env.unwrapped.sim.controller.config.weights
    assert w.alpha_cx == pytest.approx(10 * 1e4) and w.alpha_cy == pytest.approx(10 * 5e3)
    assert w.lambda_xi == pytest.approx(5e8 / 100) and w.delta_dx == base.delta_dx
    assert gym.make("ipf_env/IPFPush-v0", adjusted_weights="all").action_space.shape == (18,)


def test_observation_maps_non_finite_values_into_the_box():
    """A non-finite measurement (a diverging fall) is observed as 0 (NaN) or the bound (+-inf), and
    every observation lies in the observation space."""
    from types import SimpleNamespace

    from ipf_env.envs.push_recovery import OBS_BOUND

    env = gym.make("ipf_env/IPFPush-v0")
    env.reset(seed=0)
    st = SimpleNamespace(com=np.array([np.nan, np.inf, 0.8]), com_vel=np.array([-np.inf, 0.0, 0.0]),
                         angles=np.array([1e9, 0.0]), angle_rates=np.zeros(2))
    obs = env.unwrapped._observation(st)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert obs[0] == 0.0 and obs[1] == np.float32(OBS_BOUND) and obs[3] == np.float32(-OBS_BOUND)
    # the DCM entries: x is NaN (0), y inf (the bound); roll angle 1e9 clipped to the bound
    assert obs[6] == 0.0 and obs[7] == np.float32(OBS_BOUND) and obs[10] == np.float32(OBS_BOUND)
    env.close()
