"""Torque-level whole-body control of COMAN (``tracking.controller: wbc``).

On a point contact the ankle cannot act on the ground and position servos fight the
unactuated pendulum (docs/coman.md, *Point feet on the robot*). This controller instead solves, at
every physics step, one QP over the joint accelerations ``qdd`` (all ``nv`` dofs) and the
contact forces ``f`` of the feet on the ground (3 per contact point: the sphere of a point
foot, the four sole corners of a box foot):

    min  sum_i w_i |A_i [qdd; f] - b_i|^2 + reg |[qdd; f]|^2
    s.t. M_base qdd + h_base = J_c,base^T f          (floating-base rows of M qdd + h = S^T tau + J_c^T f)
         J_foot qdd + Jdot_foot qd = 0                (a contact foot does not accelerate: its point,
                                                       or for a box foot its 6-DoF motion)
         |f_x|, |f_y| <= mu f_z,  f_z >= 0            (friction pyramid per point, unilateral;
                                                       the stance foot carries at least f_min)
         tau_min <= M_a qdd + h_a - J_c,a^T f <= tau_max   (actuator limits)
         q + qd T + qdd T^2 / 2 within the joint ranges    (T = joint_limit_horizon)

Corner forces keep the CoP of a box foot on its sole by construction. For box feet a task
puts the CoP of *all* the contact forces (both feet in double support) at the plan's CoP.

with tasks: ``f = m (cdd_plan + PD + g)`` (the NMPC's CoM acceleration, i.e. the centroidal
force), the torso's world roll/pitch following the plan's flywheel angles (yaw held at 0),
the pelvis and both feet level, the swing ankle on the tracker's swing trajectory, the
whole-body IK solution as a weak posture reference for legs and waist and a firm one for the
arms (they swing up into a low ceiling otherwise). Each task and constraint is a function of
:mod:`ipf_env.coman.qp_pieces`, composed here in a fixed order. The joint torques
``tau = M_a qdd + h_a - J_c,a^T f`` go to the actuators, turned into torque motors.
A failed QP keeps the previous torques and is counted (``wbc_failures`` in the summary).
"""

from __future__ import annotations

import math
from typing import Literal

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ipf_env.coman.ik import roll_pitch
from ipf_env.coman.qp_pieces import (
    WholeBodyProblem,
    actuator_torques,
    centroidal_force_task,
    cop_task,
    floating_base_dynamics,
    friction_pyramids,
    joint_range_limits,
    level_task,
    no_contact_motion,
    orientation_task,
    point_task,
    posture_task,
    torque_limits,
)
from nmpc.exceptions import ConfigError


class WBCConfig(BaseModel):
    """Gains (1/s^2, 1/s) and task weights of the whole-body QP."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kp_com: float = Field(100.0, ge=0.0)
    kd_com: float = Field(20.0, ge=0.0)
    kp_torso: float = Field(400.0, ge=0.0)
    kd_torso: float = Field(40.0, ge=0.0)
    kp_level: float = Field(400.0, ge=0.0, description="pelvis and feet orientation")
    kd_level: float = Field(40.0, ge=0.0)
    kp_swing: float = Field(2500.0, ge=0.0)
    kd_swing: float = Field(100.0, ge=0.0)
    kp_posture: float = Field(100.0, ge=0.0)
    kd_posture: float = Field(20.0, ge=0.0)
    w_force: float = Field(0.1, ge=0.0, description="weight of the centroidal force task, per N^2")
    w_cop: float = Field(0.1, ge=0.0, description="box feet: weight of the CoP task (moment of the contact "
                                                  "forces about the planned CoP), per (N m)^2")
    w_torso: float = Field(1.0, ge=0.0)
    w_pelvis: float = Field(0.3, ge=0.0)
    w_swing: float = Field(10.0, ge=0.0)
    w_feet_level: float = Field(1.0, ge=0.0)
    w_posture: float = Field(0.01, ge=0.0, description="legs and waist toward the IK solution")
    w_arms: float = Field(0.3, ge=0.0, description="arms toward the home posture (they must not swing up)")
    regularization: float = Field(1e-6, gt=0.0)
    friction: float = Field(0.7, gt=0.0, le=2.0, description="friction pyramid coefficient")
    min_normal_force: float = Field(5.0, ge=0.0, description="N")
    joint_limit_horizon: float = Field(
        0.1, ge=0.0, description="s; the joint accelerations keep every actuated joint inside its range over this "
                                 "horizon (a joint at its stop takes a constraint force the QP does not model); 0: off")
    period: float | None = Field(
        None, gt=0.0, le=0.02, description="s between two QP solves (torques held in between); None: every physics step")
    solver: str = Field("daqp", description="qpsolvers backend")
    contacts: Literal["stance", "measured"] = Field(
        "measured", description="stance: the scheduled stance foot is the one contact; measured: the feet that "
                              "touch the ground now (double support, early or late touchdowns, flight)")


class WholeBodyQP:
    """The QP above for one MuJoCo model; :meth:`torques` evaluates it on the current state."""

    def __init__(self, model: mujoco.MjModel, index, config: WBCConfig) -> None:
        self.m = model
        self.ix = index
        self.c = config
        nv = model.nv
        self.nv = nv
        jnt = model.actuator_trnid[:, 0]
        self.act_dof = np.array([model.jnt_dofadr[j] for j in jnt])
        self.act_qpos = np.array([model.jnt_qposadr[j] for j in jnt])
        self.tau_lim = model.actuator_forcerange.copy()
        jnt_ids = model.actuator_trnid[:, 0]
        self._q_range = model.jnt_range[jnt_ids].copy()
        self._q_limited = model.jnt_limited[jnt_ids].astype(bool)
        body_act = set(index.act_waist.tolist()) | set(index.act_leg["L"].tolist()) | set(index.act_leg["R"].tolist())
        self.arm = np.array([i not in body_act for i in range(model.nu)])
        select = np.zeros((model.nu, nv))  # one row per actuated dof
        select[np.arange(model.nu), self.act_dof] = 1.0
        self._select_body, self._select_arms = select[~self.arm], select[self.arm]
        self.mass = float(model.body_subtreemass[index.root_body])
        self.gravity = float(-model.opt.gravity[2])
        self.foot_body = {s: model.site_bodyid[index.ankle_site[s]] for s in ("L", "R")}
        spheres = {s: [g for g in index.foot_geoms[s] if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
                   for s in ("L", "R")}
        boxes = {s: [g for g in index.foot_geoms[s] if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
                 for s in ("L", "R")}
        if all(len(v) == 1 for v in spheres.values()):
            self.point_feet = True
            self.sphere = {s: v[0] for s, v in spheres.items()}
            self.radius = {s: float(model.geom_size[self.sphere[s], 0]) for s in ("L", "R")}
        elif all(len(v) == 1 for v in boxes.values()):
            self.point_feet = False
            self.box = {s: v[0] for s, v in boxes.items()}
            # the four bottom corners of the sole box, in the geom frame
            hx, hy, hz = (float(v) for v in model.geom_size[self.box["L"]])
            self._corners = np.array([[sx * hx, sy * hy, -hz] for sx in (1, -1) for sy in (1, -1)])
        else:
            raise ConfigError("tracking.controller = 'wbc' needs one sphere (point feet) or one box (finite feet) "
                              f"collision geom per foot (scene has spheres {[len(v) for v in spheres.values()]}, "
                              f"boxes {[len(v) for v in boxes.values()]})")
        self._M = np.zeros((nv, nv))
        self._jp, self._jr = np.zeros((3, nv)), np.zeros((3, nv))
        self._jpd, self._jrd = np.zeros((3, nv)), np.zeros((3, nv))
        self._swing_side: str | None = None
        self._swing_prev = np.zeros(3)
        self._swing_vel = np.zeros(3)
        self.failures = 0
        self.last_force = np.zeros(3)

    def reset(self) -> None:
        """Forget the swing reference and the failure count (a new episode)."""
        self.failures = 0
        self._swing_side = None

    @staticmethod
    def make_torque_motors(model: mujoco.MjModel) -> None:
        """Turn the model's position servos into torque motors (ctrl = torque, within forcerange)."""
        model.actuator_gainprm[:, 0] = 1.0
        model.actuator_biasprm[:, :3] = 0.0
        model.actuator_ctrlrange[:] = model.actuator_forcerange
        model.actuator_ctrllimited[:] = 1

    def _jac(self, d, point, body, rotational: bool = False):
        """Translational (or rotational) Jacobian at ``point`` of ``body`` and its ``Jdot qdot``."""
        mujoco.mj_jac(self.m, d, self._jp, self._jr, point, body)
        mujoco.mj_jacDot(self.m, d, self._jpd, self._jrd, point, body)
        if rotational:
            return self._jr.copy(), self._jrd @ d.qvel
        return self._jp.copy(), self._jpd @ d.qvel

    def _jac6(self, d, point, body):
        """Both Jacobians stacked (translational rows first) and their ``Jdot qdot``, from one evaluation."""
        mujoco.mj_jac(self.m, d, self._jp, self._jr, point, body)
        mujoco.mj_jacDot(self.m, d, self._jpd, self._jrd, point, body)
        return np.vstack([self._jp, self._jr]), np.concatenate([self._jpd @ d.qvel, self._jrd @ d.qvel])

    def _jac_force(self, d, point, body):
        """Translational Jacobian only: maps a contact force at ``point`` into joint space."""
        mujoco.mj_jac(self.m, d, self._jp, None, point, body)
        return self._jp.copy()

    def contact_point(self, d, side: str) -> np.ndarray:
        """Point feet: the lowest point of the sphere; box feet: the centre of the sole's bottom."""
        if self.point_feet:
            return d.geom_xpos[self.sphere[side]] - np.array([0.0, 0.0, self.radius[side]])
        return self.contact_points(d, side).mean(axis=0)

    def contact_points(self, d, side: str) -> np.ndarray:
        """The contact points of a foot in the world, (k, 3): the sphere's bottom or the 4 sole corners."""
        if self.point_feet:
            return self.contact_point(d, side)[None, :]
        g = self.box[side]
        return d.geom_xpos[g] + self._corners @ d.geom_xmat[g].reshape(3, 3).T

    @staticmethod
    def _rpy(d, body) -> np.ndarray:
        """World roll, pitch, yaw (ZYX) of ``body``."""
        R = d.xmat[body].reshape(3, 3)
        return np.array([*roll_pitch(R), math.atan2(R[1, 0], R[0, 0])])

    def _level_task(self, d, body, point, kp, kd):
        """Rows and target that bring ``body`` level (roll, pitch, yaw to 0)."""
        J, dJ = self._jac(d, point, body, rotational=True)
        return level_task(J, dJ, d.qvel, self._rpy(d, body), kp, kd)

    def torques(self, d, stance: str, swing: str, ref_pos, ref_vel, ref_acc, swing_target, dt: float,
                q_posture, touching: tuple[str, ...] | None = None, cop=None) -> np.ndarray | None:
        """Joint torques (per actuator) for the current state ``d`` (after ``mj_forward``).

        ``touching``: the feet in contact now (used with ``contacts: measured``); ``cop``: the plan's
        CoP in the world (3,), the target of the box feet's CoP task (ignored for point feet)."""

        m, c, ix, nv = self.m, self.c, self.ix, self.nv
        if c.contacts == "measured" and touching is not None:
            feet = [s for s in (stance, swing) if s in touching]
        else:
            feet = [stance]
        points = [(side, pt) for side in feet for pt in self.contact_points(d, side)]
        k = len(points)
        mujoco.mj_fullM(m, d, self._M)
        # M qdd + qfrc_bias = qfrc_actuator + qfrc_passive + J_c^T f (joint damping is passive)
        M, h = self._M, d.qfrc_bias - d.qfrc_passive
        # a contact foot does not accelerate: its point (point feet) or its 6-DoF motion (box feet)
        motion = [self._jac(d, self.contact_point(d, side), self.foot_body[side]) if self.point_feet
                  else self._jac6(d, self.contact_point(d, side), self.foot_body[side]) for side in feet]
        if self.point_feet:  # the force acts at the point that must not move: the same Jacobian
            Jc = np.vstack([J for J, _ in motion]) if k else np.zeros((0, nv))
        else:
            Jc = np.vstack([self._jac_force(d, pt, self.foot_body[side]) for side, pt in points]) if k else np.zeros((0, nv))
        Jm = np.vstack([J for J, _ in motion]) if motion else np.zeros((0, nv))
        dJm = np.concatenate([dj for _, dj in motion]) if motion else np.zeros(0)
        qp = WholeBodyProblem(nv, k, c.regularization)
        qd = d.qvel

        # ---- tasks, in this order (their sum is accumulated in it) ----------------------------
        # centroidal force from the planned CoM acceleration (m cdd = f + m g)
        mujoco.mj_subtreeVel(m, d)
        com, com_vel = d.subtree_com[ix.root_body], d.subtree_linvel[ix.root_body]
        cdd = ref_acc[:3] + c.kp_com * (ref_pos[:3] - com) + c.kd_com * (ref_vel[:3] - com_vel)
        if k:
            qp.add_task("centroidal_force", *centroidal_force_task(k, self.mass, cdd, self.gravity), c.w_force, on="force")
        if k and cop is not None and not self.point_feet and c.w_cop > 0.0:
            qp.add_task("cop", *cop_task(np.array([pt for _, pt in points]), cop), c.w_cop, on="force")
        # torso world roll / pitch = the plan's flywheel angles, yaw held
        torso = ix.torso_body
        Jt, dJt = self._jac(d, d.xipos[torso], torso, rotational=True)
        qp.add_task("torso", *orientation_task(Jt, dJt, qd, self._rpy(d, torso), np.array([ref_pos[3], ref_pos[4], 0.0]),
                                               np.array([ref_vel[3], ref_vel[4], 0.0]),
                                               np.array([ref_acc[3], ref_acc[4], 0.0]), c.kp_torso, c.kd_torso), c.w_torso)
        # pelvis and both feet level
        root = ix.root_body
        qp.add_task("pelvis_level", *self._level_task(d, root, d.xipos[root], c.kp_level, c.kd_level), c.w_pelvis)
        for side in (stance, swing):
            qp.add_task(f"{side}_foot_level", *self._level_task(d, self.foot_body[side], d.site_xpos[ix.ankle_site[side]],
                                                               c.kp_level, c.kd_level), c.w_feet_level)
        # swing ankle on its trajectory; its target moves once per IK period ``dt``: the velocity
        # reference is that move over dt, held until the next one (reset when the swing side changes)
        ankle = d.site_xpos[ix.ankle_site[swing]]
        Js, dJs = self._jac(d, ankle, self.foot_body[swing])
        target = np.asarray(swing_target, dtype=float)
        if self._swing_side != swing:
            self._swing_side, self._swing_prev, self._swing_vel = swing, target.copy(), np.zeros(3)
        elif np.any(target != self._swing_prev):
            self._swing_vel = (target - self._swing_prev) / dt
            self._swing_prev = target.copy()
        if swing not in feet:
            qp.add_task("swing", *point_task(Js, dJs, qd, ankle, target, self._swing_vel, c.kp_swing, c.kd_swing),
                        c.w_swing)
        # weak posture reference: the whole-body IK solution
        ad = self.act_dof
        b = posture_task(d.qpos[self.act_qpos], qd[ad], q_posture[self.act_qpos], c.kp_posture, c.kd_posture)
        qp.add_task("posture", self._select_body, b[~self.arm], c.w_posture)
        qp.add_task("arms", self._select_arms, b[self.arm], c.w_arms)

        # ---- constraints --------------------------------------------------------------------
        qp.add_equality("floating_base", *floating_base_dynamics(M, h, Jc))
        qp.add_equality("contacts", *no_contact_motion(Jm, dJm, 3 * k))
        stance_points = [i for i, (side, _) in enumerate(points) if side == stance]
        qp.add_inequality("friction", *friction_pyramids(nv, k, c.friction, stance_points, c.min_normal_force))
        Ta, ta = actuator_torques(M, h, Jc, ad)
        qp.add_inequality("torque_limits", *torque_limits(Ta, ta, self.tau_lim))
        if c.joint_limit_horizon > 0.0:
            qp.add_inequality("joint_ranges", *joint_range_limits(qp.n, ad, d.qpos[self.act_qpos], qd[ad], self._q_range,
                                                                 self._q_limited, c.joint_limit_horizon))
        x = qp.solve(c.solver)
        if x is None:
            self.failures += 1
            return None
        forces = x[nv:].reshape(-1, 3)
        self.last_force = sum((f for f, (side, _) in zip(forces, points) if side == stance), np.zeros(3))  # the stance foot's
        return Ta @ x + ta
