"""The QP of one SQP iteration, built as a :class:`qpsolvers.Problem`.

At the iterate ``X_k`` the step ``dX`` solves

    min  0.5 dX^T H dX + (H X_k + g)^T dX
    s.t. lo - A X_k <= A dX <= hi - A X_k                  (linear constraints)
         q(X_k) + J(X_k) dX <= 0                           (linearised CoP, eq. 17)
         lb - X_k <= dX <= ub - X_k                        (bounds)

over the variables that are not pinned (``lb == ub``). Table II's weights span 10 to 1e9,
so the QP is scaled before it reaches the solver: ``dX = D z`` with the Jacobi scaling
``D = diag(H)^(-1/2)`` (unit Hessian diagonal) and every inequality row normalised to unit
norm. This is what lets Goldfarb-Idnani (quadprog) and first-order (OSQP) backends solve
what they otherwise report as inconsistent or inaccurate.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import qpsolvers

from .exceptions import ConfigError
from .mpc_problem import MPCProblem


@dataclass(frozen=True)
class QPScaling:
    """Variable scaling and the free-variable index shared by every iteration of a tick."""

    free: np.ndarray  # indices of the free variables
    D: np.ndarray  # (n_free,) variable scale
    P: np.ndarray  # scaled Hessian D H D on the free variables
    A_lin: np.ndarray  # scaled, row-normalised linear rows (free columns)
    lin_norm: np.ndarray  # their norms before normalisation
    lin_lo_finite: np.ndarray  # masks of the finite sides
    lin_hi_finite: np.ndarray


def qp_scaling(problem: MPCProblem, scale: bool = True) -> QPScaling:
    free = np.nonzero(~problem.fixed)[0]
    Hf = problem.H[np.ix_(free, free)]
    D = 1.0 / np.sqrt(np.maximum(np.diag(Hf), 1e-12)) if scale else np.ones(len(free))
    P = D[:, None] * Hf * D[None, :]
    A = problem.A_lin[:, free] * D[None, :]
    norm = np.linalg.norm(A, axis=1) if scale else np.ones(A.shape[0])
    norm = np.where(norm > 0.0, norm, 1.0)
    A = A / norm[:, None]
    return QPScaling(free, D, P, A, norm, np.isfinite(problem.lin_lo), np.isfinite(problem.lin_hi))


def build_sqp_qp(problem: MPCProblem, X: np.ndarray, scaling: QPScaling, scale: bool = True) -> qpsolvers.Problem:
    """The QP (in the scaled step ``z``) at the iterate ``X``."""
    free, D = scaling.free, scaling.D
    q_val, J = problem.cop.values_and_jacobian(X)
    Xf = X[free]
    grad = problem.H @ X + problem.g
    q = D * grad[free]
    # linear rows, both sides, in the scaled step
    AX = problem.A_lin @ X
    up = (problem.lin_hi - AX) / scaling.lin_norm
    lo = (problem.lin_lo - AX) / scaling.lin_norm
    Jf = J[:, free] * D[None, :]
    jn = np.linalg.norm(Jf, axis=1) if scale else np.ones(J.shape[0])
    jn = np.where(jn > 0.0, jn, 1.0)
    G = np.vstack([scaling.A_lin, -scaling.A_lin, Jf / jn[:, None]])
    h = np.concatenate([up, -lo, -q_val / jn])
    lb = (problem.lb[free] - Xf) / D
    ub = (problem.ub[free] - Xf) / D
    return qpsolvers.Problem(scaling.P, q, G, h, lb=lb, ub=ub)


def check_backend(name: str) -> str:
    if name not in qpsolvers.available_solvers:
        raise ConfigError(f"sqp.backend = {name!r} is not an installed qpsolvers backend; "
                          f"available: {qpsolvers.available_solvers}")
    return name


#: Backends that only take sparse matrices (they would convert, with a warning, every call).
_SPARSE_ONLY = frozenset(qpsolvers.sparse_solvers) - frozenset(qpsolvers.dense_solvers)


def solve_qp(qp: qpsolvers.Problem, backend: str) -> tuple[np.ndarray | None, str]:
    """Solve through qpsolvers; returns ``(z, status)``, ``z`` None on failure."""
    try:
        if backend in _SPARSE_ONLY:
            from scipy import sparse

            qp = qpsolvers.Problem(sparse.csc_matrix(qp.P), qp.q, sparse.csc_matrix(qp.G), qp.h, lb=qp.lb, ub=qp.ub)
            with warnings.catch_warnings():  # their status warnings are reported through the plan
                warnings.simplefilter("ignore")
                solution = qpsolvers.solve_problem(qp, solver=backend)
        else:
            solution = qpsolvers.solve_problem(qp, solver=backend)
    except Exception as e:  # a backend error inside a control loop is a failed QP, not a crash
        return None, f"error: {type(e).__name__}: {e}"
    if not solution.found or solution.x is None or not np.all(np.isfinite(solution.x)):
        return None, "infeasible or failed"
    return solution.x, "solved"
