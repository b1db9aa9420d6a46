"""Torque-level whole-body control of COMAN (``tracking.controller: wbc``, the default).

Position servos do not realise the plan at step switches and sideways, and on a point contact
they fight the unactuated pendulum (docs/coman.md). This controller solves, once per
``wbc.period`` (10 ms) and at every touchdown or lift-off, one QP over the joint accelerations
``qdd`` (all ``nv`` dofs) and the contact forces ``f`` of the feet on the ground (3 per
contact point: the sphere of a point foot, the four sole corners of a box foot):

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
the pelvis and the swing foot level (a box foot on the ground is held by its contact rows), the
swing ankle on the tracker's swing trajectory, the whole-body IK solution as a weak posture
reference for legs and waist and a firm one for the arms (they swing up into a low ceiling
otherwise). Each task and constraint is a function of :mod:`ipf_env.coman.qp_pieces`, composed
in a fixed order by its compiled :func:`~ipf_env.coman.qp_pieces.assemble` into a problem
preallocated per set of contact feet (:mod:`ipf_env.coman.qp_problem`; this module gathers
MuJoCo's mass matrix and Jacobians for it); DAQP solves it with
the joint ranges and ``f_z >= 0`` as bounds and the torque limits as two-sided rows. The joint
torques ``tau = M_a qdd + h_a - J_c,a^T f`` go to the actuators, with joint-level feedback about
the predicted motion until the next solve (:class:`ipf_env.coman.trackers.QPTracker`). A failed
QP keeps the previous torques and is counted (``wbc_failures`` in the summary).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from ipf_env.coman.edge_contact import edge_corners, roll_flat
from ipf_env.coman.model import OTHER
from ipf_env.coman.qp_pieces import (
    add_task,
    assemble,
    centroidal_force_task,
    friction_pyramids,
    normal_force_bounds,
    parameters,
)
from ipf_env.coman.qp_problem import WholeBodyProblem
from ipf_env.core.tracking_config import WBCConfig
from nmpc.exceptions import ConfigError


class _Layout(NamedTuple):
    """What a set of contact feet fixes: its preallocated problem, the feet's geoms (stance first),
    the first rows of the floating-base, contact and torque-limit blocks, the torque map's buffers."""

    problem: WholeBodyProblem
    geoms: np.ndarray
    rows_at: np.ndarray
    T: np.ndarray
    t: np.ndarray


class WholeBodyQP:
    """The QP above for one MuJoCo model; :meth:`torques` evaluates it on the current state."""

    def __init__(self, model: mujoco.MjModel, index, config: WBCConfig) -> None:
        self.m = model
        self.ix = index
        self.c = config
        nv = model.nv
        self.nv = nv
        jnt = model.actuator_trnid[:, 0]
        self.act_dof = np.array([model.jnt_dofadr[j] for j in jnt], dtype=np.int64)
        self.act_qpos = np.array([model.jnt_qposadr[j] for j in jnt], dtype=np.int64)
        self.tau_lim = model.actuator_forcerange.copy()
        jnt_ids = model.actuator_trnid[:, 0]
        self._q_range = model.jnt_range[jnt_ids].copy()
        self._q_limited = model.jnt_limited[jnt_ids].astype(bool)
        body_act = set(index.act_waist.tolist()) | set(index.act_leg["L"].tolist()) | set(index.act_leg["R"].tolist())
        self.arm = np.array([i not in body_act for i in range(model.nu)])
        self._posture_weight = np.where(self.arm, config.w_arms, config.w_posture)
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
            self._corners = np.zeros((4, 3))  # unused: assemble takes an array either way
        elif all(len(v) == 1 for v in boxes.values()):
            self.point_feet = False
            self.box = {s: v[0] for s, v in boxes.items()}
            # the four bottom corners of the sole box, in the geom frame
            hx, hy, hz = (float(v) for v in model.geom_size[self.box["L"]])
            # the four bottom corners of the sole box about the centre of its bottom face, geom frame
            self._corners = np.array([[sx * hx, sy * hy, 0.0] for sx in (1, -1) for sy in (1, -1)])
            self._half_height = hz
        else:
            raise ConfigError("tracking.controller = 'wbc' needs one sphere (point feet) or one box (finite feet) "
                              f"collision geom per foot (scene has spheres {[len(v) for v in spheres.values()]}, "
                              f"boxes {[len(v) for v in boxes.values()]})")
        self._M = np.zeros((nv, nv))
        self._rows = np.zeros((15, nv))  # task Jacobians: torso, pelvis, feet level, swing ankle
        self._rows_dot = np.zeros((15, nv))
        self._layouts: dict[tuple, _Layout] = {}  # per set of contact feet (and stance side)
        self._Jf, self._dJf = np.zeros((12, nv)), np.zeros((12, nv))  # per contact foot: 6 rows
        self._origins = np.zeros((2, 3))
        self._zero3 = np.zeros(3)
        self._d = None  # the MjData the views below belong to (_bind)
        # the bodies whose rotation the tasks use, per swing side: torso, pelvis, swing foot, stance foot
        self._bodies = {sw: np.array([index.torso_body, index.root_body, self.foot_body[sw],
                                      self.foot_body[OTHER[sw]]], dtype=np.int64)
                        for sw in ("L", "R")}
        self._prm = parameters(config, self.mass, self.gravity)
        self._swing_side: str | None = None
        self._swing_prev = np.zeros(3)
        self._swing_list: list | None = None
        self._swing_vel = np.zeros(3)
        self.failures = 0
        self._x = np.zeros(nv)
        self._n_stance_points = 0
        self.last_qdd = np.zeros(nv)
        self.last_edges: list[tuple] = []
        self._stance_J, self._stance_dJ = np.zeros((3, nv)), np.zeros((3, nv))  # lifted_stance: pose

    def reset(self) -> None:
        """Forget the swing reference and the failure count (a new episode)."""
        self.failures = 0
        self._swing_side = None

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
        R = d.geom_xmat[g].reshape(3, 3)
        return d.geom_xpos[g] - self._half_height * R[:, 2] + self._corners @ R.T

    def _layout(self, feet: tuple[str, ...], stance: str) -> _Layout:
        """The preallocated QP of a set of contact feet and what goes with it (built once per set:
        its friction rows are constant)."""
        key = (feet, stance)
        layout = self._layouts.get(key)
        if layout is None:
            per_foot = 1 if self.point_feet else 4
            k = per_foot * len(feet)
            blocks = {"friction": 4 * k + 1 if k else 0, "torque_limits": self.m.nu, "floating_base": 6,
                      "contacts": (3 if self.point_feet else 6) * len(feet)}
            qp = WholeBodyProblem(self.nv, k, blocks, ("floating_base", "contacts"), self.c.regularization)
            if k:
                stance_points = [i for i in range(k) if feet[i // per_foot] == stance]
                qp.set_rows("friction", *friction_pyramids(self.nv, k, self.c.friction, stance_points,
                                                          self.c.min_normal_force))
                qp.fix_bounds("unilateral", *normal_force_bounds(self.nv, k))
                # the sum of the contact forces: its matrix is the layout's
                qp.fix_task("centroidal_force", centroidal_force_task(k, 1.0, np.zeros(3), 0.0)[0], self.c.w_force,
                            on="force")
            foot_geoms = np.array([(self.sphere if self.point_feet else self.box)[s] for s in feet], dtype=np.int64)
            rows_at = np.array([qp.row_start(b) for b in ("floating_base", "contacts", "torque_limits")], dtype=np.int64)
            layout = _Layout(qp, foot_geoms, rows_at, np.zeros((self.m.nu, qp.n)), np.zeros(self.m.nu))
            self._layouts[key] = layout
        return layout

    def _bind(self, d) -> None:
        """Views of ``d``'s arrays that a solve reads, and the MuJoCo calls it makes, built once per
        ``MjData`` (its buffers do not move)."""
        ix, fb = self.ix, self.foot_body
        self._d = d
        rows, dots = self._rows, self._rows_dot
        # the qdd tasks' Jacobians per swing side: torso 0:3, pelvis 3:6, swing foot level 6:9,
        # swing ankle 9:12 (translation), stance foot level 12:15 (point feet, which can rotate on
        # the ground; a box foot on the ground is held by its contact rows)
        self._task_jacs = {}
        for sw in ("L", "R"):
            st = OTHER[sw]
            # (the swing foot's rotation and its ankle's translation in one call: a body's rotational
            # Jacobian and its derivative do not depend on the point)
            self._task_jacs[sw] = [
                (None, rows[0:3], None, dots[0:3], d.xpos[ix.torso_body], ix.torso_body),
                (None, rows[3:6], None, dots[3:6], d.xpos[ix.root_body], ix.root_body),
                (rows[9:12], rows[6:9], dots[9:12], dots[6:9], d.site_xpos[ix.ankle_site[sw]], fb[sw]),
                (None, rows[12:15], None, dots[12:15], d.xpos[fb[st]], fb[st]),
            ]
        self._ankle = {s: d.site_xpos[ix.ankle_site[s]] for s in ("L", "R")}
        self._com, self._com_vel = d.subtree_com[ix.root_body], d.subtree_linvel[ix.root_body]
        # per contact foot i, the Jacobian rows 6 i .. 6 i + 5 (translation, rotation) at its origin
        Jf, dJf, o = self._Jf, self._dJf, self._origins
        geom = self.sphere if self.point_feet else self.box
        self._foot_jacs = {s: [(Jf[6 * i:6 * i + 3], None if self.point_feet else Jf[6 * i + 3:6 * i + 6],
                                dJf[6 * i:6 * i + 3], None if self.point_feet else dJf[6 * i + 3:6 * i + 6],
                                o[i], fb[s], d.geom_xpos[geom[s]], d.geom_xmat[geom[s], 2::3]) for i in range(2)]
                           for s in ("L", "R")}

    def torques(self, d, stance: str, swing: str, ref_pos, ref_vel, ref_acc, swing_target, dt: float,
                q_posture, touching: tuple[str, ...] | None = None, cop=None, swing_vel=None,
                swing_acc=None, stance_target=None) -> np.ndarray | None:
        """Joint torques (per actuator) for the current state ``d``, or None if the QP fails.

        ``d`` must hold the position- and velocity-dependent quantities of its state (after
        ``mj_step1`` or ``mj_forward``); ``touching``: the feet in contact now (used with
        ``contacts: measured``); ``cop``: the plan's CoP in the world (3,), the target of the box
        feet's CoP task (ignored for point feet); ``swing_vel``, ``swing_acc``: the swing ankle's
        reference velocity and acceleration at this instant (None: the velocity is the target's move
        over one IK period ``dt``, held until the next, and no acceleration); ``stance_target``: where
        the stance ankle landed (``lifted_stance: pose``). The joint accelerations
        of the solution (all ``nv``) are left in :attr:`last_qdd`.

        Here the MuJoCo quantities go into preallocated buffers; the compiled
        :func:`~ipf_env.coman.qp_pieces.assemble` writes the problem from them, DAQP solves it."""
        m = self.m
        if d is not self._d:
            self._bind(d)
        if touching is not None and self.c.contacts == "measured":
            down_st, down_sw = stance in touching, swing in touching
            feet = (stance, swing) if down_st and down_sw else (stance,) if down_st else (swing,) if down_sw else ()
        else:
            feet = (stance,)
        layout = self._layouts.get((feet, stance))
        if layout is None:
            layout = self._layout(feet, stance)
        qp = layout.problem
        mujoco.mj_fullM(m, d, self._M)
        mujoco.mj_subtreeVel(m, d)
        # per contact foot, the Jacobian and its derivative at the contact origin (a point foot's
        # sphere bottom, a box foot's sole centre)
        jac, jac_dot = mujoco.mj_jac, mujoco.mj_jacDot
        for i, side in enumerate(feet):
            Jp, Jr, dJp, dJr, o, body, gpos, gz = self._foot_jacs[side][i]
            if self.point_feet:
                o[:] = gpos
                o[2] -= self.radius[side]
            else:
                np.subtract(gpos, self._half_height * gz, out=o)
            jac(m, d, Jp, Jr, o, body)
            jac_dot(m, d, dJp, dJr, o, body)
        n_rows = 15 if self.point_feet or stance not in feet else 12
        for Jp, Jr, dJp, dJr, point, body in self._task_jacs[swing][:n_rows // 3 - 1]:
            jac(m, d, Jp, Jr, point, body)
            jac_dot(m, d, dJp, dJr, point, body)
        # swing ankle on its trajectory; its target moves once per IK period ``dt``: the velocity
        # reference is that move over dt, held until the next one (reset when the swing side changes)
        target = np.asarray(swing_target, dtype=float)
        if swing_vel is not None:
            vel_ref = np.asarray(swing_vel, dtype=float)
            acc_ref = self._zero3 if swing_acc is None else np.asarray(swing_acc, dtype=float)
        else:
            moved = target.tolist()  # a list comparison: NumPy's any() costs more than the rest of this block
            if self._swing_side != swing:
                self._swing_side, self._swing_prev, self._swing_vel = swing, target.copy(), np.zeros(3)
                self._swing_list = moved
            elif moved != self._swing_list:
                self._swing_vel = (target - self._swing_prev) / dt
                self._swing_prev = target.copy()
                self._swing_list = moved
            vel_ref, acc_ref = self._swing_vel, self._zero3
        use_cop = cop is not None
        passive = d.qfrc_passive if self.c.damping_compensation == 1.0 else d.qfrc_passive * self.c.damping_compensation
        assemble(qp.P, qp.q, qp.A, qp.lower, qp.upper, layout.T, layout.t, qp.P0, qp.lower0, qp.upper0,
                 layout.rows_at, self._M, d.qfrc_bias, passive, d.qpos, d.qvel,
                 self._Jf, self._dJf, self._origins, d.geom_xmat, layout.geoms, self.point_feet, self._corners,
                 self._rows, self._rows_dot, n_rows, d.xmat, self._bodies[swing], self._ankle[swing],
                 self._com, self._com_vel,
                 np.asarray(ref_pos, dtype=float), np.asarray(ref_vel, dtype=float), np.asarray(ref_acc, dtype=float),
                 target, vel_ref, acc_ref, np.asarray(cop, dtype=float) if use_cop else self._zero3, use_cop,
                 swing in feet, np.asarray(q_posture, dtype=float), self.act_qpos, self.act_dof,
                 self._posture_weight, self._q_range, self._q_limited, self.tau_lim, self._prm)
        if self.c.edge_contact != "hold" and not self.point_feet:
            self._edge_contacts(d, qp, layout, feet)
        if self.c.lifted_stance == "pose" and stance_target is not None and not self.point_feet and stance not in feet:
            self._stance_back(d, qp, stance, stance_target)
        x = qp.solve(self.c.solver)
        if x is None:
            self.failures += 1
            return None
        self._x = x
        self._n_stance_points = (1 if self.point_feet else 4) if feet and feet[0] == stance else 0
        self.last_qdd = x[:self.nv]
        return layout.T.dot(x) + layout.t  # (dot: the same BLAS gemv as @, less dispatch)

    def _stance_back(self, d, qp: WholeBodyProblem, stance: str, target) -> None:
        """``lifted_stance: pose``: the stance ankle, out of contact, back to ``target`` (where it
        landed) at rest: ``J qdd + Jdot qd = kp (target - p) - kd J qd``, the swing task's gains and
        weight."""
        c, J, dJ = self.c, self._stance_J, self._stance_dJ
        p = self._ankle[stance]
        mujoco.mj_jac(self.m, d, J, None, p, self.foot_body[stance])
        mujoco.mj_jacDot(self.m, d, dJ, None, p, self.foot_body[stance])
        qd = d.qvel
        b = c.kp_swing * (np.asarray(target, dtype=float) - p) - c.kd_swing * (J @ qd) - dJ @ qd
        add_task(qp.P, qp.q, J, b, np.full(3, c.w_swing), 0, self.nv)

    def _edge_contacts(self, d, qp: WholeBodyProblem, layout: _Layout, feet: tuple[str, ...]) -> None:
        """``edge_contact`` ``roll`` / ``partial``: a contact foot on an edge is rolled flat about it
        (``partial``: and carries forces only there; :mod:`ipf_env.coman.edge_contact`).
        :attr:`last_edges`: per such foot of this solve, its side, the index of its first corner
        force, the mask of its touching corners, the accelerations asked of it (its sole centre's,
        then its angular one) and the sole centre."""
        c = self.c
        self.last_edges = []
        for i, side in enumerate(feet):
            g = self.box[side]
            normal = d.geom_xmat[g, 2::3]  # the box's z axis in the world: the sole's normal
            points = self.contact_points(d, side)
            touching = edge_corners(points, normal, c.edge_tilt, c.edge_tolerance)
            if touching is None:
                continue
            omega = self._Jf[6 * i + 3:6 * i + 6] @ d.qvel
            force_start, row = self.nv + 12 * i, qp.n + int(layout.rows_at[1]) + 6 * i
            dv, dw = roll_flat(qp.lower, qp.upper, force_start, row, touching, points, self._origins[i], normal, omega,
                               c.kp_level, c.kd_level, c.edge_contact == "partial")
            self.last_edges.append((side, force_start, touching, np.concatenate([dv, dw]), self._origins[i].copy()))

    @property
    def last_force(self) -> np.ndarray:
        """The stance foot's contact force of the last solution (its points come first when it is in
        contact; zero when it is not)."""
        nv = self.nv
        return self._x[nv:nv + 3 * self._n_stance_points].reshape(-1, 3).sum(axis=0)
