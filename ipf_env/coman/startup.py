"""How a COMAN run starts: a double-support weight shift, or a push-off into motion.

The robot stands in the ``home`` keyframe. With the position servos it shifts its weight onto
the first stance foot (``tracking.weight_shift_duration``, 1.2 s by default), ending at the
gait's initial DCM offset; the torque-level QP starts stepping at once instead, with the CoM
velocity that puts the DCM on that offset (``tracking.start_moving``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ipf_env.coman.loop import RobotLoop
from ipf_env.coman.model import OTHER
from ipf_env.coman.tracking import min_jerk
from ipf_env.core.pushes import force_at
from nmpc.gait import periodic_initial_state


def weight_shift(sim: RobotLoop, n_ticks: int) -> None:
    """Double support: move the CoM from the home posture to the gait's initial DCM at rest."""
    d = sim.data
    cfg = sim.controller.config
    com0 = d.subtree_com[sim.ix.root_body].copy()
    target, _ = periodic_initial_state(sim.gait, sim.omega, sim.support, cfg.model.com_height)
    q_prev = sim.tracker.q_target.copy()
    for k in range(0, n_ticks, sim.ik_ticks):
        s = (k + sim.ik_ticks) / n_ticks
        com = min_jerk(com0, target, s)
        q_next = sim.tracker.solve(com, np.zeros(2), sim.ankle_target).copy()
        force = force_at(sim.pushes, sim.time)
        share = 0.5 + 0.5 * min(s, 1.0)  # load moves onto the stance foot
        weight = np.array([0.0, 0.0, sim.tracker.mass * sim.tracker.gravity])
        stance = sim.stance_side(0)
        sim.tracker.feedforward({
            stance: (share * weight, sim.sole_point(stance)),
            OTHER[stance]: ((1.0 - share) * weight, sim.sole_point(OTHER[stance])),
        })
        sim.integrate(q_prev, q_next, min(sim.ik_ticks, n_ticks - k), force)
        q_prev = q_next
        if sim.fell:
            return


def start_moving(sim: RobotLoop) -> None:
    """Give the robot, as it stands, the CoM velocity ``omega (b0 - c)`` that puts its DCM on the
    gait's initial offset ``b0`` (the stance feet stay still; joint velocities by differencing the IK)."""
    m, d = sim.model, sim.data
    c0 = d.subtree_com[sim.ix.root_body].copy()
    b0, _ = periodic_initial_state(sim.gait, sim.omega, sim.support, sim.controller.config.model.com_height)
    v = np.zeros(3)
    v[:2] = sim.omega * (b0[:2] - c0[:2])
    eps = 1e-4
    tr = sim.tracker
    for _ in range(3):
        qa = tr.solve(c0, np.zeros(2), sim.ankle_target).copy()
    for _ in range(3):
        qb = tr.solve(c0 + v * eps, np.zeros(2), sim.ankle_target).copy()
    mujoco.mj_differentiatePos(m, d.qvel, eps, qa, qb)
    tr.q_target[:] = d.qpos
    tr.com_offset = tr.com_minus_pelvis(d.qpos)
    mujoco.mj_forward(m, d)
