"""CoP constraints (eq. 9, 17-18) and DCM rows against direct evaluations of the paper's equations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import problem_at


def direct_cop_terms(problem, X):
    """Recurse eq. 2 and evaluate eq. 1 directly for every interval start."""
    cfg = problem.config
    lay = problem.layout
    n_h, dt = lay.n_h, cfg.horizon.dt
    m, g = cfg.model.mass, cfg.model.gravity
    Ix, Iy = cfg.model.inertia_x, cfg.model.inertia_y
    gs = problem.gait_state
    T = 0.8
    acc = X[: 5 * n_h].reshape(5, n_h)
    fh = np.column_stack([X[lay.foothold(a)] for a in range(3)])
    xi_xl, xi_xu, xi_yl, xi_yu = X[lay.slack]
    st = problem.state
    pos = np.array([st.channel(c)[0] for c in range(5)])
    vel = np.array([st.channel(c)[1] for c in range(5)])
    rows = {"xu": [], "xl": [], "yu": [], "yl": []}
    for i in range(n_h):
        t = i * dt
        if t < gs.time_remaining - 1e-9:
            d = gs.support
        else:
            d = fh[int(math.floor((t - gs.time_remaining) / T + 1e-9))]
        a = acc[:, i]
        gz = g + a[2]
        px = pos[0] - (pos[2] - d[2]) / gz * a[0] - Iy * a[4] / (m * gz)
        py = pos[1] - (pos[2] - d[2]) / gz * a[1] + Ix * a[3] / (m * gz)
        rows["xu"].append(gz * (px - d[0] - (cfg.cop.x.high + xi_xu)))
        rows["xl"].append(-gz * (px - d[0] - (cfg.cop.x.low + xi_xl)))
        rows["yu"].append(gz * (py - d[1] - (cfg.cop.y.high + xi_yu)))
        rows["yl"].append(-gz * (py - d[1] - (cfg.cop.y.low + xi_yl)))
        pos = pos + vel * dt + 0.5 * a * dt * dt
        vel = vel + a * dt
    return np.concatenate([rows["xu"], rows["xl"], rows["yu"], rows["yl"]])


def random_X(problem, rng):
    lay = problem.layout
    X = np.zeros(lay.n_total)
    X[: 5 * lay.n_h] = rng.normal(size=5 * lay.n_h) * 2.0
    X[lay.acc(2)] = rng.uniform(-3, 3, size=lay.n_h)
    refs = problem.foothold_refs
    for a in range(3):
        X[lay.foothold(a)] = refs[:, a] + rng.normal(size=lay.n_f) * 0.05
    X[lay.slack] = [-0.01, 0.02, -0.005, 0.015] * rng.uniform(0, 1, size=4)
    return X


@pytest.mark.parametrize("time_in_gait", [0.0, 0.3, 0.45, 0.75])
def test_cop_constraint_equals_eq1(finite_config, walking_gait, rng, time_in_gait):
    """q(X) equals (g + cdd_z)(p - d - bound - xi) with p from eq. 1 at random X."""
    _, problem = problem_at(finite_config, walking_gait, time_in_gait)
    for _ in range(10):
        X = random_X(problem, rng)
        np.testing.assert_allclose(problem.cop.values(X), direct_cop_terms(problem, X), rtol=1e-10, atol=1e-10)


def test_quadratic_form_matches(finite_config, walking_gait, rng):
    """The (V, v, sigma) form of eq. 13 gives the same values as the bilinear evaluation."""
    _, problem = problem_at(finite_config, walking_gait, 0.3)
    X = random_X(problem, rng)
    q = problem.cop.values(X)
    for row in range(len(q)):
        V, v, sigma = problem.cop.quadratic_form(row)
        np.testing.assert_allclose(V, V.T)
        assert X @ V @ X + v @ X + sigma == pytest.approx(q[row], rel=1e-10, abs=1e-10)


def test_linearisation_matches_finite_differences(finite_config, walking_gait, rng):
    """The Jacobian used by the SQP equals central finite differences of q(X)."""
    _, problem = problem_at(finite_config, walking_gait, 0.45)
    X = random_X(problem, rng)
    _, J = problem.cop.values_and_jacobian(X)
    eps = 1e-6
    J_fd = np.zeros_like(J)
    for k in range(len(X)):
        e = np.zeros_like(X)
        e[k] = eps
        J_fd[:, k] = (problem.cop.values(X + e) - problem.cop.values(X - e)) / (2 * eps)
    np.testing.assert_allclose(J, J_fd, atol=1e-6, rtol=1e-6)


def test_dcm_row_matches_definition(finite_config, walking_gait, rng):
    """The DCM-offset row equals c(k_i) + cdot(k_i)/omega - d_1 integrated to the step end."""
    _, problem = problem_at(finite_config, walking_gait, 0.25)
    X = random_X(problem, rng)
    lay = problem.layout
    st = problem.state
    omega = finite_config.model.omega
    t_end = problem.gait_state.time_remaining
    dt = finite_config.horizon.dt
    for axis in (0, 1):
        u = X[lay.acc(axis)]
        x, v, t = st.com[axis], st.com_vel[axis], 0.0
        h = 1e-4
        while t < t_end - 1e-12:
            a = u[int((t + 0.5 * h) / dt)]
            x, v, t = x + v * h + 0.5 * a * h * h, v + a * h, t + h
        expected = x + v / omega - X[lay.foothold(axis).start]
        row = problem.A_lin[5 * lay.n_h + axis]
        sx = problem.structure.lin_state_x[5 * lay.n_h + axis]
        got = row @ X + sx @ [st.com[axis], st.com_vel[axis]]
        assert got == pytest.approx(expected, abs=1e-9)


def test_angle_rows_bound_midpoints(finite_config, walking_gait):
    """Body-angle rows exist at the end and the middle of each interval, mirrored roll by side."""
    _, problem = problem_at(finite_config, walking_gait, 0.3)
    names = problem.structure.lin_names
    assert sum(n.startswith("roll") for n in names) == 2 * problem.layout.n_h
    lim = finite_config.limits
    b = problem.structure.lin_bounds
    first_roll = names.index("roll[0]")
    assert tuple(b[first_roll]) == (lim.roll.low, lim.roll.high)  # left stance


def test_constraint_rows_are_named_blocks(finite_config, walking_gait):
    """The linear rows come in named, contiguous blocks covering A_lin; each block's rows act on
    the variables its name says (a reordering of rows cannot go unnoticed by build_problem)."""
    _, problem = problem_at(finite_config, walking_gait, 0.3)
    st, lay = problem.structure, problem.layout
    rows = st.rows
    names = [b for b, _ in rows.blocks]
    assert names == ["height", "roll", "pitch", "dcm_x", "dcm_y", "step_x", "step_y"]
    assert sum(r.stop - r.start for _, r in rows.blocks) == st.A_lin.shape[0]
    n_h, n_f = lay.n_h, lay.n_f
    sizes = {"height": n_h, "roll": 2 * n_h, "pitch": 2 * n_h, "dcm_x": 1, "dcm_y": 1, "step_x": n_f, "step_y": n_f}
    for block, size in sizes.items():
        r = rows[block]
        assert r.stop - r.start == size, block
        used = np.nonzero(np.abs(st.A_lin[r]).sum(axis=0))[0]
        allowed = {"height": lay.acc(2), "roll": lay.acc(3), "pitch": lay.acc(4), "step_x": lay.foothold(0),
                   "step_y": lay.foothold(1)}.get(block)
        if allowed is not None:
            assert allowed.start <= used.min() and used.max() < allowed.stop, block
    # the first step_x row bounds d_x,1 - support_x: its bounds are shifted by the support
    i = rows["step_x"].start
    assert problem.lin_lo[i] == pytest.approx(st.lin_bounds[i, 0] + problem.gait_state.support[0])
    np.testing.assert_allclose(problem.dcm_bounds[0], st.lin_bounds[rows["dcm_x"].start])
    with pytest.raises(KeyError, match="no constraint block"):
        rows["cop"]
