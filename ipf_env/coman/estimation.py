"""The state the NMPC is given on the robot: the plan's prediction corrected by the measurement."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from nmpc import IPFState

if TYPE_CHECKING:
    from ipf_env.coman.simulation import ComanSimulation


def estimated_state(sim: ComanSimulation) -> IPFState:
    """The state the NMPC starts from: the last plan's prediction corrected by the measurement.

    ``x = x_pred + K (x_meas - x_pred)``. For small innovations ``K`` is
    ``tracking.state_feedback_gain``: with ``K = 1`` (raw measurement) the robot steps in
    place but diverges when walking, because the measured CoM velocity differs from the
    plan's by ~2.5 cm/s rms (limb oscillation, impacts: measured while stepping in
    place), a 5 mm DCM error that the LIP amplifies 39-fold over a 0.8 s step. A push is
    a large innovation: along each horizontal axis ``K`` rises linearly to 1 between a
    DCM innovation of ``innovation_low`` and ``innovation_high``, so the NMPC sees it at
    once. The authors' code used ``K = 0`` (open loop).
    """
    meas = sim.measured_state()
    tc = sim.tracking
    K0 = tc.state_feedback_gain
    plan = sim.plan
    if plan is None or K0 >= 1.0:
        return meas
    pos, vel, _ = plan.sample(sim.time - plan.time)
    dcm = np.abs((meas.com[:2] - pos[:2]) + (meas.com_vel[:2] - vel[:2]) / sim.omega)
    ramp = np.clip((dcm - tc.innovation_low) / max(tc.innovation_high - tc.innovation_low, 1e-9), 0.0, 1.0)
    K = np.array([K0, K0, K0])
    K[:2] = K0 + (1.0 - K0) * ramp
    Ka = K0 if tc.angle_feedback_gain is None else tc.angle_feedback_gain
    return IPFState(pos[:3] + K * (meas.com - pos[:3]), vel[:3] + K * (meas.com_vel - vel[:3]),
                    pos[3:] + Ka * (meas.angles - pos[3:]), vel[3:] + Ka * (meas.angle_rates - vel[3:]))
