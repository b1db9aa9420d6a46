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
from typing import Literal

import mujoco
import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ipf_env.coman.ik import level_body_ik, roll_pitch  # noqa: F401 (roll_pitch re-exported)
from ipf_env.coman.model import ComanIndex
from ipf_env.coman.wbc import WBCConfig

#: MuJoCo's step under the whole-body QP, s (0.7.0; the model file's 2 ms before, and for the servos)
WBC_PHYSICS_TIMESTEP = 0.005


class TrackingConfig(BaseModel):
    """Options of the whole-body tracking controller."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    ik_period: float = Field(0.01, gt=0.0, le=0.05, description="IK update period, s (joint targets interpolated between)")
    physics_timestep: float | None = Field(
        None, gt=0.0, le=0.01,
        description="MuJoCo's physics step, s; None: 0.005 for the whole-body QP (which still solves every "
                    "wbc.period and at each touchdown), the model's 0.002 for the servos (stiff position "
                    "servos). Every period (replan, IK, wbc.period, step duration, weight shift) must be a "
                    "whole number of it. 5 ms runs the robot about 20 % faster than 2 ms (docs/coman.md, Speed)")
    lift: float = Field(0.05, ge=0.0, le=0.2, description="swing foot lift above the higher support, m")
    hold_fraction: float = Field(0.2, ge=0.0, lt=0.8, description="fraction of the step before the swing foot lifts")
    settle_fraction: float | None = Field(
        None, ge=0.0, lt=0.5,
        description="fraction of the swing with the foot over its target; None: 0.1 for the whole-body QP "
                    "(0.7.0; 0.2 before: the later re-targeting recovers larger pushes, docs/coman.md), 0.2 for "
                    "the servos")
    touchdown_depth: float = Field(0.002, ge=0.0, le=0.02, description="landing target below the terrain, m (ensures contact)")
    weight_shift_duration: float | None = Field(
        None, ge=0.0, le=5.0,
        description="initial double-support weight shift, s (0: start stepping at once, as point feet must); "
                    "None: 1.2 for the servos, 0 for the whole-body QP (which starts moving instead)")
    com_height_offset: float = Field(
        0.0, ge=-0.1, le=0.02,
        description="NMPC h_c_ref = CoM height of the home posture + this, m (negative: more knee bend)")
    com_feedback: float = Field(0.0, ge=0.0, le=50.0, description="extra CoM position feedback gain in the IK target, 1/s")
    velocity_lead: bool = Field(True, description="servo set-point lead (kv/kp) qdot_ref: damp the velocity error, not the velocity")
    waist_velocity_lead: bool = Field(True, description="the same lead on the waist joints (the flywheel)")
    state_feedback_gain: float = Field(
        0.3, ge=0.0, le=1.0,
        description="NMPC initial state = prediction + gain (measurement - prediction); 1 = raw measurement. "
                    "0.3: the largest on a 0.05 grid with a step of margin at which every shipped robot "
                    "scenario passes (the stairs fall from 0.4)")
    angle_feedback_gain: float | None = Field(
        None, ge=0.0, le=1.0, description="observer gain of the body angles (None: state_feedback_gain)")
    innovation_low: float = Field(0.01, ge=0.0, description="DCM innovation below which the gain is state_feedback_gain, m")
    innovation_high: float = Field(0.03, gt=0.0, description="DCM innovation above which the measurement is taken whole, m")
    controller: Literal["servo", "wbc"] = Field(
        "wbc", description="wbc: torque-level whole-body QP (ipf_env.coman.wbc; point feet, or box feet with corner "
                           "forces and a CoP task; starts without a weight shift); servo: IK joint targets to the "
                           "position servos")
    wbc: WBCConfig = Field(default_factory=WBCConfig, description="gains and weights of the whole-body QP")
    start_moving: bool | None = Field(
        None, description="start the gait with the CoM velocity that puts the DCM on the gait's initial offset "
                          "(as the IPF plants start; point feet cannot shift their weight standing); None: "
                          "True for the whole-body QP, False for the servos")
    min_step_duration: float = Field(
        0.3, gt=0.0, le=2.0, description="shortest step the robot's swing can make, s: adaptive step timing "
                                         "(timing.adaptive) shortens steps no further (0.2 s falls where 0.3 s recovers)")
    swing_speed: float | None = Field(
        None, gt=0.0, le=10.0, description="m/s the robot's swing foot covers along x and y: with adaptive step "
                                           "timing the NMPC plans the landing point within reach of the swing foot "
                                           "in the remaining time (timing.swing_speed); None (default): no limit "
                                           "(1.0 and 1.5 measured no better, docs/nmpc.md)")
    swing_land_fraction: float = Field(
        1.0, gt=0.5, le=1.0, description="the swing foot reaches the ground at this fraction of the swing")
    torso_feedback: float = Field(
        0.0, ge=0.0, le=3.0,
        description="stance hip (HipLat, HipSag) set points += this x (measured - planned) torso world roll/pitch, "
                    "rad/rad; for point feet, whose passive ankle leaves the torso's world angle to the stance hip")


    @property
    def landing_phase(self) -> float:
        """Fraction of the step at which the swing foot should be on the ground again."""
        return self.hold_fraction + (1.0 - self.hold_fraction) * self.swing_land_fraction

    @model_validator(mode="after")
    def _resolve_start(self) -> TrackingConfig:
        """The start, physics step and swing that go with the controller, where the file does not say:
        the servos shift the weight for 1.2 s and then step, integrated at the model's 2 ms, the swing
        foot over its target for the last 20 % of the swing; the QP starts stepping at once, moving (as
        the IPF plants), integrated at 5 ms, the swing foot settling for the last 10 %."""
        wbc = self.controller == "wbc"
        if self.weight_shift_duration is None:
            object.__setattr__(self, "weight_shift_duration", 0.0 if wbc else 1.2)
        if self.start_moving is None:
            object.__setattr__(self, "start_moving", wbc)
        if self.physics_timestep is None and wbc:
            object.__setattr__(self, "physics_timestep", WBC_PHYSICS_TIMESTEP)
        if self.settle_fraction is None:
            object.__setattr__(self, "settle_fraction", 0.1 if wbc else 0.2)
        return self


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
