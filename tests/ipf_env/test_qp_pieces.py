"""Each piece of the whole-body QP alone, against a direct computation of what it must mean."""

from __future__ import annotations

import numpy as np
import pytest

from ipf_env.coman.qp_pieces import (
    actuator_torques,
    centroidal_force_task,
    cop_task,
    floating_base_dynamics,
    friction_pyramids,
    joint_range_limits,
    no_contact_motion,
    normal_force_bounds,
    orientation_task,
    torque_limits,
)
from ipf_env.coman.qp_problem import WholeBodyProblem


def random_dynamics(rng, nv=8, k=2):
    A = rng.normal(size=(nv, nv))
    M = A @ A.T + nv * np.eye(nv)
    return M, rng.normal(size=nv), rng.normal(size=(3 * k, nv))


def test_friction_pyramid_accepts_the_cone_and_rejects_outside():
    nv, mu = 4, 0.7
    G, h = friction_pyramids(nv, 2, mu, stance_points=[0], min_normal=5.0)
    index, lo, hi = normal_force_bounds(nv, 2)

    def feasible(x):
        return bool(np.all(G @ x <= h + 1e-12) and np.all(x[index] >= lo) and np.all(x[index] <= hi))

    x = np.zeros(nv + 6)
    x[nv:] = [1.0, -2.0, 10.0, 0.0, 0.0, 3.0]  # |f_t| <= mu f_z on both points, 10 N on the stance point
    assert feasible(x)
    x[nv] = 7.5  # f_x > 0.7 * 10
    assert not feasible(x)
    x[nv] = 1.0
    x[nv + 4] = -2.2  # |f_y| > 0.7 * 3 on the second point
    assert not feasible(x)
    x[nv + 4] = 0.0
    x[nv + 2] = 4.0  # the stance point carries less than 5 N
    assert not feasible(x)
    x[nv + 2] = 10.0
    x[nv + 5] = -1.0  # pulling on the ground
    assert not feasible(x)
    assert list(index) == [nv + 2, nv + 5]


def test_cop_task_zero_exactly_for_forces_centred_on_the_cop():
    """Vertical corner forces whose force-weighted centre is the CoP have no moment about it."""
    corners = np.array([[0.13, 0.05, 0.0], [0.13, -0.05, 0.0], [-0.07, 0.05, 0.0], [-0.07, -0.05, 0.0]])
    fz = np.array([50.0, 30.0, 20.0, 60.0])
    cop = (fz[:, None] * corners).sum(axis=0) / fz.sum()
    A, b = cop_task(corners, cop)
    f = np.zeros(12)
    f[2::3] = fz
    np.testing.assert_allclose(A @ f, b, atol=1e-12)
    A2, _ = cop_task(corners, cop + np.array([0.01, 0.0, 0.0]))
    # about a point 1 cm ahead: (r x f)_y = r_z f_x - r_x f_z with r_x 1 cm shorter, +0.01 sum f_z
    assert (A2 @ f)[1] == pytest.approx(fz.sum() * 0.01) and (A2 @ f)[0] == pytest.approx(0.0, abs=1e-12)


def test_centroidal_force_is_mass_times_acceleration_plus_gravity():
    A, b = centroidal_force_task(3, 31.46, np.array([0.5, -0.2, 1.0]), 9.81)
    f = np.tile(b / 3, 3)
    np.testing.assert_allclose(A @ f, [31.46 * 0.5, -31.46 * 0.2, 31.46 * 10.81])


def test_floating_base_rows_and_torques_are_the_equations_of_motion(rng):
    """For qdd from M qdd + h = S^T tau + J_c^T f (any tau, f), the floating-base rows hold and the
    actuator torques come back as tau."""
    nv, k = 8, 2
    M, h, Jc = random_dynamics(rng, nv, k)
    dofs = np.arange(6, nv)
    tau = rng.normal(size=nv - 6)
    f = rng.normal(size=3 * k)
    S_tau = np.zeros(nv)
    S_tau[dofs] = tau
    qdd = np.linalg.solve(M, S_tau + Jc.T @ f - h)
    x = np.concatenate([qdd, f])
    A, b = floating_base_dynamics(M, h, Jc)
    np.testing.assert_allclose(A @ x, b, atol=1e-10)
    T, t = actuator_torques(M, h, Jc, dofs)
    np.testing.assert_allclose(T @ x + t, tau, atol=1e-10)
    A, up, lo = torque_limits(T, t, np.column_stack([tau - 0.1, tau + 0.1]))
    assert np.all(A @ x <= up) and np.all(A @ x >= lo)
    A, up, lo = torque_limits(T, t, np.column_stack([tau + 0.1, tau + 0.2]))
    assert np.any(A @ x < lo)


def test_no_contact_motion_is_zero_foot_acceleration(rng):
    J, dJ_qd = rng.normal(size=(3, 8)), rng.normal(size=3)
    A, b = no_contact_motion(J, dJ_qd, 6)
    qdd = np.linalg.lstsq(J, -dJ_qd, rcond=None)[0]
    np.testing.assert_allclose(A @ np.concatenate([qdd, np.zeros(6)]), b, atol=1e-12)


def test_joint_range_bound_reaches_the_limit_exactly_at_the_horizon():
    """At the upper acceleration bound, q + qd T + qdd T^2 / 2 lands exactly on the upper limit."""
    q, qd, T = np.array([0.2, -0.5]), np.array([1.0, 0.3]), 0.1
    rng_ = np.array([[-1.0, 0.5], [-0.6, 1.0]])
    lo, hi = joint_range_limits(q, qd, rng_, np.array([True, True]), T)
    np.testing.assert_allclose(q + qd * T + 0.5 * hi * T**2, rng_[:, 1])
    np.testing.assert_allclose(q + qd * T + 0.5 * lo * T**2, rng_[:, 0])
    lo_free, hi_free = joint_range_limits(q, qd, rng_, np.array([False, False]), T)
    assert np.all(hi_free == 1e4) and np.all(lo_free == -1e4)


def test_orientation_task_is_a_pd_on_the_angles(rng):
    J, dJ_qd, qd = np.eye(3), np.zeros(3), np.zeros(3)
    _, b = orientation_task(J, dJ_qd, qd, np.array([0.1, -0.2, 0.05]), np.zeros(3), np.zeros(3), np.zeros(3), 400.0, 40.0)
    np.testing.assert_allclose(b, [-40.0, 80.0, -20.0])


@pytest.mark.parametrize("solver", ["daqp", "quadprog"])
def test_problem_composes_tasks_and_constraints(solver):
    """min |x - b|^2 over x in R^3 (one task on all of x) s.t. x_0 + x_1 = 1, 0.1 <= x_1 - x_2 <= 0.2
    and x_2 <= -0.5: checked against the KKT conditions, solved independently by scipy's SLSQP.
    Both backends (DAQP's own interface, qpsolvers) give it."""
    from scipy.optimize import minimize

    qp = WholeBodyProblem(nv=3, n_points=0, blocks={"band": 1, "sum": 1}, equalities=("sum",), regularization=1e-12)
    b = np.array([1.0, 1.0, 1.0])
    for _ in range(2):  # a second solve on the same buffers starts from nothing
        qp.begin()
        qp.add_task("target", np.eye(3), b, 1.0, on="x")
        qp.set_rows("band", np.array([[0.0, 1.0, -1.0]]), np.array([0.2]), np.array([0.1]))
        qp.set_rows("sum", np.array([[1.0, 1.0, 0.0]]), np.array([1.0]))
        qp.add_bounds("cap", np.array([2]), np.array([-1e30]), np.array([-0.5]))
        x = qp.solve(solver)
    ref = minimize(lambda v: np.sum((v - b) ** 2), np.zeros(3), method="SLSQP",
                   constraints=[{"type": "eq", "fun": lambda v: v[0] + v[1] - 1.0},
                                {"type": "ineq", "fun": lambda v: 0.2 - (v[1] - v[2])},
                                {"type": "ineq", "fun": lambda v: (v[1] - v[2]) - 0.1},
                                {"type": "ineq", "fun": lambda v: -0.5 - v[2]}], tol=1e-12)
    np.testing.assert_allclose(x, ref.x, atol=1e-6)
    assert qp.tasks == ["target"]


def test_weighted_rows_and_joint_tasks_add_to_the_normal_equations(rng):
    """A task with one weight per row and a selection-matrix task equal the dense sum of squares."""
    qp = WholeBodyProblem(nv=4, n_points=0, blocks={}, equalities=(), regularization=1e-9)
    qp.begin()
    A, b, w = rng.normal(size=(3, 4)), rng.normal(size=3), np.array([0.5, 2.0, 1.0])
    qp.add_task("rows", A, b, w)
    qp.add_joint_task("joints", np.array([1, 3]), np.array([0.3, -0.2]), np.array([0.7, 0.1]))
    S = np.zeros((2, 4))
    S[0, 1] = S[1, 3] = 1.0
    P = 1e-9 * np.eye(4) + A.T @ np.diag(w) @ A + S.T @ np.diag([0.7, 0.1]) @ S
    q = -(A.T @ (w * b)) - S.T @ (np.array([0.7, 0.1]) * np.array([0.3, -0.2]))
    np.testing.assert_allclose(qp.P, P, atol=1e-12)
    np.testing.assert_allclose(qp.q, q, atol=1e-12)


def test_rpy_inverts_a_zyx_rotation(rng):
    """Roll, pitch, yaw of R = Rz(yaw) Ry(pitch) Rx(roll), built here from the three angles."""
    from ipf_env.coman.qp_pieces import rpy

    for _ in range(20):
        roll, pitch, yaw = rng.uniform(-1.2, 1.2, size=3)
        cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
        Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        np.testing.assert_allclose(rpy((Rz @ Ry @ Rx).ravel()), [roll, pitch, yaw], atol=1e-12)


def test_corner_jacobians_match_mujoco_at_each_corner(rng):
    """The sole corners' translational Jacobians, shifted from the sole centre's 6-D Jacobian,
    against MuJoCo's own Jacobian at each corner point (a random pose of COMAN)."""
    import mujoco

    from ipf_env.coman.model import index_model, scene_path
    from ipf_env.coman.qp_pieces import corner_jacobians

    m = mujoco.MjModel.from_xml_path(str(scene_path("flat")))
    d = mujoco.MjData(m)
    ix = index_model(m)
    d.qpos[7:] += rng.uniform(-0.3, 0.3, size=m.nq - 7)
    d.qpos[3:7] = [0.96, 0.1, -0.2, 0.15]
    d.qpos[3:7] /= np.linalg.norm(d.qpos[3:7])
    mujoco.mj_forward(m, d)
    box = next(g for g in ix.foot_geoms["L"] if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX)
    body = m.geom_bodyid[box]
    hx, hy, hz = m.geom_size[box]
    corners = np.array([[sx * hx, sy * hy, 0.0] for sx in (1, -1) for sy in (1, -1)])
    R = d.geom_xmat[box].reshape(3, 3)
    centre = d.geom_xpos[box] - hz * R[:, 2]
    Jp, Jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, Jp, Jr, centre, body)
    Jc, points = corner_jacobians(Jp, Jr, d.geom_xmat[box].copy(), centre, corners)
    for c in range(4):
        np.testing.assert_allclose(points[c], centre + R @ corners[c], atol=1e-12)
        J = np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, J, None, points[c], body)
        np.testing.assert_allclose(Jc[3 * c:3 * c + 3], J, atol=1e-10)
