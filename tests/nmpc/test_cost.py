"""Eq. 4 evaluated directly, term by term, against the QP cost ``1/2 X'HX + g'X``.

The direct evaluation recurses eq. 2 sample by sample (no prediction matrices) and sums
the paper's squares; only the references (eq. 6-8, tested in ``test_references``) are
taken from the problem. Random weights make every weight distinct, so a weight applied to
the wrong channel or term shows.
"""

from __future__ import annotations

import numpy as np
import pytest

from nmpc import IPFState
from nmpc.config import WEIGHT_NAMES, Weights
from tests.conftest import initial_state, problem_at

CHANNELS = ("cx", "cy", "cz", "theta_r", "theta_p")


def direct_cost(problem, X: np.ndarray) -> float:
    """Eq. 4: sum over channels of alpha/2 |x - x_ref|^2 + beta/2 |xdot|^2 + gamma/2 |xddot|^2,
    plus delta/2 |d - d_ref|^2 over footholds and lambda/2 |xi|^2 over the four slacks."""
    w = problem.config.weights
    lay = problem.layout
    dt = problem.config.horizon.dt
    ref = np.zeros((lay.n_h, 5))
    ref[:, :3] = problem.com_ref  # body-angle references are 0 (Sec. III-C)
    f = 0.0
    for c, name in enumerate(CHANNELS):
        x, v = problem.state.channel(c)
        alpha, beta, gamma = (getattr(w, f"{k}_{name}") for k in ("alpha", "beta", "gamma"))
        for i, u in enumerate(X[lay.acc(c)]):
            x, v = x + v * dt + 0.5 * u * dt * dt, v + u * dt  # eq. 2
            f += 0.5 * alpha * (x - ref[i, c]) ** 2 + 0.5 * beta * v**2 + 0.5 * gamma * u**2
    for axis, delta in ((0, w.delta_dx), (1, w.delta_dy)):
        f += 0.5 * delta * np.sum((X[lay.foothold(axis)] - problem.foothold_refs[:, axis]) ** 2)
    f += 0.5 * w.lambda_xi * np.sum(X[lay.slack] ** 2)
    return float(f)


def random_weights(rng: np.random.Generator) -> Weights:
    """Every weight distinct, log-uniform over 1 .. 1e4 (ratios like Table II's, not equal)."""
    return Weights(**{name: float(10.0 ** rng.uniform(0.0, 4.0)) for name in WEIGHT_NAMES})


def moving_state(config, gait, rng) -> IPFState:
    """A state with non-zero velocities, angles and rates in every channel."""
    st, _ = initial_state(config, gait)
    return IPFState(st.com + rng.normal(0, 0.01, 3), rng.normal(0, 0.3, 3), rng.normal(0, 0.05, 2),
                    rng.normal(0, 0.5, 2))


@pytest.mark.parametrize("time_in_gait", [0.05, 0.4, 0.75])
def test_qp_cost_is_eq4_up_to_a_constant(finite_config, walking_gait, time_in_gait, rng):
    cfg = finite_config.with_weights(random_weights(rng))
    _, problem = problem_at(cfg, walking_gait, time_in_gait, moving_state(cfg, walking_gait, rng))
    n = problem.layout.n_total
    X0 = np.zeros(n)
    c = direct_cost(problem, X0)  # the constant the QP drops
    assert problem.cost(X0) == 0.0
    for _ in range(5):
        X = rng.normal(0.0, 1.0, n)
        assert problem.cost(X) + c == pytest.approx(direct_cost(problem, X), rel=1e-10, abs=1e-9)


def test_each_term_of_eq4_enters_the_qp(finite_config, walking_gait, rng):
    """Term by term: with one weight non-negligible at a time, the QP cost still equals eq. 4.

    A weight that reaches the QP through the wrong term (e.g. alpha_cx in the c_y channel, or
    a velocity term missing from the gradient) passes the all-weights test only by luck; here
    each weight alone carries the cost.
    """
    st = moving_state(finite_config, walking_gait, rng)
    X = rng.normal(0.0, 1.0, 60)
    for name in WEIGHT_NAMES:
        weights = Weights(**{k: (1.0 if k == name else 1e-9) for k in WEIGHT_NAMES})
        cfg = finite_config.with_weights(weights)
        _, problem = problem_at(cfg, walking_gait, 0.4, st)
        assert problem.layout.n_total == X.size
        c = direct_cost(problem, np.zeros(X.size))
        assert problem.cost(X) + c == pytest.approx(direct_cost(problem, X), rel=1e-9, abs=1e-12), name
