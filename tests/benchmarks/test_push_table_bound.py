"""The hip-authority bound quoted with the push table, checked by integrating eq. 1 in time."""

from __future__ import annotations

import math

import pytest

from benchmarks.coman_push_table import hip_authority, largest_recovered
from nmpc import load_nmpc_config


def captured(e0: float, I: float, m: float, h: float, theta_max: float, tau_max: float) -> bool:
    """Linearised IPF (eq. 1, CoP held at the toe): c'' = omega^2 (c - p) - I theta'' / (m h).

    The flywheel runs the fastest rest-to-rest manoeuvre to theta_max (torque +tau_max, then
    -tau_max) at once; the pendulum starts with its DCM ``e0`` beyond the toe. Captured if the
    CoM turns back before it is 0.5 m past the toe within 3 s (semi-implicit Euler, 10 us).
    """
    g = 9.81
    w2 = g / h
    t1 = math.sqrt(theta_max * I / tau_max)  # accelerate for t1, decelerate for t1
    x, v = 0.0, e0 * math.sqrt(w2)  # CoM over the toe, DCM excess e0
    dt = 1e-5
    for k in range(int(3.0 / dt)):
        t = k * dt
        tau = tau_max if t < t1 else (-tau_max if t < 2 * t1 else 0.0)
        a = w2 * x - tau / (m * h)
        v += a * dt
        x += v * dt
        if v < 0.0 and t > 2 * t1:
            return True
        if x > 0.5:
            return False
    return False


def test_hip_authority_matches_time_integration():
    """The largest DCM excess the flywheel alone recovers is I theta_max / (m h) to first order (within 15 %, below it)."""
    cfg = load_nmpc_config("ablation_ankle_hip")
    b = hip_authority("ablation_ankle_hip")
    m, h, I = cfg.model.mass, cfg.model.com_height, cfg.model.inertia_y
    tau_max = max(abs(cfg.limits.torque_y.low), abs(cfg.limits.torque_y.high))
    lo, hi = 0.0, 0.02
    for _ in range(25):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if captured(mid, I, m, h, b["pitch_max_rad"], tau_max) else (lo, mid)
    # second order in the manoeuvre time 2 t1 (52 ms at 80 N m): (1 - exp(-omega t1))^2 / (omega t1)^2 ~ 0.88
    assert 0.85 * b["dcm_m"] <= lo <= b["dcm_m"] * 1.001
    # and the force equivalent of a 0.1 s push: the DCM jumps by F dt / (m omega)
    assert b["force_N"] == pytest.approx(b["dcm_m"] * m * cfg.model.omega / 0.1)


def test_largest_recovered_needs_every_smaller_force():
    assert largest_recovered({5.0: True, 10.0: True, 15.0: False, 20.0: True}) == 10.0
    assert largest_recovered({5.0: False, 10.0: True}) == 0.0
