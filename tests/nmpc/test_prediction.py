"""Prediction matrices (eq. 3) against direct recursion of eq. 2."""

from __future__ import annotations

import numpy as np
import pytest

from nmpc.prediction import PredictionMatrices


def recurse(x0: float, v0: float, u: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = np.array([0.5 * dt * dt, dt])
    s = np.array([x0, v0])
    pos, vel = [], []
    for ui in u:
        s = A @ s + B * ui
        pos.append(s[0])
        vel.append(s[1])
    return np.array(pos), np.array(vel)


@pytest.mark.parametrize("dt,n", [(0.1, 10), (0.05, 7), (0.2, 3)])
def test_matrices_match_recursion(rng, dt, n):
    """P_ps xhat + P_pu u equals the recursion of eq. 2, and so do the velocities."""
    pred = PredictionMatrices.build(dt, n)
    for _ in range(5):
        x0, v0 = rng.normal(size=2)
        u = rng.normal(size=n) * 3
        pos, vel = recurse(x0, v0, u, dt)
        np.testing.assert_allclose(pred.P_ps @ [x0, v0] + pred.P_pu @ u, pos, atol=1e-12)
        np.testing.assert_allclose(pred.P_vs @ [x0, v0] + pred.P_vu @ u, vel, atol=1e-12)
        start = np.concatenate([[x0], pos[:-1]])
        np.testing.assert_allclose(pred.S_ps @ [x0, v0] + pred.S_pu @ u, start, atol=1e-12)


def test_rows_at_time_match_fine_integration(rng):
    """State at an arbitrary time inside the horizon matches a fine explicit integration."""
    dt, n = 0.1, 10
    pred = PredictionMatrices.build(dt, n)
    x0, v0 = 0.3, -0.2
    u = rng.normal(size=n)
    for t in (0.0, 0.03, 0.1, 0.37, 0.8, 0.95, 1.0):
        ps, pu, vs, vu = pred.rows_at_time(t)
        h = 1e-5
        x, v = x0, v0
        for k in range(int(round(t / h))):
            a = u[min(int((k * h + 0.5 * h) / dt), n - 1)]
            x += v * h + 0.5 * a * h * h
            v += a * h
        assert ps @ [x0, v0] + pu @ u == pytest.approx(x, abs=1e-8)
        assert vs @ [x0, v0] + vu @ u == pytest.approx(v, abs=1e-8)
