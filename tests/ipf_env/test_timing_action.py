"""The envs' ``adjust_timing`` action: u = 0 is the configured NMPC, u < 0 caps the step at
``T + u (T - min_duration)``, u > 0 raises the slack that triggers a shorter step."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import ipf_env  # noqa: F401
from nmpc.exceptions import ConfigError

PUSH = {"time": 2.3, "duration": 0.1, "force": [0.0, 200.0, 0.0]}  # the adaptive NMPC shortens a step


def _episode(kwargs: dict, u: float | None, env_id: str = "ipf_env/IPFPush-v0", push=PUSH):
    """Observations, and each finished step's duration (from the step index changes), s."""
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=0, options={"pushes": [push]})
    a = np.zeros(env.action_space.shape, np.float32)
    if u is not None:
        a[-1] = u
    observations, starts = [obs], [0.0]
    index = 0
    while True:
        obs, _, term, trunc, info = env.step(a)
        observations.append(obs)
        if info["step_index"] != index:
            index = info["step_index"]
            starts.append(env.unwrapped.sim.clock.start * env.unwrapped.sim.clock.h)
        if term or trunc:
            break
    return np.array(observations), np.diff(starts), info


TIMING = {"nmpc": "finite_feet_timing"}


def test_adjust_timing_needs_an_adaptive_nmpc():
    with pytest.raises(ConfigError, match="adjust_timing"):
        gym.make("ipf_env/IPFPush-v0", adjust_timing=True)


def test_timing_action_zero_is_the_configured_nmpc():
    base, d_base, _ = _episode(TIMING, None)
    adj, d_adj, _ = _episode({**TIMING, "adjust_timing": True}, 0.0)
    assert d_base.min() < 0.79  # this push does shorten a step
    # 14 state entries, then the actions (5 weight groups, then the timing one): drop that entry
    keep = [i for i in range(adj.shape[1]) if i != 14 + 5]
    np.testing.assert_array_equal(adj[:, keep], base)
    np.testing.assert_array_equal(d_adj, d_base)


@pytest.mark.parametrize("u", [-1.0, -0.5, -0.25])
def test_negative_timing_action_caps_every_step_at_the_closed_form(u):
    T, t_min = 0.8, 0.2  # finite_feet_timing on IPFPush-v0
    _, durations, info = _episode({**TIMING, "adjust_timing": True}, u, push={**PUSH, "force": [0.0, 0.0, 0.0]})
    cap = T + u * (T - t_min)
    assert not info["fallen"]
    assert len(durations) >= 5
    # every step ends at the cap (the clock runs on 1 ms physics ticks)
    np.testing.assert_allclose(durations, cap, atol=1e-3)


def test_positive_timing_action_suppresses_the_shortening():
    push = {**PUSH, "force": [0.0, 120.0, 0.0]}  # recovered by either timing; the adaptive NMPC shortens
    _, d_adaptive, _ = _episode({**TIMING, "adjust_timing": True}, 0.0, push=push)
    assert d_adaptive.min() < 0.5
    fixed, d_fixed, _ = _episode({}, None, push=push)
    adj, d_adj, info = _episode({**TIMING, "adjust_timing": True}, 1.0, push=push)
    np.testing.assert_allclose(d_adj, 0.8, atol=1e-9)  # every step keeps T: trigger 1 mm x 10^4 = 10 m
    assert len(d_adj) == len(d_fixed) and not info["fallen"]
    # the fixed-timing motion, up to the rounding of the remaining time (ticks here, t mod T there)
    np.testing.assert_allclose(adj[:, :3], fixed[:, :3], atol=1e-3)


@pytest.mark.parametrize("env_id", ["ipf_env/IPFPush-v0", "ipf_env/ComanPush-v0"])
def test_checkers_pass_with_the_timing_action(env_id):
    """Gymnasium's and Stable-Baselines3's env checkers pass without a warning (determinism of a
    seed included), with the extra action and observation entries."""
    import warnings

    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make(env_id, **TIMING, adjust_timing=True)
    assert env.action_space.shape == (6,) and env.unwrapped.config.action_names[-1] == "timing"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check(env.unwrapped, skip_render_check=True)
        sb3_check(env.unwrapped, warn=True)
