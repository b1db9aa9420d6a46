"""Whole-body tracking of the NMPC plan on COMAN (docs/coman.md).

Per control tick the plan gives the CoM position and the body (torso) roll/pitch at the
current time; the gait gives the stance foot (held where it touched down) and the swing
foot's trajectory to the planned foothold. The pelvis is kept level, its position chosen
so that the *whole-body* CoM of the kinematic model sits at the planned CoM (the CoM-pelvis
offset is evaluated on a kinematic copy of the model), the torso is tilted by the waist
(the upper body is the flywheel), and the legs follow by analytic IK. The joint targets go
to MuJoCo position servos (``controller: servo``); under the whole-body QP (the default) they are
its weak posture reference and the swing trajectory its target.

Swing foot: held on the ground for the first ``hold_fraction`` of the step (double
support), then lifted to ``lift`` above the higher of its start and landing heights,
moving horizontally along an online quintic towards the latest planned foothold
(re-targeted at every replan, continuous in position, velocity and acceleration), arriving
``settle_fraction`` of the swing before touchdown, and lowered onto it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numba import njit

from ipf_env.coman.ik import level_body_ik, roll_pitch  # noqa: F401 (roll_pitch re-exported)
from ipf_env.coman.model import ComanIndex
from ipf_env.core.tracking_config import TrackingConfig


@njit(cache=True, error_model="numpy")
def quintic_step(p: float, v: float, a: float, target: float, remaining: float, dt: float) -> tuple[float, float, float]:
    """Advance by ``dt`` along the quintic from (p, v, a) to (target, 0, 0) in ``remaining`` s
    (compiled; powers through ``math.pow``, as Python's ``**`` on floats computes them)."""
    if remaining <= dt:
        return target, 0.0, 0.0
    T = remaining
    T2, T3, T4, T5 = T * T, T * T * T, math.pow(T, 4.0), math.pow(T, 5.0)
    d = target - p
    # closed-form coefficients of x(t) = p + v t + a/2 t^2 + c3 t^3 + c4 t^4 + c5 t^5
    c3 = (20 * d - (12 * v) * T - 3 * a * T2) / (2 * T3)
    c4 = (-30 * d + (16 * v) * T + 3 * a * T2) / (2 * T4)
    c5 = (12 * d - (6 * v) * T - a * T2) / (2 * T5)
    t = dt
    t3, t4, t5 = math.pow(t, 3.0), math.pow(t, 4.0), math.pow(t, 5.0)
    x = p + v * t + 0.5 * a * t * t + c3 * t3 + c4 * t4 + c5 * t5
    xv = v + a * t + 3 * c3 * t * t + 4 * c4 * t3 + 5 * c5 * t4
    xa = a + 6 * c3 * t + 12 * c4 * t * t + 20 * c5 * t3
    return x, xv, xa


@njit(cache=True, error_model="numpy")
def quintic_step_xy(pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, target: np.ndarray, remaining: float,
                    dt: float) -> None:
    """:func:`quintic_step` along x and y, in place on the swing foot's (2,) arrays, towards
    ``target[:2]`` (one call from Python instead of two)."""
    for k in range(2):
        pos[k], vel[k], acc[k] = quintic_step(pos[k], vel[k], acc[k], target[k], remaining, dt)


@dataclass
class SwingFoot:
    """Commanded state of the swing foot's ankle (world frame)."""

    pos: np.ndarray
    vel: np.ndarray = field(default_factory=lambda: np.zeros(2))
    acc: np.ndarray = field(default_factory=lambda: np.zeros(2))
    start: np.ndarray | None = None  # ankle position at lift-off


class WholeBodyTracker:
    """Turns plan references into joint targets (see module docstring)."""

    def __init__(self, model: mujoco.MjModel, index: ComanIndex, config: TrackingConfig, home_qpos: np.ndarray) -> None:
        self.model = model
        self.ix = index
        self.config = config
        self.kin = mujoco.MjData(model)  # kinematic copy for the CoM-pelvis offset
        # views of its buffers (they do not move): qpos, the whole-body CoM, the pelvis position
        self._kin_qpos = self.kin.qpos
        self._kin_com = self.kin.subtree_com[index.root_body]
        self._kin_pelvis = self.kin.xpos[index.root_body]
        self.q_target = home_qpos.copy()
        self.com_offset = np.zeros(3)
        self.reachable = True
        self.mass = float(np.sum(model.body_mass))
        self.gravity = float(-model.opt.gravity[2])
        # dof addresses of the leg and waist joints, and the servo gains of their actuators
        jnt = model.actuator_trnid[:, 0]
        self._dof = {s: model.jnt_dofadr[jnt[index.act_leg[s]]] for s in ("L", "R")}
        self._kp = {s: model.actuator_gainprm[index.act_leg[s], 0].copy() for s in ("L", "R")}
        # MuJoCo's position servo damps the absolute joint velocity (-kv qdot); a set-point lead
        # of (kv / kp) qdot_ref turns that into damping of the velocity *error*
        self._lead = {s: -model.actuator_biasprm[index.act_leg[s], 2] / model.actuator_gainprm[index.act_leg[s], 0]
                      for s in ("L", "R")}
        self._lead_waist = -model.actuator_biasprm[index.act_waist, 2] / model.actuator_gainprm[index.act_waist, 0]
        self._foot_body = {s: model.site_bodyid[index.ankle_site[s]] for s in ("L", "R")}
        self._jacp = np.zeros((3, model.nv))
        self._bias = np.zeros(model.nv)
        self.tau_ff = {s: np.zeros(6) for s in ("L", "R")}

    def feedforward(self, loads: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
        """Leg torques that hold the planned ground reaction forces, for the last IK solution.

        Static balance of MuJoCo's equation of motion, ``qfrc_actuator = qfrc_bias - J^T f``:
        ``tau = g(q) - J_p(q)^T F`` with ``g`` the gravity torques of the kinematic model
        (at rest) and ``J_p`` the Jacobian of the foot at the CoP ``p`` where the ground force
        ``F`` acts. The servos receive it as a shift of their set point (``tau / kp``), so the
        legs do not sag under the robot's weight.
        """
        m, kin = self.model, self.kin
        mujoco.mj_rne(m, kin, 0, self._bias)  # kin.qvel = 0: gravity only
        for side in ("L", "R"):
            dof = self._dof[side]
            tau = self._bias[dof].copy()
            if side in loads:
                F, p = loads[side]
                mujoco.mj_jac(m, kin, self._jacp, None, p, self._foot_body[side])
                tau -= self._jacp[:, dof].T @ F
            self.tau_ff[side] = tau

    def com_minus_pelvis(self, qpos: np.ndarray) -> np.ndarray:
        """Whole-body CoM minus pelvis position for the configuration ``qpos``."""
        kin = self.kin
        self._kin_qpos[:] = qpos
        mujoco.mj_kinematics(self.model, kin)
        mujoco.mj_comPos(self.model, kin)
        return self._kin_com - self._kin_pelvis

    def solve(self, com_target: np.ndarray, torso_angles: np.ndarray, ankles: dict[str, np.ndarray]) -> np.ndarray:
        """Joint configuration (full qpos) putting the CoM, torso and ankles at their targets.

        The CoM-pelvis offset of the previous solution is used, then refreshed (one
        fixed-point iteration per call; the offset changes slowly).
        """
        ix = self.ix
        q = self.q_target
        # pelvis and feet level: level_leg_ik, the identity fast path of leg_ik (compiled, ik.py)
        self.reachable = level_body_ik(q, com_target, self.com_offset, float(torso_angles[0]), float(torso_angles[1]),
                                       ix.waist_lat_axis, ix.qpos_waist, ankles["L"], ankles["R"], ix.hip_offset["L"],
                                       ix.hip_offset["R"], ix.qpos_leg["L"], ix.qpos_leg["R"], ix.thigh, ix.shank)
        self.com_offset = self.com_minus_pelvis(q)
        return q

    def ctrl_from_qpos(self, qpos: np.ndarray, ctrl: np.ndarray, tau: dict[str, np.ndarray] | None = None,
                       qvel: np.ndarray | None = None) -> None:
        """Joint targets into the position servos, with feed-forward torques (``tau / kp``) and
        the velocity lead ``(kv / kp) qdot_ref`` (``qvel`` indexed like qpos) as set-point shifts."""
        ix = self.ix
        for side in ("L", "R"):
            a = ix.act_leg[side]
            ctrl[a] = qpos[ix.qpos_leg[side]]
            if tau is not None:
                ctrl[a] += tau[side] / self._kp[side]
            if qvel is not None:
                ctrl[a] += self._lead[side] * qvel[ix.qpos_leg[side]]
        ctrl[ix.act_waist] = qpos[ix.qpos_waist]
        if qvel is not None and self.config.waist_velocity_lead:
            ctrl[ix.act_waist] += self._lead_waist * qvel[ix.qpos_waist]


def swing_height(phase: float, z0: float, z1: float, lift: float, rise: float = 0.3) -> float:
    """Ankle height along the swing: up from z0 to ``max(z0, z1) + lift`` over the first
    ``rise`` of the swing, level, then down to z1 over the last ``rise`` (minimum-jerk
    blends, zero vertical velocity at lift-off, apex and touchdown). Lifting before moving
    keeps the toe clear of stair risers."""
    phase = min(max(phase, 0.0), 1.0)
    top = max(z0, z1) + lift
    if phase < rise:
        return z0 + (top - z0) * smoothstep(phase / rise)
    if phase > 1.0 - rise:
        return top + (z1 - top) * smoothstep((phase - (1.0 - rise)) / rise)
    return top


def smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (10 - 15 * x + 6 * x * x)


def min_jerk(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    return a + (b - a) * smoothstep(s)
