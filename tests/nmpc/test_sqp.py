"""SQP convergence: KKT conditions at the converged point, checked independently of the solver."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import nnls

from nmpc import IPFState
from nmpc.mpc_qp import QPBuilder
from nmpc.sqp import solve_sqp
from tests.conftest import initial_state, problem_at


def kkt_residual(problem, X, tol=1e-7):
    """Relative stationarity residual with non-negative multipliers on the active constraints (NNLS)."""
    grad = problem.H @ X + problem.g
    q, J = problem.cop.values_and_jacobian(X)
    rows = []
    A, AX = problem.A_lin, problem.A_lin @ X
    scale_lin = np.maximum(1.0, np.abs(problem.lin_hi))
    for i in range(A.shape[0]):
        if AX[i] >= problem.lin_hi[i] - tol * scale_lin[i]:
            rows.append(A[i])
        if AX[i] <= problem.lin_lo[i] + tol * scale_lin[i]:
            rows.append(-A[i])
    for i in range(len(q)):
        if q[i] >= -1e-6:
            rows.append(J[i])
    free = ~problem.fixed
    for k in np.nonzero(free)[0]:
        e = np.zeros_like(X)
        e[k] = 1.0
        if X[k] >= problem.ub[k] - 1e-9:
            rows.append(e)
        if X[k] <= problem.lb[k] + 1e-9:
            rows.append(-e)
    G = np.array(rows).T[free] if rows else np.zeros((free.sum(), 0))
    # column scaling so that NNLS is well conditioned
    norms = np.linalg.norm(G, axis=0)
    norms[norms == 0] = 1
    mu, res = nnls(G / norms, -grad[free], maxiter=20000)
    return res / max(np.linalg.norm(grad[free]), 1e-12), q, AX


@pytest.mark.parametrize("push", [0.0, 0.4])
def test_sqp_converges_to_kkt_point(finite_config, walking_gait, push):
    """Run to convergence (max rule): the point is feasible and satisfies KKT with mu >= 0."""
    cfg = finite_config.with_sqp(max_iterations=50, termination="max", tolerance=1e-10)
    st, _ = initial_state(cfg, walking_gait)
    st = IPFState(st.com, st.com_vel + np.array([push, 0.5 * push, 0.0]), st.angles, st.angle_rates)
    ctl, problem = problem_at(cfg, walking_gait, 0.4, st)
    builder = QPBuilder(problem.structure, problem.H)
    X0 = np.zeros(problem.layout.n_total)
    X0[problem.fixed] = problem.lb[problem.fixed]
    r = solve_sqp(problem, X0, builder, 50, 1e-10, "max", "daqp")
    assert r.status == "converged", r
    rel, q, AX = kkt_residual(problem, r.X)
    assert np.all(q <= 1e-7)
    assert np.all(AX <= problem.lin_hi + 1e-8) and np.all(AX >= problem.lin_lo - 1e-8)
    assert rel < 1e-5
    if push > 0:
        assert np.max(q) > -1e-6  # the push makes a CoP constraint active: a nonlinear problem


def test_sqp_matches_an_independent_qp_solve_when_cop_is_loose(finite_config, walking_gait):
    """With a very wide CoP box the QCQP is a QP: the scaled SQP equals Clarabel on the unscaled QP."""
    import qpsolvers

    cfg = finite_config.with_cop(x={"low": -5.0, "high": 5.0}, y={"low": -5.0, "high": 5.0})
    ctl, problem = problem_at(cfg, walking_gait, 0.4)
    builder = QPBuilder(problem.structure, problem.H)
    X0 = np.zeros(problem.layout.n_total)
    X0[problem.fixed] = problem.lb[problem.fixed]
    r = solve_sqp(problem, X0, builder, 10, 1e-12, "max", "daqp")
    assert np.all(problem.cop.values(r.X) < -1e-3)  # the CoP constraints are indeed inactive
    A = problem.A_lin
    G = np.vstack([A, -A])
    h = np.concatenate([problem.lin_hi, -problem.lin_lo])
    from scipy import sparse

    x = qpsolvers.solve_qp(sparse.csc_matrix(problem.H), problem.g, sparse.csc_matrix(G), h, lb=problem.lb,
                           ub=problem.ub, solver="clarabel",
                           tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    assert x is not None
    assert problem.cost(r.X) == pytest.approx(problem.cost(x), rel=1e-7, abs=1e-6)
    np.testing.assert_allclose(r.X, x, atol=1e-4)
