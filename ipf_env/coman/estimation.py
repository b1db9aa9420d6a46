"""The state the NMPC is given on the robot: the plan's prediction corrected by the measurement."""

from __future__ import annotations

import numpy as np
from numba import njit

from ipf_env.core.tracking_config import TrackingConfig
from nmpc import IPFState, Plan


def estimated_state(meas: IPFState, plan: Plan | None, time: float, omega: float, tc: TrackingConfig) -> IPFState:
    """The state the NMPC starts from: the last plan's prediction (``plan`` at ``time``, s) corrected
    by the measurement ``meas``; ``omega`` the LIP's natural frequency, 1/s.

    ``x = x_pred + K (x_meas - x_pred)``. For small innovations ``K`` is
    ``tracking.state_feedback_gain``: with ``K = 1`` (raw measurement) the robot steps in
    place but diverges when walking, because the measured CoM velocity differs from the
    plan's by ~2.5 cm/s rms (limb oscillation, impacts: measured while stepping in
    place), a 5 mm DCM error that the LIP amplifies 39-fold over a 0.8 s step. A push is
    a large innovation: along each horizontal axis ``K`` rises linearly to 1 between a
    DCM innovation of ``innovation_low`` and ``innovation_high``, so the NMPC sees it at
    once. The authors' code used ``K = 0`` (open loop).
    """
    K0 = tc.state_feedback_gain
    if plan is None or K0 >= 1.0:
        return meas
    pos, vel, _ = plan.sample(time - plan.time)
    Ka = K0 if tc.angle_feedback_gain is None else tc.angle_feedback_gain
    return IPFState(*_corrected(meas.com, meas.com_vel, meas.angles, meas.angle_rates, pos, vel, omega, K0, Ka,
                                tc.innovation_low, tc.innovation_high))


@njit(cache=True, error_model="numpy")
def _corrected(com, com_vel, angles, rates, pos, vel, omega, K0, Ka, low, high):
    """``x_pred + K (x_meas - x_pred)`` per channel, ``K`` of the horizontal CoM channels ramped
    from ``K0`` to 1 by the DCM innovation between ``low`` and ``high`` (:func:`estimated_state`)."""
    K = np.array([K0, K0, K0])
    width = max(high - low, 1e-9)
    for a in range(2):
        dcm = abs((com[a] - pos[a]) + (com_vel[a] - vel[a]) / omega)
        ramp = min(max((dcm - low) / width, 0.0), 1.0)
        K[a] = K0 + (1.0 - K0) * ramp
    c, cv = np.empty(3), np.empty(3)
    for k in range(3):
        c[k] = pos[k] + K[k] * (com[k] - pos[k])
        cv[k] = vel[k] + K[k] * (com_vel[k] - vel[k])
    th, thd = np.empty(2), np.empty(2)
    for k in range(2):
        th[k] = pos[3 + k] + Ka * (angles[k] - pos[3 + k])
        thd[k] = vel[3 + k] + Ka * (rates[k] - vel[3 + k])
    return c, cv, th, thd
