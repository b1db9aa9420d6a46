"""The whole-body QP's container: preallocated arrays for one layout of constraint rows, and the
solve.

``min sum_i w_i |A_i x - b_i|^2 + reg |x|^2`` s.t. bounds, equality and two-sided row blocks.
The row blocks are named with their sizes once (``blocks``, in order; ``equalities`` among
them); each solve writes its rows into them, tasks add to ``P`` and ``q`` in place (a weight
per row allowed), joint-space tasks (a selection matrix) go straight onto the diagonal, bounds
stay bounds, and a two-sided row is one row (DAQP takes ``lower <= A x <= upper`` natively).
The methods here are the general interface (tests, other compositions); the whole-body
controller writes a whole solve's rows at once with the compiled
:func:`ipf_env.coman.qp_pieces.assemble`, through the same accumulators.
"""

from __future__ import annotations

import math

import daqp
import numpy as np
from qpsolvers import solve_qp

from ipf_env.coman.qp_pieces import INF, add_joint_task, add_task, set_rows


class WholeBodyProblem:
    """The QP over ``x = [qdd; f]`` (``nv`` accelerations, 3 force components per contact point)."""

    def __init__(self, nv: int, n_points: int, blocks: dict[str, int], equalities: tuple[str, ...],
                 regularization: float) -> None:
        self.nv, self.n_points = nv, n_points
        n = self.n = nv + 3 * n_points
        self.P0 = regularization * np.eye(n)
        self.P = self.P0.copy()
        self.q = np.zeros(n)
        self.rows: dict[str, slice] = {}
        r = 0
        for name, size in blocks.items():
            self.rows[name] = slice(r, r + size)
            r += size
        self.A = np.zeros((r, n))
        self.upper = np.full(n + r, INF)
        self.lower = np.full(n + r, -INF)
        self.sense = np.zeros(n + r, dtype=np.int32)
        self.lower0, self.upper0 = np.full(n, -INF), np.full(n, INF)
        for name in equalities:
            s = self.rows[name]
            self.sense[n + s.start:n + s.stop] = 5
        self.tasks: list[str] = []
        self._fixed: dict[str, tuple[np.ndarray, float, str]] = {}

    def row_start(self, name: str) -> int:
        """Index of the first row of the block ``name`` (0 for an unknown one)."""
        s = self.rows.get(name)
        return s.start if s is not None else 0

    def fix_task(self, name: str, A: np.ndarray, weight: float, on: str = "qdd") -> None:
        """A task whose matrix depends on the layout only: its ``w A^T A`` is kept in ``P`` for every
        solve, and each solve adds its target with :meth:`add_task_target`."""
        s = self._slice(on)
        self.P0[s, s] += weight * A.T @ A
        self.P[:] = self.P0
        self._fixed[name] = (A, weight, on)

    def add_task_target(self, name: str, b: np.ndarray) -> None:
        """This solve's target ``b`` of the task ``name`` fixed with :meth:`fix_task`."""
        A, weight, on = self._fixed[name]
        self.q[self._slice(on)] -= weight * (A.T @ b)
        self.tasks.append(name)

    def fix_bounds(self, name: str, index: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """Bounds of the layout (e.g. unilateral normal forces), kept for every solve."""
        self.lower0[index], self.upper0[index] = lo, hi
        self.lower[:self.n], self.upper[:self.n] = self.lower0, self.upper0

    def begin(self) -> None:
        """Start a new solve: the layout's fixed tasks and bounds only (constraint rows are overwritten
        block by block)."""
        self.P[:] = self.P0
        self.q[:] = 0.0
        self.upper[:self.n] = self.upper0
        self.lower[:self.n] = self.lower0
        self.tasks = []

    def _bounds(self, on: str) -> tuple[int, int]:
        return (0, self.nv) if on == "qdd" else (self.nv, self.n) if on == "force" else (0, self.n)

    def _slice(self, on: str) -> slice:
        return slice(*self._bounds(on))

    def add_task(self, name: str, A: np.ndarray, b: np.ndarray, weight, on: str = "qdd") -> None:
        """A least-squares task on the accelerations (``on="qdd"``), the forces or all of x;
        ``weight`` a number or one per row."""
        w = np.broadcast_to(np.asarray(weight, dtype=float), (A.shape[0],))
        add_task(self.P, self.q, np.ascontiguousarray(A, dtype=float), np.asarray(b, dtype=float),
                 np.ascontiguousarray(w), *self._bounds(on))
        self.tasks.append(name)

    def add_joint_task(self, name: str, index: np.ndarray, b: np.ndarray, weight) -> None:
        """``x[index] ~ b``: a task whose matrix is a selection, added to the diagonal."""
        w = np.ascontiguousarray(np.broadcast_to(np.asarray(weight, dtype=float), (len(index),)))
        add_joint_task(self.P, self.q, np.asarray(index, dtype=np.int64), np.asarray(b, dtype=float), w)
        self.tasks.append(name)

    def add_bounds(self, name: str, index: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """``lo <= x[index] <= hi`` (intersected with earlier bounds on the same entries)."""
        self.lower[index] = np.maximum(self.lower[index], lo)
        self.upper[index] = np.minimum(self.upper[index], hi)

    def set_bounds(self, name: str, index: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """``lo <= x[index] <= hi`` on entries without other bounds."""
        self.lower[index] = lo
        self.upper[index] = hi

    def set_rows(self, name: str, A: np.ndarray, upper: np.ndarray, lower: np.ndarray | None = None) -> None:
        """The block ``name``: ``lower <= A x <= upper`` (an equality block: ``A x = upper``; no
        lower: one-sided)."""
        s = self.rows[name]
        n = self.n
        eq = bool(self.sense[n + s.start] == 5) if s.stop > s.start else False
        upper = np.asarray(upper, dtype=float)
        lower = upper if eq else np.full(len(upper), -INF) if lower is None else np.asarray(lower, dtype=float)
        set_rows(self.A, self.lower, self.upper, n, s.start, np.ascontiguousarray(A, dtype=float), upper, lower)

    def solve(self, solver: str = "daqp") -> np.ndarray | None:
        """The minimiser, or None when the solver fails or returns non-finite values. ``daqp`` calls
        DAQP's own interface (bounds and two-sided rows as such); any other name goes through qpsolvers."""
        if solver == "daqp":
            x, _, flag, _ = daqp.solve(self.P, self.q, self.A, self.upper, self.lower, self.sense)
            x = x if flag == 1 else None
        else:
            n = self.n
            eq = self.sense[n:] == 5
            A, up, lo = self.A[~eq], self.upper[n:][~eq], self.lower[n:][~eq]
            low = lo > -INF
            G = np.vstack([A, -A[low]])
            h = np.concatenate([up, -lo[low]])
            keep = h < INF
            lb = np.where(self.lower[:n] > -INF, self.lower[:n], -np.inf)
            ub = np.where(self.upper[:n] < INF, self.upper[:n], np.inf)
            x = solve_qp(self.P, self.q, G[keep], h[keep], self.A[eq] if eq.any() else None,
                         self.upper[n:][eq] if eq.any() else None, lb=lb, ub=ub, solver=solver)
        # a NaN or an infinity in x makes x.x non-finite (so does an entry beyond 1e154, which no
        # solution of this problem reaches: accelerations and forces); one BLAS dot, cheaper than
        # NumPy's isfinite().all() on 50 entries
        return x if x is not None and math.isfinite(x.dot(x)) else None
