"""The QP of one SQP iteration, built as a :class:`qpsolvers.Problem`.

At the iterate ``X_k`` the step ``dX`` solves

    min  0.5 dX^T H dX + (H X_k + g)^T dX
    s.t. lo - A X_k <= A dX <= hi - A X_k                  (linear constraints)
         q(X_k) + J(X_k) dX <= 0                           (linearised CoP, eq. 17)
         lb - X_k <= dX <= ub - X_k                        (bounds)

over the variables that are not pinned (``lb == ub``).

**Scaling** (``sqp.scale: true``, the default). Table II's weights span 10 to 1e9, so the
QP is preconditioned before it reaches a solver: with the Jacobi scaling
``D = diag(H)^(-1/2)`` and the Cholesky factor ``D H D = R^T R``, the step is written
``dX = D R^-1 w`` so that the Hessian becomes the identity, and every inequality row is
normalised to unit norm. This is what lets Goldfarb-Idnani (quadprog) and first-order
(OSQP) backends solve QPs they report as inconsistent or inaccurate unscaled, and it is
also the fast path: the transformed bound and linear rows depend only on the timing, so
they are computed once per (time-in-step, side) and reused by every iteration and tick;
only the CoP rows change between iterations. Bounds that the paper leaves open (numerical
safeguards of 1e3) are dropped from the QP.

``sqp.scale: false`` gives the plain formulation in ``dX`` (as the paper solved it).
"""

from __future__ import annotations

import warnings

import numpy as np
import qpsolvers
from scipy.linalg import solve_triangular

from .exceptions import ConfigError
from .mpc_problem import MPCProblem, ProblemStructure

#: Bounds at or beyond this magnitude are safeguards, not constraints (see mpc_problem._BIG_*).
_OPEN_BOUND = 1.0e2
#: Backends that only take sparse matrices (they would convert, with a warning, every call).
_SPARSE_ONLY = frozenset(qpsolvers.sparse_solvers) - frozenset(qpsolvers.dense_solvers)


class QPBuilder:
    """Builds the SQP's QPs for one problem structure and weight set (cached by the controller)."""

    def __init__(self, structure: ProblemStructure, H: np.ndarray, scale: bool = True) -> None:
        lay = structure.layout
        lb, ub = structure.acc_lb, structure.acc_ub
        fixed = structure.pinned.copy()
        self.fixed = fixed
        self.free = np.nonzero(~fixed)[0]
        self.scale = scale
        self.blocks = tuple(b for b in lay.blocks if not fixed[b].all())
        free = self.free
        n = len(free)
        Hf = H[np.ix_(free, free)]
        A = structure.A_lin[:, free]
        self._A = structure.A_lin
        self._nq = structure.cop_sign.shape[0]
        if not scale:
            self.T = None
            self.P = Hf
            self.G = np.empty((2 * A.shape[0] + self._nq, n))
            self.G[: A.shape[0]] = A
            self.G[A.shape[0]: 2 * A.shape[0]] = -A
            self._cop_row0 = 2 * A.shape[0]
            return
        D = 1.0 / np.sqrt(np.maximum(np.diag(Hf), 1e-300))
        R = np.linalg.cholesky(D[:, None] * Hf * D[None, :]).T  # D H D = R^T R
        T = D[:, None] * solve_triangular(R, np.eye(n), lower=False)  # dX_free = T w
        self.T = T
        self.P = np.eye(n)
        # bound rows that can bind: the structural bounds within the open-bound limit, plus
        # the landing-point bounds of the first foothold, which are set per tick
        is_d1 = np.zeros(len(lb), bool)
        is_d1[[lay.foothold(0).start, lay.foothold(1).start]] = True
        keep_lo = (lb[free] > -_OPEN_BOUND) | is_d1[free]
        keep_hi = (ub[free] < _OPEN_BOUND) | is_d1[free]
        self._lo_idx = free[keep_lo]
        self._hi_idx = free[keep_hi]
        rows_lo = -T[keep_lo]
        rows_hi = T[keep_hi]
        self._lo_norm = np.linalg.norm(rows_lo, axis=1)
        self._hi_norm = np.linalg.norm(rows_hi, axis=1)
        AT = A @ T
        self._lin_norm = np.maximum(np.linalg.norm(AT, axis=1), 1e-300)
        AT /= self._lin_norm[:, None]
        n_lo, n_hi, n_lin = len(rows_lo), len(rows_hi), AT.shape[0]
        self.G = np.empty((n_lo + n_hi + 2 * n_lin + self._nq, n))
        self.G[:n_lo] = rows_lo / self._lo_norm[:, None]
        self.G[n_lo: n_lo + n_hi] = rows_hi / self._hi_norm[:, None]
        self.G[n_lo + n_hi: n_lo + n_hi + n_lin] = AT
        self.G[n_lo + n_hi + n_lin: n_lo + n_hi + 2 * n_lin] = -AT
        self._cop_row0 = n_lo + n_hi + 2 * n_lin
        self._TA_cache = None

    def build(self, problem: MPCProblem, X: np.ndarray) -> qpsolvers.Problem:
        """The QP at the iterate ``X`` (in the step variable of this builder)."""
        free = self.free
        q_val, J = problem.cop.values_and_jacobian(X)
        grad = (problem.H @ X + problem.g)[free]
        AX = self._A @ X
        Jf = J[:, free]
        c0 = self._cop_row0
        if self.T is None:
            self.G[c0:] = Jf
            h = np.concatenate([problem.lin_hi - AX, AX - problem.lin_lo, -q_val])
            return qpsolvers.Problem(self.P, grad, self.G, h, lb=problem.lb[free] - X[free],
                                     ub=problem.ub[free] - X[free])
        JT = Jf @ self.T
        jn = np.maximum(np.linalg.norm(JT, axis=1), 1e-300)
        self.G[c0:] = JT / jn[:, None]
        h = np.concatenate([
            (X[self._lo_idx] - problem.lb[self._lo_idx]) / self._lo_norm,
            (problem.ub[self._hi_idx] - X[self._hi_idx]) / self._hi_norm,
            (problem.lin_hi - AX) / self._lin_norm,
            (AX - problem.lin_lo) / self._lin_norm,
            -q_val / jn,
        ])
        return qpsolvers.Problem(self.P, self.T.T @ grad, self.G, h)

    def step(self, z: np.ndarray) -> np.ndarray:
        """The step of the free variables from the QP's solution."""
        return z if self.T is None else self.T @ z


def check_backend(name: str) -> str:
    if name not in qpsolvers.available_solvers:
        raise ConfigError(f"sqp.backend = {name!r} is not an installed qpsolvers backend; "
                          f"available: {qpsolvers.available_solvers}")
    return name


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
