"""The swing leg's angular momentum, predicted from its planned swing, as the NMPC's CoP offset.

The IPF model gives the whole body's rate of angular momentum about the CoM to its flywheel; a
robot's legs carry 41 % of COMAN's mass, and a quick swing's reaction moves the CoP that the
stance foot must hold (eq. 1 with the leg: ``p_x = ... - Ld_y / (m g)``, ``p_y = ... + Ld_x / (m g)``).
A :class:`LegMomentum` predicts the swing leg's ``Ld`` over the NMPC's horizon from the swing
reference that the whole-body QP will track (:class:`~ipf_env.coman.swing.SwingGenerator`):

    Ld_i = K (v_ankle(t_i + dt_i) - v_ankle(t_i)) / dt_i

per horizon interval ``i`` (the interval's mean ankle acceleration; the first interval is the part
the robot tracks before the next plan, ``replan_period``), with ``K`` (3 x 3) the map from the
ankle's velocity relative to the pelvis, the foot's orientation held, to the leg's angular momentum
about the whole body's CoM, at the measured posture (:func:`momentum_map`: MuJoCo's
``mj_angmomMat`` of the leg's subtree, its CoM Jacobian and the ankle's Jacobian over the leg's six
joints; ``K`` is held over the horizon). The swing ends at its landing time: after it, and in
the later steps whose swings are not planned yet, the offset is zero (the landing impact is left
out). The NMPC keeps its CoP bounds for the model's CoP plus this offset
(``GaitState.cop_offset``), and its plan's CoP, which the whole-body QP targets, includes it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ipf_env.coman.swing import SwingGenerator

__all__ = ["LegMomentum", "momentum_map"]


def momentum_map(model: mujoco.MjModel, data: mujoco.MjData, leg_body: int, leg_dofs: np.ndarray,
                 ankle_site: int, root_body: int) -> np.ndarray:
    """``K`` (3, 3): the leg's angular momentum about the whole body's CoM per unit ankle velocity
    relative to the pelvis, the foot's orientation held (``data`` after ``mj_kinematics`` and
    ``mj_comPos``). The leg moves by its six joints ``leg_dofs`` (dof addresses); ``leg_body`` is
    the root of its subtree."""
    nv = model.nv
    A = np.zeros((3, nv))
    mujoco.mj_angmomMat(model, data, A, leg_body)  # about the leg's own CoM
    Jc = np.zeros((3, nv))
    mujoco.mj_jacSubtreeCom(model, data, Jc, leg_body)
    r = data.subtree_com[leg_body] - data.subtree_com[root_body]
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    L = A[:, leg_dofs] + model.body_subtreemass[leg_body] * skew @ Jc[:, leg_dofs]  # (3, 6)
    Jp, Jr = np.zeros((3, nv)), np.zeros((3, nv))
    mujoco.mj_jacSite(model, data, Jp, Jr, ankle_site)
    J = np.vstack([Jp[:, leg_dofs], Jr[:, leg_dofs]])  # the foot's motion by the leg's joints
    qd_per_v = np.linalg.solve(J, np.vstack([np.eye(3), np.zeros((3, 3))]))  # (6, 3)
    return L @ qd_per_v


class LegMomentum:
    """``cop_offset`` of a swing, with the robot's ``mass`` and ``gravity`` as the NMPC models them
    and its horizon (``n_h`` intervals of ``dt``, the first ``first`` long)."""

    def __init__(self, mass: float, gravity: float, n_h: int, dt: float, first: float) -> None:
        self.weight = float(mass) * float(gravity)
        self.n_h, self.dt, self.first = int(n_h), float(dt), float(first)
        self._legs: dict[str, tuple[int, np.ndarray]] = {}

    def for_coman(self, model: mujoco.MjModel, index) -> LegMomentum:
        """Bind COMAN's legs (their subtree roots ``LHipMot``, ``RHipMot`` and six joints each) in
        ``model`` (the controller's), for :meth:`offset`."""
        for s in ("L", "R"):
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{s}HipMot")
            self._legs[s] = (body, model.jnt_dofadr[model.actuator_trnid[index.act_leg[s], 0]])
        self._model, self._index = model, index
        return self

    def offset(self, swing: SwingGenerator, t: float, t_stop: float, data: mujoco.MjData, side: str) -> np.ndarray:
        """The CoP offset (N_h, 2) of the swing leg ``side`` on its reference from ``t`` until ``t_stop``,
        ``K`` at the posture measured in ``data`` (after :meth:`for_coman`)."""
        body, dofs = self._legs[side]
        ix = self._index
        K = momentum_map(self._model, data, body, dofs, ix.ankle_site[side], ix.root_body)
        return self.cop_offset(self.rates(swing, t, t_stop, K))

    def rates(self, swing: SwingGenerator, t: float, t_stop: float, K: np.ndarray) -> np.ndarray:
        """The leg's predicted angular momentum rate about the CoM per horizon interval, (N_h, 3), N m:
        its swing reference from ``t`` until ``t_stop`` (its landing), through ``K``
        (:func:`momentum_map`)."""
        out = np.zeros((self.n_h, 3))
        for i in range(self.n_h):
            start = t + self.dt * i
            span = self.first if i == 0 else self.dt
            end = min(start + span, t_stop)  # the leg stops at its landing
            if end <= start + 1e-9:
                break
            out[i] = K @ ((swing.sample(end)[1] - swing.sample(start)[1]) / span)  # the interval's mean
        return out

    def cop_offset(self, rates: np.ndarray) -> np.ndarray:
        """The CoP shift of angular momentum rates (N_h, 3): ``(-Ld_y, Ld_x) / (m g)``, (N_h, 2), m."""
        return np.column_stack([-rates[:, 1], rates[:, 0]]) / self.weight
