"""How the robot realises the plan between two NMPC solves: two trackers behind one interface.

``tracking.controller`` picks one:

* ``servo`` (:class:`ServoTracker`): MuJoCo's position servos; their set points ramp linearly,
  over each IK period, to the whole-body IK solution (plus the feed-forward torques and the
  velocity lead of :class:`~ipf_env.coman.tracking.WholeBodyTracker`).
* ``wbc`` (:class:`QPTracker`): the torque-level whole-body QP (:mod:`ipf_env.coman.wbc`), one
  solve every ``tracking.wbc.period``, its torques held in between.

The simulation calls ``begin`` at the start of each IK period (``n`` physics steps towards the
joint targets ``q_next``) and ``before_step`` before each physics step, and never branches on
which tracker runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np

from ipf_env.coman.model import OTHER
from ipf_env.coman.wbc import WholeBodyQP
from ipf_env.scenarios.protocol import ticks
from nmpc.exceptions import ConfigError

if TYPE_CHECKING:
    from ipf_env.coman.simulation import ComanSimulation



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

    def __init__(self, sim: ComanSimulation) -> None:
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
    """The torque-level whole-body QP; one solve per ``tracking.wbc.period``, torques held between."""

    name = "wbc"

    def __init__(self, sim: ComanSimulation) -> None:
        tc = sim.tracking
        if tc.weight_shift_duration != 0.0:
            raise ConfigError("tracking.controller = 'wbc' starts stepping at once: set "
                              f"tracking.weight_shift_duration to 0 (got {tc.weight_shift_duration})")
        self.sim = sim
        WholeBodyQP.make_torque_motors(sim.model)  # after the IK tracker read the servo gains
        self.qp = WholeBodyQP(sim.model, sim.ix, tc.wbc)
        self.period_ticks = ticks(tc.wbc.period or sim.h, sim.h, "tracking.wbc.period")

    def reset(self) -> None:
        self.sim.data.ctrl[:] = 0.0  # torques
        self.qp.reset()

    def begin(self, q_prev: np.ndarray, q_next: np.ndarray, n: int) -> None:
        if self.sim.plan is None:
            raise RuntimeError("the whole-body QP tracks a plan: call control_step first")

    def before_step(self) -> None:
        if self.sim.tick % self.period_ticks == 0:
            self.solve()

    def solve(self) -> None:
        """Torques of the whole-body QP for the current state into ``ctrl`` (previous ones if it fails)."""
        sim = self.sim
        m, d = sim.model, sim.data
        mujoco.mj_forward(m, d)
        plan = sim.plan
        pos, vel, acc = plan.sample(sim.time - plan.time)
        stance = sim.stance_side(sim.step_index)
        swing = OTHER[stance]
        touching = None
        if self.qp.c.contacts == "measured":
            # the swing foot counts as a contact before it lifts and once it should have landed, not
            # when it scuffs the ground on its way
            tc = sim.tracking
            ph = sim.phase
            landing = tc.hold_fraction + (1.0 - tc.hold_fraction) * tc.swing_land_fraction
            touching = tuple(s for s in ("L", "R") if sim.in_contact(s)
                             and (s == stance or ph < tc.hold_fraction or ph >= landing))
        cop = None
        if not self.qp.point_feet:  # the plan's CoP of this interval, on the support
            k = plan.interval(sim.time - plan.time)
            cop = np.array([plan.cop[k, 0], plan.cop[k, 1], sim.support[2]])
        tau = self.qp.torques(d, stance, swing, pos, vel, acc, sim.ankle_target[swing], sim.ik_ticks * sim.h,
                              sim.tracker.q_target, touching, cop)
        if tau is not None:
            np.clip(tau, m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1], out=d.ctrl)

    def contact_point(self, side: str) -> np.ndarray | None:
        return self.qp.contact_point(self.sim.data, side) if self.qp.point_feet else None

    def summary(self) -> dict:
        return {"wbc_failures": self.qp.failures}


def make_tracker(sim: ComanSimulation) -> Tracker:
    """The tracker named by ``tracking.controller``."""
    return {"servo": ServoTracker, "wbc": QPTracker}[sim.tracking.controller](sim)
