"""How the robot realises the plan between two NMPC solves: two trackers behind one interface.

``tracking.controller`` picks one:

* ``servo`` (:class:`ServoTracker`): MuJoCo's position servos; their set points ramp linearly,
  over each IK period, to the whole-body IK solution (plus the feed-forward torques and the
  velocity lead of :class:`~ipf_env.coman.tracking.WholeBodyTracker`).
* ``wbc`` (:class:`QPTracker`): the torque-level whole-body QP (:mod:`ipf_env.coman.wbc`), one
  solve every ``tracking.wbc.period``, joint-level feedback about its predicted motion in between.

The simulation calls ``begin`` at the start of each IK period (``n`` physics steps towards the
joint targets ``q_next``) and ``before_step`` before each physics step (between ``mj_step1`` and
``mj_step2``: the kinematics and dynamics of the current state are in ``data``), and never
branches on which tracker runs.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ipf_env.coman.loop import RobotLoop
from ipf_env.coman.model import OTHER
from ipf_env.coman.qp_pieces import actuator_commands
from ipf_env.coman.wbc import WholeBodyQP
from ipf_env.core.protocol import ticks
from nmpc.exceptions import ConfigError


class Tracker(Protocol):
    name: str

    def reset(self) -> None:
        """Initial actuator commands of an episode (the model is in its keyframe)."""

    def begin(self, q_prev: np.ndarray, q_next: np.ndarray, n: int) -> None:
        """A new IK period: ``n`` physics steps from the joint targets ``q_prev`` to ``q_next``."""

    def before_step(self) -> None:
        """The actuator commands of the next physics step."""

    def contact_point(self, side: str) -> np.ndarray | None:
        """The measured contact point of a foot where the tracker needs it as the support (point
        feet under the QP), else None."""

    def summary(self) -> dict:
        """What the tracker adds to the run's summary."""


class ServoTracker:
    """Position servos with set points ramped linearly to the IK solution."""

    name = "servo"

    def __init__(self, sim: RobotLoop) -> None:
        self.sim = sim
        self._delta = np.zeros(sim.model.nu)

    def reset(self) -> None:
        self.sim.data.ctrl[:] = self.sim.home_ctrl

    def begin(self, q_prev: np.ndarray, q_next: np.ndarray, n: int) -> None:
        sim = self.sim
        m, d = sim.model, sim.data
        ctrl_next = d.ctrl.copy()
        qvel_ref = (q_next - q_prev) / (n * sim.h) if sim.tracking.velocity_lead else None
        sim.tracker.ctrl_from_qpos(q_next, ctrl_next, sim.tracker.tau_ff, qvel_ref)
        np.clip(ctrl_next, m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1], out=ctrl_next)
        self._delta = (ctrl_next - d.ctrl) / n

    def before_step(self) -> None:
        self.sim.data.ctrl += self._delta

    def contact_point(self, side: str) -> np.ndarray | None:
        return None

    def summary(self) -> dict:
        return {}


class QPTracker:
    """The torque-level whole-body QP, one solve per ``tracking.wbc.period``, with joint-level
    feedback in between.

    Each solve gives the joint torques ``tau`` and accelerations ``qdd``. Until the next solve the
    actuators apply ``tau + K_p (q_d - q) + K_d (qd_d - qd)`` with ``q_d, qd_d`` the motion the QP
    predicted (``q_0 + qd_0 t + qdd t^2 / 2``): the QP's torques exactly at the solve, joint-level
    feedback against the drift of held torques after it. ``K_p, K_d`` are the model's servo gains
    times ``tracking.wbc.joint_feedback`` (0: torques held). MuJoCo computes the feedback inside
    its step (the actuators become ``force = ctrl - K_p q - K_d qd``), so between solves a tick
    costs one vector update; with ``implicitfast`` the damping is integrated implicitly.
    """

    name = "wbc"

    def __init__(self, sim: RobotLoop) -> None:
        tc = sim.tracking
        if tc.weight_shift_duration != 0.0:
            raise ConfigError("tracking.controller = 'wbc' starts stepping at once: set "
                              f"tracking.weight_shift_duration to 0 (got {tc.weight_shift_duration})")
        self.sim = sim
        m = sim.model
        # the servo gains (read by the IK tracker already), scaled; the actuators become
        # force = ctrl + bias_1 q + bias_2 qd, clipped to their force range
        self.kp = m.actuator_gainprm[:, 0] * tc.wbc.joint_feedback
        self.kd = -m.actuator_biasprm[:, 2] * tc.wbc.joint_feedback
        m.actuator_gainprm[:, 0] = 1.0
        m.actuator_biasprm[:, :3] = np.column_stack([np.zeros(m.nu), -self.kp, -self.kd])
        m.actuator_ctrllimited[:] = 0
        # the QP computes with the controller's model (nominal when the simulated robot is randomized)
        self.qp = WholeBodyQP(sim.control_model, sim.ix, tc.wbc)
        self._measured = tc.wbc.contacts == "measured"
        self.period_ticks = ticks(tc.wbc.period or sim.h, sim.h, "tracking.wbc.period")
        # which foot each geom belongs to, as bits (L 1, R 2): a change of the feet on the ground
        # (touchdown, lift-off) triggers a solve before the period is over
        bits = np.zeros(m.ngeom, dtype=np.int64)
        for bit, side in ((1, "L"), (2, "R")):
            bits[sim.ix.foot_geoms[side]] = bit
        self._geom_bits = bits.tolist()  # a list: a per-tick loop over the few contacts beats NumPy here
        self._feet_down = -1
        self._tick_times = np.arange(self.period_ticks) * sim.h
        # ctrl of each tick until the next solve, c0 + c1 t + c2 t^2 (qp_pieces.actuator_commands)
        self._ctrl = np.zeros((self.period_ticks, m.nu))
        self._tau = np.zeros(m.nu)
        self._no_qdd = np.zeros(m.nu)
        self._solved_at = 0
        self._cop = np.zeros(3)
        self._zero3 = np.zeros(3)
        self._ctrl_of = None
        self._ctrl_view = None

    def reset(self) -> None:
        self.sim.data.ctrl[:] = 0.0
        self._feet_down = -1
        self._solved_at = 0
        self._ctrl[:] = 0.0
        self._tau[:] = 0.0
        self.qp.reset()

    def begin(self, q_prev: np.ndarray, q_next: np.ndarray, n: int) -> None:
        if self.sim.plan is None:
            raise RuntimeError("the whole-body QP tracks a plan: call control_step first")

    def before_step(self) -> None:
        sim = self.sim
        d = sim.data
        feet_down, bits = 0, self._geom_bits
        for a, b in d.contact.geom.tolist():
            feet_down |= bits[a] | bits[b]
        tick = sim.tick
        if tick - self._solved_at >= self.period_ticks or feet_down != self._feet_down:
            self._feet_down = feet_down
            self.solve()
            self._solved_at = tick
        if self._ctrl_of is not d:  # a view of d.ctrl, bound once per MjData (its buffer does not move)
            self._ctrl_of, self._ctrl_view = d, d.ctrl
        self._ctrl_view[:] = self._ctrl[tick - self._solved_at]

    def solve(self) -> None:
        """One QP on the current state (``mj_step1`` has run): the actuator commands until the next
        solve. A failed QP keeps the previous torques, with the feedback holding the current motion."""
        sim = self.sim
        d = sim.sensed()
        plan = sim.plan
        elapsed = sim.time - plan.time
        pos, vel, acc = plan.sample(elapsed)
        stance = sim.stance_side(sim.step_index)
        swing = OTHER[stance]
        touching = None
        if self._measured:
            # the swing foot counts as a contact before it lifts and once it should have landed, not
            # when it scuffs the ground on its way (the phase is read only when it touches)
            tc = sim.tracking
            down = self._feet_down  # the feet with a contact now, as bits (L 1, R 2): before_step's
            touching = tuple(s for s, bit in (("L", 1), ("R", 2)) if down & bit
                             and (s == stance or sim.phase < tc.hold_fraction or sim.swing_may_land()))
        cop = None
        if not self.qp.point_feet:  # the plan's CoP of this interval, on the support (a buffer the QP reads)
            cop = self._cop
            cop[:2] = plan.cop[plan.interval(elapsed)]
            cop[2] = sim.support[2]
        if sim.contact_landing:  # the swing reference at this instant, with its velocity and acceleration
            if sim.lifted:
                target, swing_vel, swing_acc = sim.swing_gen.sample(sim.time)
            else:
                target, swing_vel, swing_acc = sim.ankle_target[swing], self._zero3, self._zero3
        else:
            target, swing_vel, swing_acc = sim.ankle_target[swing], None, None
        tau = self.qp.torques(d, stance, swing, pos, vel, acc, target, sim.ik_ticks * sim.h,
                              sim.tracker.q_target, touching, cop, swing_vel, swing_acc, sim.ankle_target[stance])
        if tau is None:
            tau, qdd = self._tau.copy(), self._no_qdd
        else:
            qdd = self.qp.last_qdd[self.qp.act_dof]
        actuator_commands(tau, self.qp.tau_lim, d.qpos, d.qvel, self.qp.act_qpos, self.qp.act_dof,
                          qdd, self.kp, self.kd, self._tick_times, self._tau, self._ctrl)

    def contact_point(self, side: str) -> np.ndarray | None:
        return self.qp.contact_point(self.sim.data, side) if self.qp.point_feet else None

    def summary(self) -> dict:
        return {"wbc_failures": self.qp.failures}


def make_tracker(sim: RobotLoop) -> Tracker:
    """The tracker named by ``tracking.controller``."""
    return {"servo": ServoTracker, "wbc": QPTracker}[sim.tracking.controller](sim)
