"""The plan's references for one IK period of the robot: the swing foot's trajectory, the
whole-body IK solution and (servo tracker) the feed-forward leg torques (docs/coman.md)."""

from __future__ import annotations

import numpy as np

from ipf_env.coman.ik import roll_pitch
from ipf_env.coman.loop import RobotLoop
from ipf_env.coman.model import OTHER
from ipf_env.coman.tracking import quintic_step_xy, swing_height


def joint_targets(sim: RobotLoop, t: float, dt: float) -> np.ndarray:
    """IK solution for the references at gait time ``t`` (swing foot advanced by ``dt``)."""
    plan = sim.plan
    elapsed = t + sim.shift_ticks * sim.h - plan.time
    pos, _, _ = plan.sample(elapsed)
    tc = sim.tracking
    T = sim.clock.duration
    phase = sim.clock.phase(t, sim.step_index)
    stance = sim.stance_side(sim.step_index)
    swing = OTHER[stance]
    target = plan.footholds[0]
    if sim.contact_landing:
        if phase > tc.hold_fraction:
            gen = sim.swing_gen
            if not sim.lifted:  # lift-off: the swing starts from the measured foot
                gen.start(sim.time, sim.data.site_xpos[sim.ix.ankle_site[swing]])
                sim.lifted = True
            foothold = np.array([target[0], target[1], float(target[2]) + sim.ix.ankle_to_sole])
            gen.plan(sim.time, sim.step_end, foothold)
            sim.ankle_target[swing] = gen.sample(sim.time + dt)[0]
    elif phase > tc.hold_fraction:
        swing_T = (1.0 - tc.hold_fraction) * T
        psi = (phase - tc.hold_fraction) / (1.0 - tc.hold_fraction)
        remaining_xy = max((1.0 - tc.settle_fraction) * swing_T - psi * swing_T + dt, 0.0)
        sw = sim.swing
        quintic_step_xy(sw.pos, sw.vel, sw.acc, target, remaining_xy, dt)
        z0 = sw.start[2]
        z1 = float(target[2]) + sim.ix.ankle_to_sole - tc.touchdown_depth
        z = swing_height(min(psi / tc.swing_land_fraction, 1.0), z0, z1, tc.lift)
        sim.ankle_target[swing] = np.array([sw.pos[0], sw.pos[1], z])
    com_target = pos[:3]
    if tc.com_feedback > 0.0:
        com_target = com_target + tc.com_feedback * dt * (pos[:3] - sim.data.subtree_com[sim.ix.root_body])
    q = sim.tracker.solve(com_target, pos[3:], sim.ankle_target)
    if tc.controller == "servo":  # the whole-body QP computes its own torques
        # the planned ground reaction force m (cdd + g), at the planned CoP, on the stance foot
        k = plan.interval(elapsed)
        F = sim.tracker.mass * (plan.com_acc[k] + np.array([0.0, 0.0, sim.tracker.gravity]))
        cop = np.array([plan.cop[k, 0], plan.cop[k, 1], sim.support[2]])
        sim.tracker.feedforward({stance: (F, cop)})
    if tc.torso_feedback > 0.0:
        # on a point contact the ankle is passive: the torso's world angle (the NMPC's flywheel)
        # is set by the stance hip alone, so that loop is closed in the world frame
        roll, pitch = roll_pitch(sim.data.xmat[sim.ix.torso_body].reshape(3, 3))
        leg = sim.ix.qpos_leg[stance]  # HipSag, HipLat, HipYaw, KneeSag, AnkLat, AnkSag
        q[leg[0]] += tc.torso_feedback * (pitch - pos[4])
        q[leg[1]] += tc.torso_feedback * (roll - pos[3])
    return q
