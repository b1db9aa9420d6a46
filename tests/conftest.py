"""Shared fixtures."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from nmpc import NMPC, GaitConfig, IPFState, load_nmpc_config
from nmpc.gait import periodic_initial_state


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def finite_config():
    return load_nmpc_config("finite_feet")


@pytest.fixture
def walking_gait() -> GaitConfig:
    return GaitConfig(step_duration=0.8, step_length=0.15, step_width=0.145, step_heights=(0.0, 0.05, 0.10))


def initial_state(config, gait, support=(0.0, 0.0725, 0.0)) -> tuple[IPFState, np.ndarray]:
    support = np.array(support)
    com, vel = periodic_initial_state(gait, config.model.omega, support, config.model.com_height)
    return IPFState(com, vel, np.zeros(2), np.zeros(2)), support


def problem_at(config, gait, time_in_gait=0.3, state=None):
    """An MPCProblem of a walking gait (built through the controller's own path)."""
    from nmpc.mpc_problem import build_problem

    ctl = NMPC(config, gait)
    st, support = initial_state(config, gait)
    state = state or st
    gs = ctl.gait_state(time_in_gait, support, 0)
    structure, _ = ctl._structure(gs)
    return ctl, build_problem(config, gait, structure, ctl.H, ctl.pred, state, gs, None, None, ctl.replan_period)
