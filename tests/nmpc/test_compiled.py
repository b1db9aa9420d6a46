"""The compiled SQP kernels against the NumPy expressions they replace, bit for bit, and the
unscaled SQP (which builds its QPs in NumPy) against the scaled one."""

from __future__ import annotations

import numpy as np
import pytest

from nmpc import IPFState
from nmpc.compiled import cop_values_and_jacobian, pairwise_sum, row_norms, take_step
from nmpc.mpc_qp import QPBuilder
from nmpc.sqp import solve_sqp
from tests.conftest import initial_state, problem_at


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 57, 128, 129, 136, 300, 1031, 5000])
def test_pairwise_sum_and_row_norms_are_numpys_bit_for_bit(rng, n):
    x = rng.standard_normal(n) * 10.0 ** rng.uniform(-4, 4, n)
    assert pairwise_sum(x, 0, n) == np.add.reduce(x)
    if n:
        M = rng.standard_normal((5, n)) * 10.0 ** rng.uniform(-4, 4, (5, 1))
        assert np.array_equal(row_norms(M), np.linalg.norm(M, axis=1))


@pytest.fixture
def pushed_problem(finite_config, walking_gait):
    st, _ = initial_state(finite_config, walking_gait)
    st = IPFState(st.com, st.com_vel + np.array([0.4, 0.2, 0.0]), st.angles, st.angle_rates)
    _, problem = problem_at(finite_config, walking_gait, 0.4, st)
    return problem


def test_cop_kernel_is_the_numpy_expression(pushed_problem, rng):
    c = pushed_problem.cop
    X = rng.standard_normal(pushed_problem.layout.n_total) * 0.1
    q_ref, J_ref = c.values_and_jacobian(X)
    cols = np.nonzero(~pushed_problem.fixed)[0]
    q, J = cop_values_and_jacobian(X, c.LA, c.l0, c.BA, c.b0, c.CA, c.c0, c.EA, c.FA, c.sign, cols)
    assert np.array_equal(q, q_ref) and np.array_equal(J, J_ref[:, cols])
    # and the Jacobian is the derivative of the values (central differences; q is quadratic in X)
    e = 1e-6
    for j in rng.choice(cols, 8, replace=False):
        d = np.zeros_like(X)
        d[j] = e
        np.testing.assert_allclose((c.values(X + d) - c.values(X - d)) / (2 * e), J_ref[:, j], atol=1e-6)


def test_build_and_step_kernels_are_the_numpy_expressions(pushed_problem, rng):
    """The scaled QP of an iterate, written out in NumPy (eq. in nmpc/mpc_qp.py), against the kernel."""
    p = pushed_problem
    b = QPBuilder(p.structure, p.H)
    X = p.clip_to_bounds(rng.standard_normal(p.layout.n_total) * 0.1)
    qp = b.build(p, X)
    free = b.free
    q_val, J = p.cop.values_and_jacobian(X)
    grad = (p.H @ X + p.g)[free]
    AX = p.A_lin @ X
    JT = J[:, free] @ b.T
    jn = np.maximum(np.linalg.norm(JT, axis=1), 1e-300)
    h = np.concatenate([(X[b._lo_idx] - p.lb[b._lo_idx]) / b._lo_norm, (p.ub[b._hi_idx] - X[b._hi_idx]) / b._hi_norm,
                        (p.lin_hi - AX) / b._lin_norm, (AX - p.lin_lo) / b._lin_norm, -q_val / jn])
    assert np.array_equal(qp.G[b._cop_row0:], JT / jn[:, None])
    assert np.array_equal(qp.h, h)
    assert np.array_equal(qp.q, b.T.T @ grad)
    # the step: dX_free = T z, eq. 12 over the blocks with free variables
    z = rng.standard_normal(len(free))
    dX = np.zeros_like(X)
    dX[free] = b.T @ z
    X_new, term = b.step(X, z, "min")
    assert np.array_equal(X_new, X + dX)
    per_block = [np.abs(dX[blk]).max() for blk in b.blocks]
    assert term == min(per_block)
    assert b.step(X, z, "max")[1] == max(per_block)
    # take_step with identity scaling is the plain step
    I = np.eye(len(free))
    X2, _ = take_step(X, z, I, free, b._block_index, b._block_starts, True)
    dX[free] = z
    assert np.array_equal(X2, X + dX)


def test_unscaled_sqp_reaches_the_scaled_solution(pushed_problem):
    """sqp.scale false (the paper's plain QP in dX, built in NumPy) and true converge to the same
    point."""
    p = pushed_problem
    X0 = np.zeros(p.layout.n_total)
    X0[p.fixed] = p.lb[p.fixed]
    scaled = solve_sqp(p, X0, QPBuilder(p.structure, p.H, scale=True), 30, 1e-10, "max", "daqp")
    plain = solve_sqp(p, X0, QPBuilder(p.structure, p.H, scale=False), 30, 1e-10, "max", "daqp")
    assert scaled.status == plain.status == "converged"
    np.testing.assert_allclose(plain.X, scaled.X, atol=1e-6)


def test_cost_hessian_kernel_is_the_numpy_expression(finite_config, walking_gait):
    """H of eq. 4 from the compiled blocks equals the per-channel NumPy sum, bit for bit, for
    Table II and for rescaled weights."""
    from nmpc.cost import cost_hessian

    ctl, _ = problem_at(finite_config, walking_gait)
    lay, pred = ctl.layout, ctl.pred
    for cfg in (finite_config, finite_config.with_weights(finite_config.weights.scaled({"alpha_cx": 3.7,
                                                                                         "lambda_xi": 0.01}))):
        w = cfg.weights
        ref = np.zeros((lay.n_total, lay.n_total))
        PtP, VtV = pred.P_pu.T @ pred.P_pu, pred.P_vu.T @ pred.P_vu
        for c, name in enumerate(("cx", "cy", "cz", "theta_r", "theta_p")):
            s = lay.acc(c)
            ref[s, s] = (getattr(w, f"alpha_{name}") * PtP + getattr(w, f"beta_{name}") * VtV
                         + getattr(w, f"gamma_{name}") * np.eye(lay.n_h))
        for axis, weight in ((0, w.delta_dx), (1, w.delta_dy)):
            ref[lay.foothold(axis), lay.foothold(axis)] = weight * np.eye(lay.n_f)
        ref[lay.slack, lay.slack] = w.lambda_xi * np.eye(4)
        assert np.array_equal(cost_hessian(cfg, lay, pred), ref)


def test_scaling_kernels_are_the_numpy_expressions(pushed_problem, rng):
    """The QP scaling of a weight set (``sqp.scale``: ``T = D R^-1``, ``D H D = R^T R``), its bound
    rows and a builder's constant rows, from the compiled kernels, equal the NumPy expressions bit
    for bit, for Table II and for random log-weights (a scheduler changes them every step); and T
    scales the cost to the identity (``T^T H T = I``)."""
    from scipy.linalg.lapack import dtrtrs

    from nmpc.cost import cost_hessian
    from nmpc.prediction import PredictionMatrices

    p = pushed_problem
    ix = p.structure.cache["qp_index"]
    cfg = p.config
    pred = PredictionMatrices.build(cfg.horizon.dt, cfg.horizon.n_samples)
    names = list(cfg.weights.as_dict())
    for trial in range(4):
        factors = {} if trial == 0 else {k: 10.0 ** rng.uniform(-2, 2) for k in names}
        H = cost_hessian(cfg.with_weights(cfg.weights.scaled(factors)), p.layout, pred)
        b = QPBuilder(p.structure, H)
        free = ix.free
        Hf = H[np.ix_(free, free)]
        D = 1.0 / np.sqrt(np.maximum(np.diag(Hf), 1e-300))
        R = np.linalg.cholesky(D[:, None] * Hf * D[None, :]).T
        T = D[:, None] * dtrtrs(R, np.eye(len(free)), lower=0, trans=0, unitdiag=0)[0]
        assert np.array_equal(b.T, T) and b.T.flags["F_CONTIGUOUS"] == T.flags["F_CONTIGUOUS"]
        lo, hi = -T[ix.keep_lo], T[ix.keep_hi]
        assert np.array_equal(b._lo_norm, np.linalg.norm(lo, axis=1))
        assert np.array_equal(b._hi_norm, np.linalg.norm(hi, axis=1))
        AT = ix.A_free @ T
        norm = np.maximum(np.linalg.norm(AT, axis=1), 1e-300)
        AT /= norm[:, None]
        G = np.vstack([lo / np.linalg.norm(lo, axis=1)[:, None], hi / np.linalg.norm(hi, axis=1)[:, None], AT, -AT])
        assert np.array_equal(b._lin_norm, norm) and np.array_equal(b.G[:b._cop_row0], G)
        np.testing.assert_allclose(T.T @ Hf @ T, np.eye(len(free)), atol=1e-9)
