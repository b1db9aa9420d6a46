"""The hip-authority bound quoted with the push table, checked by integrating eq. 1 in time."""

from __future__ import annotations

import math

from benchmarks.coman_push_table import hip_authority, largest_recovered
from nmpc import load_nmpc_config


def captured(force: float, I: float, m: float, h: float, theta_max: float, tau_max: float,
             push: float = 0.1) -> bool:
    """Linearised IPF (eq. 1), CoP held at the toe: c'' = omega^2 (c - p) + F / m - I theta'' / (m h).

    The CoM starts over the toe at rest; a push ``force`` acts for ``push`` s; the flywheel runs
    the fastest rest-to-rest manoeuvre to theta_max at once (+tau_max, then -tau_max). Captured
    if the CoM turns back before it is 0.5 m past the toe within 3 s (semi-implicit Euler, 10 us).
    """
    w2 = 9.81 / h
    t1 = math.sqrt(theta_max * I / tau_max)
    x = v = 0.0
    dt = 1e-5
    for k in range(int(3.0 / dt)):
        t = k * dt
        tau = tau_max if t < t1 else (-tau_max if t < 2 * t1 else 0.0)
        a = w2 * x + (force / m if t < push else 0.0) - tau / (m * h)
        v += a * dt
        x += v * dt
        if v < 0.0 and t > max(2 * t1, push):
            return True
        if x > 0.5:
            return False
    return False


def test_hip_authority_bounds_the_time_integration():
    """The largest push the flywheel alone absorbs lies below the quoted bound, within 20 % of it."""
    cfg = load_nmpc_config("ablation_ankle_hip")
    b = hip_authority("ablation_ankle_hip")
    m, h, I = cfg.model.mass, cfg.model.com_height, cfg.model.inertia_y
    tau_max = max(abs(cfg.limits.torque_y.low), abs(cfg.limits.torque_y.high))
    assert b["dcm_m"] == I * b["pitch_max_rad"] / (m * h)
    lo, hi = 0.0, 20.0
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if captured(mid, I, m, h, b["pitch_max_rad"], tau_max) else (lo, mid)
    assert 0.8 * b["force_N"] <= lo <= b["force_N"] * 1.001


def test_largest_recovered_needs_every_smaller_force():
    assert largest_recovered({5.0: True, 10.0: True, 15.0: False, 20.0: True}) == 10.0
    assert largest_recovered({5.0: False, 10.0: True}) == 0.0
