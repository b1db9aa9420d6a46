"""The pieces of the whole-body QP, each a small function of the state that returns its rows,
and their composition for one solve, compiled.

The QP is over ``x = [qdd; f]`` (``nv`` joint accelerations, then 3 force components per
contact point). A *task* is a least-squares row block ``A x ~ b`` with a weight; a
*constraint* is an equality block ``A x = b``, a row block ``lower <= A x <= upper`` or a
bound on entries of x. Every piece is pure (arrays in, arrays out), so each is tested alone.

The pieces a solve needs are compiled with Numba (``cache=True``: compiled once per machine, in
``__pycache__``), and so is :func:`assemble`, which composes them in the whole-body controller's
order straight into the preallocated arrays of a
:class:`~ipf_env.coman.qp_problem.WholeBodyProblem`: a solve costs one call from Python instead of
about a hundred small NumPy operations (docs/coman.md, *Speed*). The pieces that define a layout
(friction pyramids, unilateral bounds, the centroidal-force matrix) run once per layout and stay
plain Python. Everything compiled lives in this one module, so that editing any of it
invalidates Numba's cache of all of it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: DAQP's infinity (a bound at or beyond it is no bound)
INF = 1e30

#: Entries of :func:`assemble`'s parameter vector (:func:`parameters`).
PARAMETERS = ("mass", "gravity", "kp_com", "kd_com", "kp_torso", "kd_torso", "kp_level", "kd_level", "kp_swing",
              "kd_swing", "kp_posture", "kd_posture", "w_force", "w_cop", "w_torso", "w_pelvis", "w_swing",
              "w_feet_level", "joint_limit_horizon")
(_MASS, _GRAVITY, _KP_COM, _KD_COM, _KP_TORSO, _KD_TORSO, _KP_LEVEL, _KD_LEVEL, _KP_SWING, _KD_SWING, _KP_POSTURE,
 _KD_POSTURE, _W_FORCE, _W_COP, _W_TORSO, _W_PELVIS, _W_SWING, _W_FEET_LEVEL, _HORIZON) = range(len(PARAMETERS))

jit = njit(cache=True, error_model="numpy")


# ------------------------------------------------------------------------------------- tasks
@jit
def centroidal_force(mass: float, com_acc: np.ndarray, gravity: float) -> np.ndarray:
    """The force the ground must exert for the CoM acceleration ``cdd``: ``m (cdd + g)``."""
    return mass * (com_acc + np.array([0.0, 0.0, gravity]))


def centroidal_force_task(n_points: int, mass: float, com_acc: np.ndarray, gravity: float):
    """The sum of the contact forces is the centroidal force ``m (cdd + g)``: rows over the forces."""
    return np.tile(np.eye(3), n_points), centroidal_force(mass, com_acc, gravity)


@jit
def cop_task(points: np.ndarray, cop: np.ndarray):
    """The horizontal moment of the contact forces about ``cop`` vanishes (their CoP is there):
    rows over the forces, ``sum_i (r_i x f_i)_{x,y} = 0`` with ``r_i = p_i - cop``."""
    r = points - cop
    A = np.zeros((2, 3 * len(points)))
    A[0, 1::3] = -r[:, 2]
    A[0, 2::3] = r[:, 1]
    A[1, 0::3] = r[:, 2]
    A[1, 2::3] = -r[:, 0]
    return A, np.zeros(2)


@jit
def orientation_task(J: np.ndarray, dJ_qd: np.ndarray, qd: np.ndarray, rpy: np.ndarray, rpy_ref: np.ndarray,
                     rate_ref: np.ndarray, acc_ref: np.ndarray, kp: float, kd: float):
    """A body's angular acceleration ``J qdd + Jdot qd`` on a PD of its roll, pitch, yaw."""
    w = J @ qd
    wd = acc_ref + kp * (rpy_ref - rpy) + kd * (rate_ref - w)
    return J, wd - dJ_qd


@jit
def level_task(J: np.ndarray, dJ_qd: np.ndarray, qd: np.ndarray, rpy: np.ndarray, kp: float, kd: float):
    """A body's angular acceleration on a PD that brings its roll, pitch and yaw to 0."""
    return J, -kp * rpy - kd * (J @ qd) - dJ_qd


@jit
def point_task(J: np.ndarray, dJ_qd: np.ndarray, qd: np.ndarray, pos: np.ndarray, target: np.ndarray,
               vel_ref: np.ndarray, kp: float, kd: float, acc_ref: np.ndarray):
    """A point's acceleration ``J qdd + Jdot qd`` on ``acc_ref`` plus a PD towards ``target`` moving at
    ``vel_ref``."""
    return J, acc_ref + kp * (target - pos) + kd * (vel_ref - J @ qd) - dJ_qd


@jit
def posture_task(q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, kp: float, kd: float) -> np.ndarray:
    """Joint accelerations of a PD towards ``q_ref`` (the target of a selection-matrix task)."""
    return kp * (q_ref - q) - kd * qd


# ------------------------------------------------------------------------------- constraints
@jit
def floating_base_dynamics(M: np.ndarray, h: np.ndarray, Jc: np.ndarray):
    """The six unactuated rows of ``M qdd + h = S^T tau + J_c^T f``: ``M_b qdd - J_c,b^T f = -h_b``.

    ``M`` may hold only the columns of the QP's accelerations (rows: all dofs, the base first)."""
    nv = M.shape[1]
    A = np.zeros((6, nv + Jc.shape[0]))
    A[:, :nv] = M[:6]
    A[:, nv:] = -Jc[:, :6].T
    return A, -h[:6]


@jit
def no_contact_motion(Jm: np.ndarray, dJm_qd: np.ndarray, n_force: int):
    """A contact foot does not accelerate: ``J qdd = -Jdot qd``."""
    A = np.zeros((Jm.shape[0], Jm.shape[1] + n_force))
    A[:, :Jm.shape[1]] = Jm
    return A, -dJm_qd


def friction_pyramids(nv: int, n_points: int, mu: float, stance_points: list[int], min_normal: float):
    """``|f_x|, |f_y| <= mu f_z`` per point (4 rows each) and ``sum f_z >= min_normal`` over the
    stance points (last row, ``0 <= 0`` without stance points): ``G x <= h``. That every ``f_z``
    is unilateral is a bound (:func:`normal_force_bounds`)."""
    G = np.zeros((4 * n_points + 1, nv + 3 * n_points))
    h = np.zeros(4 * n_points + 1)
    for i in range(n_points):
        r, col = 4 * i, nv + 3 * i
        G[r, col:col + 3] = (1.0, 0.0, -mu)
        G[r + 1, col:col + 3] = (-1.0, 0.0, -mu)
        G[r + 2, col:col + 3] = (0.0, 1.0, -mu)
        G[r + 3, col:col + 3] = (0.0, -1.0, -mu)
    if stance_points:
        G[-1, [nv + 3 * i + 2 for i in stance_points]] = -1.0
        h[-1] = -min_normal
    return G, h


def normal_force_bounds(nv: int, n_points: int):
    """The entries of x that are normal forces and their bounds ``0 <= f_z``: ``(index, lo, hi)``."""
    index = nv + 3 * np.arange(n_points) + 2
    return index, np.zeros(n_points), np.full(n_points, INF)


@jit
def actuator_torques(M: np.ndarray, h: np.ndarray, Jc: np.ndarray, dofs: np.ndarray):
    """``tau = T x + t`` of the actuated dofs (indices of rows of ``M``): ``M_a qdd + h_a - J_c,a^T f``."""
    nv = M.shape[1]
    T = np.zeros((len(dofs), nv + Jc.shape[0]))
    T[:, :nv] = M[dofs]
    T[:, nv:] = -Jc[:, dofs].T
    return T, h[dofs]


@jit
def torque_limits(T: np.ndarray, t: np.ndarray, tau_lim: np.ndarray):
    """``tau_min <= T x + t <= tau_max`` as one two-sided row per actuator: ``(A, upper, lower)``."""
    return T, tau_lim[:, 1] - t, tau_lim[:, 0] - t


@jit
def joint_range_limits(q: np.ndarray, qd: np.ndarray, q_range: np.ndarray, limited: np.ndarray, horizon: float,
                       big: float = 1e4):
    """``q + qd T + qdd T^2 / 2`` inside the joint range over the horizon ``T``: bounds ``(lo, hi)``
    on the actuated ``qdd`` (never tighter than the acceleration that stops a joint already past its
    limit; unlimited joints get +-``big``)."""
    lo = 2.0 * (q_range[:, 0] - q - qd * horizon) / horizon ** 2
    hi = 2.0 * (q_range[:, 1] - q - qd * horizon) / horizon ** 2
    lo = np.where(limited, np.minimum(lo, big), -big)
    hi = np.where(limited, np.maximum(hi, -big), big)
    return np.minimum(lo, hi), np.maximum(lo, hi)


@jit
def rpy(R: np.ndarray) -> np.ndarray:
    """World roll, pitch, yaw (ZYX Euler) of a rotation matrix given row-major (9,), as MuJoCo's
    ``xmat`` rows."""
    return np.array([math.atan2(R[7], R[8]), math.asin(max(-1.0, min(1.0, -R[6]))), math.atan2(R[3], R[0])])


@jit
def corner_jacobians(Jp: np.ndarray, Jr: np.ndarray, R: np.ndarray, centre: np.ndarray, corners: np.ndarray):
    """Translational Jacobians and world positions of points fixed on a rigid foot: a point ``p``
    moves at ``v_c + w x (p - c)``, so ``J_p = J_c - [p - c]x J_w``. ``corners`` in the foot's
    frame about ``centre``, ``R`` its rotation (row-major (9,)): ``(Jc (3 k, nv), points (k, 3))``."""
    k, nv = corners.shape[0], Jp.shape[1]
    Jc = np.empty((3 * k, nv))
    points = np.empty((k, 3))
    for c in range(k):
        r = np.empty(3)
        for j in range(3):
            r[j] = R[3 * j] * corners[c, 0] + R[3 * j + 1] * corners[c, 1] + R[3 * j + 2] * corners[c, 2]
            points[c, j] = centre[j] + r[j]
        Jc[3 * c] = Jp[0] + r[2] * Jr[1] - r[1] * Jr[2]
        Jc[3 * c + 1] = Jp[1] - r[2] * Jr[0] + r[0] * Jr[2]
        Jc[3 * c + 2] = Jp[2] + r[1] * Jr[0] - r[0] * Jr[1]
    return Jc, points


# ------------------------------------------------------------------------ accumulating a solve
@jit
def add_task(P: np.ndarray, q: np.ndarray, A: np.ndarray, b: np.ndarray, w: np.ndarray, lo: int, hi: int) -> None:
    """``sum_i w_i |A_i x[lo:hi] - b_i|^2`` into ``0.5 x^T P x + q^T x`` (up to the factor 2 that
    every term shares)."""
    Aw = A.T * w
    P[lo:hi, lo:hi] += Aw @ A
    q[lo:hi] -= Aw @ b


@jit
def add_joint_task(P: np.ndarray, q: np.ndarray, index: np.ndarray, b: np.ndarray, w: np.ndarray) -> None:
    """``sum_i w_i (x[index_i] - b_i)^2``: a selection-matrix task, on the diagonal."""
    for i in range(index.shape[0]):
        j = index[i]
        P[j, j] += w[i]
        q[j] -= w[i] * b[i]


@jit
def set_rows(A_all: np.ndarray, lower: np.ndarray, upper: np.ndarray, n: int, start: int, A: np.ndarray,
             up: np.ndarray, lo: np.ndarray) -> None:
    """Rows ``start, ...`` of the constraint matrix: ``lo <= A x <= up`` (DAQP keeps the variables'
    bounds first, so a row's bounds sit at ``n + row``)."""
    r = A.shape[0]
    A_all[start:start + r] = A
    upper[n + start:n + start + r] = up
    lower[n + start:n + start + r] = lo


# ------------------------------------------------------------------------------ the composition
@jit
def assemble(P, q, A, lower, upper, T, t, P0, lower0, upper0, rows_at,
             M, bias, passive, qpos, qd,
             Jf, dJf, origins, geom_xmat, foot_geoms, point_feet, corners,
             rows, rows_dot, n_rows, xmat, bodies, ankle, com, com_vel,
             ref_pos, ref_vel, ref_acc, swing_target, swing_vel, swing_acc, cop, use_cop, swing_down,
             q_posture, act_qpos, act_dof, posture_weight, q_range, q_limited, tau_lim, prm) -> None:
    """One solve of the whole-body QP (:mod:`ipf_env.coman.wbc`) written into its problem
    ``P, q, A, lower, upper`` (the layout's fixed parts ``P0, lower0, upper0``; ``rows_at``: first
    rows of the floating-base, contact and torque-limit blocks) and the torque map ``tau = T x + t``.

    Inputs: the mass matrix ``M`` and the bias and passive forces; per contact foot (the stance
    foot first) the 6-D Jacobian rows ``Jf`` and ``Jdot`` rows ``dJf`` at its contact origin (a point
    foot's sphere bottom, a box foot's sole centre: ``origins``) with the foot's geom ids
    (``foot_geoms``, into ``geom_xmat``); the qdd tasks' Jacobian rows (``rows``: torso, pelvis, swing
    foot rotation, swing ankle point, stance foot rotation when ``n_rows`` is 15) with their
    ``Jdot``, the body rotations ``xmat[bodies]`` (torso, pelvis, swing foot, stance foot), the
    swing ankle's position; the CoM and its velocity; the plan's references; the posture
    reference and the joint and torque limits; ``prm``: :data:`PARAMETERS`."""
    nv = M.shape[0]
    n = P.shape[0]
    nf = foot_geoms.shape[0]
    per = 1 if point_feet else 4
    k = per * nf
    h = bias - passive  # M qdd + qfrc_bias = qfrc_actuator + qfrc_passive + J_c^T f

    # ---- the contact feet: motion rows Jm (3 or 6 per foot), their bias, force Jacobians Jc
    dm = 3 if point_feet else 6
    Jm = np.empty((dm * nf, nv))
    dJm = np.empty(dm * nf)
    Jc = np.empty((3 * k, nv))
    points = np.empty((k, 3))
    for i in range(nf):
        Jp, Jr = Jf[6 * i:6 * i + 3], Jf[6 * i + 3:6 * i + 6]
        Jm[dm * i:dm * i + 3] = Jp
        dJm[dm * i:dm * i + 3] = dJf[6 * i:6 * i + 3] @ qd
        if point_feet:
            Jc[3 * i:3 * i + 3] = Jp
            points[i] = origins[i]
        else:
            Jm[dm * i + 3:dm * i + 6] = Jr
            dJm[dm * i + 3:dm * i + 6] = dJf[6 * i + 3:6 * i + 6] @ qd
            Jc_i, p_i = corner_jacobians(Jp, Jr, geom_xmat[foot_geoms[i]], origins[i], corners)
            Jc[12 * i:12 * i + 12] = Jc_i
            points[4 * i:4 * i + 4] = p_i

    P[:, :] = P0
    q[:] = 0.0
    lower[:n] = lower0
    upper[:n] = upper0

    # ---- tasks, in this order
    # centroidal force from the planned CoM acceleration (m cdd = f + m g): its matrix (the sum of
    # the forces) is in P0, its target here
    if k > 0:
        cdd = ref_acc[:3] + prm[_KP_COM] * (ref_pos[:3] - com) + prm[_KD_COM] * (ref_vel[:3] - com_vel)
        f = centroidal_force(prm[_MASS], cdd, prm[_GRAVITY])
        for i in range(k):
            q[nv + 3 * i:nv + 3 * i + 3] -= prm[_W_FORCE] * f
        if use_cop and not point_feet and prm[_W_COP] > 0.0:
            Ac, bc = cop_task(points, cop)
            add_task(P, q, Ac, bc, np.full(2, prm[_W_COP]), nv, n)
    # qdd tasks: torso world roll / pitch on the plan's flywheel angles (yaw held), pelvis and
    # feet level, swing ankle on its trajectory
    J = rows[:n_rows]
    dJqd = rows_dot[:n_rows] @ qd
    b = np.empty(n_rows)
    w = np.empty(n_rows)
    b[0:3] = orientation_task(J[0:3], dJqd[0:3], qd, rpy(xmat[bodies[0]]),
                              np.array([ref_pos[3], ref_pos[4], 0.0]), np.array([ref_vel[3], ref_vel[4], 0.0]),
                              np.array([ref_acc[3], ref_acc[4], 0.0]), prm[_KP_TORSO], prm[_KD_TORSO])[1]
    w[0:3] = prm[_W_TORSO]
    b[3:6] = level_task(J[3:6], dJqd[3:6], qd, rpy(xmat[bodies[1]]), prm[_KP_LEVEL], prm[_KD_LEVEL])[1]
    w[3:6] = prm[_W_PELVIS]
    b[6:9] = level_task(J[6:9], dJqd[6:9], qd, rpy(xmat[bodies[2]]), prm[_KP_LEVEL], prm[_KD_LEVEL])[1]
    w[6:9] = prm[_W_FEET_LEVEL]
    b[9:12] = point_task(J[9:12], dJqd[9:12], qd, ankle, swing_target, swing_vel, prm[_KP_SWING],
                         prm[_KD_SWING], swing_acc)[1]
    w[9:12] = 0.0 if swing_down else prm[_W_SWING]
    if n_rows == 15:
        b[12:15] = level_task(J[12:15], dJqd[12:15], qd, rpy(xmat[bodies[3]]), prm[_KP_LEVEL], prm[_KD_LEVEL])[1]
        w[12:15] = prm[_W_FEET_LEVEL]
    add_task(P, q, J, b, w, 0, nv)
    # weak posture reference for legs and waist, firm for the arms (per-joint weights)
    b_post = posture_task(qpos[act_qpos], qd[act_dof], q_posture[act_qpos], prm[_KP_POSTURE], prm[_KD_POSTURE])
    add_joint_task(P, q, act_dof, b_post, posture_weight)

    # ---- constraints
    Afb, bfb = floating_base_dynamics(M, h, Jc)
    set_rows(A, lower, upper, n, rows_at[0], Afb, bfb, bfb)
    if k > 0:
        Acm, bcm = no_contact_motion(Jm, dJm, 3 * k)
        set_rows(A, lower, upper, n, rows_at[1], Acm, bcm, bcm)
    Ta, ta = actuator_torques(M, h, Jc, act_dof)
    At, up, lo = torque_limits(Ta, ta, tau_lim)
    set_rows(A, lower, upper, n, rows_at[2], At, up, lo)
    T[:, :] = Ta
    t[:] = ta
    if prm[_HORIZON] > 0.0:
        lo_q, hi_q = joint_range_limits(qpos[act_qpos], qd[act_dof], q_range, q_limited, prm[_HORIZON], 1e4)
        for i in range(act_dof.shape[0]):
            lower[act_dof[i]] = lo_q[i]
            upper[act_dof[i]] = hi_q[i]


@jit
def actuator_commands(tau, limits, qpos, qvel, act_qpos, act_dof, qdd, kp, kd, tick_times, held, ctrl):
    """The actuator commands of the ticks until the next solve (``QPTracker``): the QP's torques
    clipped to ``limits`` (``np.clip``), then ``ctrl(t) = c0 + t (c1 + t c2)`` with
    ``c0 = tau + K_p q_0 + K_d qd_0``, ``c1 = K_p qd_0 + K_d qdd``, ``c2 = 0.5 K_p qdd`` (the
    actuators subtract ``K_p q + K_d qd``). ``held`` receives the clipped torques."""
    for i in range(len(tau)):
        held[i] = min(max(tau[i], limits[i, 0]), limits[i, 1])
        q0, qd0 = qpos[act_qpos[i]], qvel[act_dof[i]]
        c0 = held[i] + kp[i] * q0 + kd[i] * qd0
        c1 = kp[i] * qd0 + kd[i] * qdd[i]
        c2 = 0.5 * kp[i] * qdd[i]
        for k in range(len(tick_times)):
            t = tick_times[k]
            ctrl[k, i] = c0 + t * (c1 + t * c2)


def parameters(config, mass: float, gravity: float) -> np.ndarray:
    """:func:`assemble`'s parameter vector from a :class:`~ipf_env.core.tracking_config.WBCConfig`."""
    values = {"mass": mass, "gravity": gravity}
    return np.array([float(values[k]) if k in values else float(getattr(config, k)) for k in PARAMETERS])
