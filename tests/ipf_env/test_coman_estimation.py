"""The robot's state estimate (ipf_env/coman/estimation.py) against its formula written out:
``x = x_pred + K (x_meas - x_pred)`` with the horizontal gains ramped by the DCM innovation."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ipf_env.coman.estimation import estimated_state
from nmpc import IPFState


class _Prediction:
    """A plan's prediction at the estimate's time: fixed positions and velocities of the 5 channels."""

    time = 0.0

    def __init__(self, pos, vel):
        self._pv = (pos, vel, np.zeros(5))

    def sample(self, elapsed):
        return self._pv


def _sim(meas, pos, vel, K0=0.3, Ka=None, low=0.01, high=0.05, omega=3.7):
    """The estimator's inputs: the measurement, the plan, the time, omega, the tracking options."""
    tracking = SimpleNamespace(state_feedback_gain=K0, angle_feedback_gain=Ka, innovation_low=low,
                               innovation_high=high)
    return meas, _Prediction(pos, vel), 0.4, omega, tracking


@pytest.mark.parametrize("innovation", [0.0, 0.02, 0.03, 0.2])
def test_gain_ramps_with_the_dcm_innovation(innovation, rng):
    pos, vel = rng.normal(0, 0.1, 5), rng.normal(0, 0.1, 5)
    omega, K0, low, high = 3.7, 0.3, 0.01, 0.05
    # the measurement's DCM differs from the prediction's by `innovation` along x, none along y
    com = pos[:3] + np.array([innovation, 0.0, 0.004])
    meas = IPFState(com, vel[:3].copy(), pos[3:] + 0.01, vel[3:] - 0.02)
    est = estimated_state(*_sim(meas, pos, vel, K0, None, low, high, omega))
    Kx = K0 + (1 - K0) * min(max((innovation - low) / (high - low), 0.0), 1.0)
    np.testing.assert_allclose(est.com, pos[:3] + np.array([Kx, K0, K0]) * (com - pos[:3]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(est.com_vel, vel[:3], atol=1e-15)
    np.testing.assert_allclose(est.angles, pos[3:] + K0 * 0.01, atol=1e-15)
    np.testing.assert_allclose(est.angle_rates, vel[3:] - K0 * 0.02, atol=1e-15)


def test_angle_gain_and_raw_measurement(rng):
    pos, vel = rng.normal(0, 0.1, 5), rng.normal(0, 0.1, 5)
    meas = IPFState(pos[:3] + 0.001, vel[:3] + 0.002, pos[3:] + 0.01, vel[3:] + 0.03)
    est = estimated_state(*_sim(meas, pos, vel, K0=0.3, Ka=0.8))
    np.testing.assert_allclose(est.angles, pos[3:] + 0.8 * 0.01, atol=1e-15)
    np.testing.assert_allclose(est.angle_rates, vel[3:] + 0.8 * 0.03, atol=1e-15)
    assert estimated_state(*_sim(meas, pos, vel, K0=1.0)) is meas  # K = 1: the measurement itself
