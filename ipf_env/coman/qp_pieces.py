"""The pieces of the whole-body QP, each a small function of the state that returns its rows.

The QP is over ``x = [qdd; f]`` (``nv`` joint accelerations, then 3 force components per
contact point). A *task* is a least-squares row block ``A x ~ b`` with a weight; a
*constraint* is an equality block ``A x = b``, a row block ``lower <= A x <= upper`` or a
bound on entries of x.
:class:`WholeBodyProblem` collects them and solves once; :class:`~ipf_env.coman.wbc.WholeBodyQP`
composes them in a fixed order (the way mink composes tasks and limits). Every piece here is
pure (arrays in, arrays out), so each is tested alone.
"""

from __future__ import annotations

import daqp
import numpy as np
from qpsolvers import solve_qp

#: DAQP's infinity (a bound at or beyond it is no bound)
INF = 1e30


class WholeBodyProblem:
    """``min sum_i w_i |A_i x - b_i|^2 + reg |x|^2`` s.t. bounds, equality and two-sided row blocks,
    preallocated for one layout of the constraint rows.

    Built for speed, since it is rebuilt at every solve: the row blocks are named with their sizes
    once (``blocks``, in order; ``equalities`` among them) and each solve writes its rows into
    them; tasks add to ``P`` and ``q`` in place (a weight per row allowed), joint-space tasks (a
    selection matrix) go straight onto the diagonal, bounds stay bounds, and a two-sided row is one
    row (DAQP takes ``lower <= A x <= upper`` natively)."""

    def __init__(self, nv: int, n_points: int, blocks: dict[str, int], equalities: tuple[str, ...],
                 regularization: float) -> None:
        self.nv, self.n_points = nv, n_points
        n = self.n = nv + 3 * n_points
        self._P0 = regularization * np.eye(n)
        self.P = self._P0.copy()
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
        self._lower0, self._upper0 = np.full(n, -INF), np.full(n, INF)
        for name in equalities:
            s = self.rows[name]
            self.sense[n + s.start:n + s.stop] = 5
        self.tasks: list[str] = []
        self._fixed: dict[str, tuple[np.ndarray, float, str]] = {}

    def fix_task(self, name: str, A: np.ndarray, weight: float, on: str = "qdd") -> None:
        """A task whose matrix depends on the layout only: its ``w A^T A`` is kept in ``P`` for every
        solve, and each solve adds its target with :meth:`add_task_target`."""
        s = self._slice(on)
        self._P0[s, s] += weight * A.T @ A
        self.P[:] = self._P0
        self._fixed[name] = (A, weight, on)

    def add_task_target(self, name: str, b: np.ndarray) -> None:
        """This solve's target ``b`` of the task ``name`` fixed with :meth:`fix_task`."""
        A, weight, on = self._fixed[name]
        self.q[self._slice(on)] -= weight * (A.T @ b)
        self.tasks.append(name)

    def fix_bounds(self, name: str, index: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """Bounds of the layout (e.g. unilateral normal forces), kept for every solve."""
        self._lower0[index], self._upper0[index] = lo, hi
        self.lower[:self.n], self.upper[:self.n] = self._lower0, self._upper0

    def begin(self) -> None:
        """Start a new solve: the layout's fixed tasks and bounds only (constraint rows are overwritten
        block by block)."""
        self.P[:] = self._P0
        self.q[:] = 0.0
        self.upper[:self.n] = self._upper0
        self.lower[:self.n] = self._lower0
        self.tasks = []

    def _slice(self, on: str) -> slice:
        return slice(None, self.nv) if on == "qdd" else slice(self.nv, None) if on == "force" else slice(None)

    def add_task(self, name: str, A: np.ndarray, b: np.ndarray, weight, on: str = "qdd") -> None:
        """A least-squares task on the accelerations (``on="qdd"``), the forces or all of x;
        ``weight`` a number or one per row."""
        s = self._slice(on)
        Aw = A.T * weight
        self.P[s, s] += Aw @ A
        self.q[s] -= Aw @ b
        self.tasks.append(name)

    def add_joint_task(self, name: str, index: np.ndarray, b: np.ndarray, weight) -> None:
        """``x[index] ~ b``: a task whose matrix is a selection, added to the diagonal."""
        self.P[index, index] += weight
        self.q[index] -= weight * b
        self.tasks.append(name)

    def add_bounds(self, name: str, index: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """``lo <= x[index] <= hi`` (intersected with earlier bounds on the same entries)."""
        self.lower[index] = np.maximum(self.lower[index], lo)
        self.upper[index] = np.minimum(self.upper[index], hi)

    def set_bounds(self, name: str, index: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """``lo <= x[index] <= hi`` on entries without other bounds (faster than :meth:`add_bounds`)."""
        self.lower[index] = lo
        self.upper[index] = hi

    def set_rows(self, name: str, A: np.ndarray, upper: np.ndarray, lower: np.ndarray | None = None) -> None:
        """The block ``name``: ``lower <= A x <= upper`` (an equality block: ``A x = upper``; no
        lower: one-sided)."""
        s = self.rows[name]
        self.A[s] = A
        n = self.n
        self.upper[n + s.start:n + s.stop] = upper
        eq = self.sense[n + s.start] == 5 if s.stop > s.start else False
        self.lower[n + s.start:n + s.stop] = upper if eq else (-INF if lower is None else lower)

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
        return x if x is not None and np.all(np.isfinite(x)) else None


# ------------------------------------------------------------------------------------- tasks
def centroidal_force(mass: float, com_acc: np.ndarray, gravity: float) -> np.ndarray:
    """The force the ground must exert for the CoM acceleration ``cdd``: ``m (cdd + g)``."""
    return mass * (com_acc + np.array([0.0, 0.0, gravity]))


def centroidal_force_task(n_points: int, mass: float, com_acc: np.ndarray, gravity: float):
    """The sum of the contact forces is the centroidal force ``m (cdd + g)``: rows over the forces."""
    return np.tile(np.eye(3), n_points), centroidal_force(mass, com_acc, gravity)


def cop_task(points: np.ndarray, cop: np.ndarray):
    """The horizontal moment of the contact forces about ``cop`` vanishes (their CoP is there):
    rows over the forces, ``sum_i (r_i x f_i)_{x,y} = 0`` with ``r_i = p_i - cop``."""
    r = points - np.asarray(cop, dtype=float)
    A = np.zeros((2, 3 * len(points)))
    A[0, 1::3], A[0, 2::3] = -r[:, 2], r[:, 1]
    A[1, 0::3], A[1, 2::3] = r[:, 2], -r[:, 0]
    return A, np.zeros(2)


def orientation_task(J: np.ndarray, dJ_qd: np.ndarray, qd: np.ndarray, rpy: np.ndarray, rpy_ref: np.ndarray,
                     rate_ref: np.ndarray, acc_ref: np.ndarray, kp: float, kd: float):
    """A body's angular acceleration ``J qdd + Jdot qd`` on a PD of its roll, pitch, yaw."""
    w = J @ qd
    wd = acc_ref + kp * (rpy_ref - rpy) + kd * (rate_ref - w)
    return J, wd - dJ_qd


def level_task(J: np.ndarray, dJ_qd: np.ndarray, qd: np.ndarray, rpy: np.ndarray, kp: float, kd: float):
    """A body's angular acceleration on a PD that brings its roll, pitch and yaw to 0."""
    return J, -kp * rpy - kd * (J @ qd) - dJ_qd


def point_task(J: np.ndarray, dJ_qd: np.ndarray, qd: np.ndarray, pos: np.ndarray, target: np.ndarray,
               vel_ref: np.ndarray, kp: float, kd: float):
    """A point's acceleration ``J qdd + Jdot qd`` on a PD towards ``target`` moving at ``vel_ref``."""
    return J, kp * (target - pos) + kd * (vel_ref - J @ qd) - dJ_qd


def posture_task(q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, kp: float, kd: float) -> np.ndarray:
    """Joint accelerations of a PD towards ``q_ref`` (the target of a selection-matrix task)."""
    return kp * (q_ref - q) - kd * qd


# ------------------------------------------------------------------------------- constraints
def floating_base_dynamics(M: np.ndarray, h: np.ndarray, Jc: np.ndarray):
    """The six unactuated rows of ``M qdd + h = S^T tau + J_c^T f``: ``M_b qdd - J_c,b^T f = -h_b``.

    ``M`` may hold only the columns of the QP's accelerations (rows: all dofs, the base first)."""
    nv = M.shape[1]
    A = np.zeros((6, nv + Jc.shape[0]))
    A[:, :nv] = M[:6]
    A[:, nv:] = -Jc[:, :6].T
    return A, -h[:6]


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


def actuator_torques(M: np.ndarray, h: np.ndarray, Jc: np.ndarray, dofs: np.ndarray):
    """``tau = T x + t`` of the actuated dofs (indices of rows of ``M``): ``M_a qdd + h_a - J_c,a^T f``."""
    nv = M.shape[1]
    T = np.zeros((len(dofs), nv + Jc.shape[0]))
    T[:, :nv] = M[dofs]
    T[:, nv:] = -Jc[:, dofs].T
    return T, h[dofs]


def torque_limits(T: np.ndarray, t: np.ndarray, tau_lim: np.ndarray):
    """``tau_min <= T x + t <= tau_max`` as one two-sided row per actuator: ``(A, upper, lower)``."""
    return T, tau_lim[:, 1] - t, tau_lim[:, 0] - t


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
