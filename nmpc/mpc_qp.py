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
from ctypes import c_int

import daqp
import numpy as np
import qpsolvers
from scipy.linalg.lapack import dtrtrs

from .compiled import build_scaled_qp, builder_rows, scaled_bound_rows, scaled_hessian, take_step
from .exceptions import ConfigError
from .mpc_problem import MPCProblem, ProblemStructure

#: Bounds at or beyond this magnitude are safeguards, not constraints (see mpc_problem._BIG_*).
_OPEN_BOUND = 1.0e2
#: Backends that only take sparse matrices (they would convert, with a warning, every call).
_SPARSE_ONLY = frozenset(qpsolvers.sparse_solvers) - frozenset(qpsolvers.dense_solvers)


class _QPIndex:
    """The parts of a :class:`QPBuilder` that depend on the problem structure alone."""

    def __init__(self, structure: ProblemStructure) -> None:
        lay = structure.layout
        lb, ub = structure.acc_lb, structure.acc_ub
        self.fixed = fixed = structure.pinned.copy()
        self.free = free = np.nonzero(~fixed)[0]
        # H[free][:, free] as one gather from the flattened H (one take, not np.ix_'s two-axis indexing)
        self.free_square = (free[:, None] * lay.n_total + free[None, :]).ravel()
        self.n_free = len(free)
        self.A_free = structure.A_lin[:, free]
        self.identity = np.eye(len(free))  # shared, never written (DAQP and trtrs copy their inputs)
        self.blocks = tuple(b for b in lay.blocks if not fixed[b].all())
        # eq. 12's blocks as one index and the start of each block in it (one reduction per iterate)
        self.block_index = np.concatenate([np.arange(b.start, b.stop) for b in self.blocks])
        self.block_starts = np.cumsum([0] + [b.stop - b.start for b in self.blocks[:-1]])
        # bound rows that can bind (scaled QP): the structural bounds within the open-bound
        # limit, plus the landing-point bounds of the first foothold, which are set per tick
        is_d1 = np.zeros(len(lb), bool)
        is_d1[[lay.foothold(0).start, lay.foothold(1).start]] = True
        self.keep_lo = (lb[free] > -_OPEN_BOUND) | is_d1[free]
        self.keep_hi = (ub[free] < _OPEN_BOUND) | is_d1[free]
        self.lo_idx = free[self.keep_lo]
        self.hi_idx = free[self.keep_hi]
        self.keep_lo_pos, self.keep_hi_pos = np.nonzero(self.keep_lo)[0], np.nonzero(self.keep_hi)[0]
        # structures with equal free variables and kept bounds share a weight set's scaling
        self.bounds_key = (free.tobytes(), self.keep_lo.tobytes(), self.keep_hi.tobytes())


class _ScaledBounds:
    """The scaling of one weight set over one set of free variables (``sqp.scale``): ``T = D R^-1``
    with ``D = diag(H)^(-1/2)`` and ``D H D = R^T R``, and the normalised bound rows in ``w``."""

    def __init__(self, H: np.ndarray, ix: _QPIndex) -> None:
        # Hf = H[free][:, free], D = diag(Hf)^(-1/2), D Hf D (compiled: nmpc/compiled.py)
        D, DHD = scaled_hessian(H, ix.free_square, ix.n_free)
        R = np.linalg.cholesky(DHD).T  # D H D = R^T R
        # dX_free = T w, T = D R^-1: LAPACK's trtrs as scipy.linalg.solve_triangular calls it (R is
        # Fortran-ordered), without its input validation
        R_inv, info = dtrtrs(R, ix.identity, lower=0, trans=0, unitdiag=0)
        if info != 0:
            raise np.linalg.LinAlgError(f"the scaled cost Hessian's Cholesky factor is singular (trtrs info {info})")
        # T, the bound rows -T[keep_lo] and T[keep_hi], their norms, normalised (compiled)
        self.T, self.lo_norm, self.hi_norm, self.lo_rows, self.hi_rows = scaled_bound_rows(
            D, R_inv, ix.keep_lo_pos, ix.keep_hi_pos)


class QPBuilder:
    """Builds the SQP's QPs for one problem structure and weight set (cached by the controller)."""

    def __init__(self, structure: ProblemStructure, H: np.ndarray, scale: bool = True,
                 shared: dict | None = None) -> None:
        """``shared``: a dict the caller keeps per weight set (``H``): the scaling ``T`` and the
        bound rows depend on ``H`` and on which variables are free, not on the rest of the
        structure, so builders of structures with the same free variables compute them once."""
        ix = structure.cache.get("qp_index")
        if ix is None:  # what depends on the structure alone, once per structure (not per weight set)
            ix = structure.cache["qp_index"] = _QPIndex(structure)
        self.fixed, self.free, self.blocks = ix.fixed, ix.free, ix.blocks
        self._block_index, self._block_starts = ix.block_index, ix.block_starts
        self.scale = scale
        free = self.free
        n = len(free)
        A = ix.A_free
        self._A = structure.A_lin
        self._nq = structure.cop_sign.shape[0]
        self._identity = ix.identity
        if not scale:
            self.T = None
            self.P = H.take(ix.free_square).reshape(ix.n_free, ix.n_free)
            self.G = np.empty((2 * A.shape[0] + self._nq, n))
            self.G[: A.shape[0]] = A
            self.G[A.shape[0]: 2 * A.shape[0]] = -A
            self._cop_row0 = 2 * A.shape[0]
            return
        key = ix.bounds_key
        scaled = shared.get(key) if shared is not None else None
        if scaled is None:
            scaled = _ScaledBounds(H, ix)
            if shared is not None:
                shared[key] = scaled
        T = self.T = scaled.T
        self.P = ix.identity
        self._lo_idx, self._hi_idx = ix.lo_idx, ix.hi_idx
        self._lo_norm, self._hi_norm = scaled.lo_norm, scaled.hi_norm
        # G = [lo rows; hi rows; AT; -AT; CoP rows (per iterate)], AT = A T with normalised rows
        self._lin_norm, self.G = builder_rows(A, T, scaled.lo_rows, scaled.hi_rows, self._nq)
        self._cop_row0 = len(scaled.lo_rows) + len(scaled.hi_rows) + 2 * A.shape[0]
        self._h = np.empty(self.G.shape[0])

    def build(self, problem: MPCProblem, X: np.ndarray) -> qpsolvers.Problem:
        """The QP at the iterate ``X`` (in the step variable of this builder)."""
        free = self.free
        cop = problem.cop
        if self.T is None:
            q_val, J = cop.values_and_jacobian(X)
            grad = (problem.H @ X + problem.g)[free]
            AX = self._A @ X
            c0 = self._cop_row0
            self.G[c0:] = J[:, free]
            h = np.concatenate([problem.lin_hi - AX, AX - problem.lin_lo, -q_val])
            return qpsolvers.Problem(self.P, grad, self.G, h, lb=problem.lb[free] - X[free],
                                     ub=problem.ub[free] - X[free])
        f = build_scaled_qp(X, problem.H, problem.g, self._A, problem.lb, problem.ub, problem.lin_lo, problem.lin_hi,
                            cop.LA, cop.l0, cop.BA, cop.b0, cop.CA, cop.c0, cop.EA, cop.FA, cop.sign, free, self.T,
                            self._lo_idx, self._hi_idx, self._lo_norm, self._hi_norm, self._lin_norm, self.G,
                            self._cop_row0, self._h)
        return qpsolvers.Problem(self.P, f, self.G, self._h.copy())

    def step(self, X: np.ndarray, z: np.ndarray, rule: str) -> tuple[np.ndarray, float]:
        """The next iterate from the QP's solution ``z`` and eq. 12's value of the step:
        ``F_i = max |dX_i|`` over each block with free variables, their min (or max)."""
        T = self._identity if self.T is None else self.T
        return take_step(X, z, T, self.free, self._block_index, self._block_starts, rule == "min")


def check_backend(name: str) -> str:
    if name not in qpsolvers.available_solvers:
        raise ConfigError(f"sqp.backend = {name!r} is not an installed qpsolvers backend; "
                          f"available: {qpsolvers.available_solvers}")
    return name


_NO_LOWER: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # per row count: lower bounds, senses


def _solve_daqp(qp: qpsolvers.Problem) -> np.ndarray | None:
    """DAQP's own interface on the arrays qpsolvers would pass it (``G x <= h``, bounds first):
    the same solution bit for bit, without qpsolvers' per-call checks and copies."""
    G, h, lb, ub = qp.G, qp.h, qp.lb, qp.ub
    if lb is None and ub is None:
        m = len(h)
        if m not in _NO_LOWER:
            _NO_LOWER[m] = (np.full(m, -1e30), np.zeros(m, dtype=c_int))
        lower, sense = _NO_LOWER[m]  # DAQP reads them, never writes
        x, _, flag, _ = daqp.solve(qp.P, qp.q, G, h, lower, sense)
        return x if flag > 0 else None
    n = len(qp.q)
    upper = np.empty(n + len(h))
    lower = np.full(n + len(h), -1e30)
    upper[:n] = ub if ub is not None else 1e30
    if lb is not None:
        lower[:n] = lb
    upper[n:] = h
    x, _, flag, _ = daqp.solve(qp.P, qp.q, G, upper, lower, np.zeros(len(upper), dtype=c_int))
    return x if flag > 0 else None


def solve_qp(qp: qpsolvers.Problem, backend: str) -> tuple[np.ndarray | None, str]:
    """Solve through qpsolvers (DAQP through its own interface); returns ``(z, status)``, ``z``
    None on failure."""
    try:
        if backend == "daqp":
            x = _solve_daqp(qp)
            if x is None or not np.isfinite(x).all():
                return None, "infeasible or failed"
            return x, "solved"
        # the scaled QP's P is the identity its structure shares with every builder (and controller):
        # another backend gets its own copy, in case it writes into its inputs
        qp = qpsolvers.Problem(np.array(qp.P), qp.q, qp.G, qp.h, lb=qp.lb, ub=qp.ub)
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
