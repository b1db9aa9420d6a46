"""The pieces of the whole-body QP, each a small function of the state that returns its rows.

The QP is over ``x = [qdd; f]`` (``nv`` joint accelerations, then 3 force components per
contact point). A *task* is a least-squares row block ``A x ~ b`` with a weight; a
*constraint* is an equality block ``A x = b`` or an inequality block ``G x <= h``.
:class:`WholeBodyProblem` collects them and solves once; :class:`~ipf_env.coman.wbc.WholeBodyQP`
composes them in a fixed order (the way mink composes tasks and limits). Every piece here is
pure (arrays in, arrays out), so each is tested alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from qpsolvers import solve_qp


@dataclass
class WholeBodyProblem:
    """``min sum_i w_i |A_i x - b_i|^2 + reg |x|^2`` s.t. the equality and inequality blocks."""

    nv: int
    n_points: int
    regularization: float
    P: np.ndarray = field(init=False)
    q: np.ndarray = field(init=False)
    equalities: list[tuple[str, np.ndarray, np.ndarray]] = field(default_factory=list)
    inequalities: list[tuple[str, np.ndarray, np.ndarray]] = field(default_factory=list)
    tasks: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.P = self.regularization * np.eye(self.n)
        self.q = np.zeros(self.n)

    @property
    def n(self) -> int:
        return self.nv + 3 * self.n_points

    def _full(self, A: np.ndarray, on: str) -> np.ndarray:
        out = np.zeros((A.shape[0], self.n))
        if on == "force":
            out[:, self.nv:] = A
        elif on == "qdd":
            out[:, :self.nv] = A
        else:  # already over x
            out[:] = A
        return out

    def add_task(self, name: str, A: np.ndarray, b: np.ndarray, weight: float, on: str = "qdd") -> None:
        """A least-squares task on the accelerations (``on="qdd"``), the forces or all of x."""
        A = self._full(A, on)
        self.P += weight * A.T @ A
        self.q -= weight * A.T @ b
        self.tasks.append(name)

    def add_equality(self, name: str, A: np.ndarray, b: np.ndarray) -> None:
        self.equalities.append((name, A, b))

    def add_inequality(self, name: str, G: np.ndarray, h: np.ndarray) -> None:
        self.inequalities.append((name, G, h))

    def solve(self, solver: str) -> np.ndarray | None:
        A = np.vstack([a for _, a, _ in self.equalities])
        b = np.concatenate([v for _, _, v in self.equalities])
        G = np.vstack([g for _, g, _ in self.inequalities])
        h = np.concatenate([v for _, _, v in self.inequalities])
        x = solve_qp(self.P, self.q, G, h, A, b, solver=solver)
        return x if x is not None and np.all(np.isfinite(x)) else None


# ------------------------------------------------------------------------------------- tasks
def centroidal_force_task(n_points: int, mass: float, com_acc: np.ndarray, gravity: float):
    """The sum of the contact forces is the centroidal force ``m (cdd + g)``: rows over the forces."""
    return np.hstack([np.eye(3)] * n_points), mass * (com_acc + np.array([0.0, 0.0, gravity]))


def cop_task(points: np.ndarray, cop: np.ndarray):
    """The horizontal moment of the contact forces about ``cop`` vanishes (their CoP is there):
    rows over the forces, ``sum_i (r_i x f_i)_{x,y} = 0`` with ``r_i = p_i - cop``."""
    A = np.zeros((2, 3 * len(points)))
    for i, pt in enumerate(points):
        r = pt - np.asarray(cop, dtype=float)
        A[:, 3 * i:3 * i + 3] = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]]])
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
    """The six unactuated rows of ``M qdd + h = S^T tau + J_c^T f``: ``M_b qdd - J_c,b^T f = -h_b``."""
    nv = M.shape[0]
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
    """``|f_x|, |f_y| <= mu f_z``, ``f_z >= 0`` per point; the stance points carry at least
    ``min_normal`` together (last row, 0 <= 0 without stance points)."""
    G = np.zeros((5 * n_points + 1, nv + 3 * n_points))
    h = np.zeros(5 * n_points + 1)
    for i in range(n_points):
        r, col = 5 * i, nv + 3 * i
        G[r, col:col + 3] = (1.0, 0.0, -mu)
        G[r + 1, col:col + 3] = (-1.0, 0.0, -mu)
        G[r + 2, col:col + 3] = (0.0, 1.0, -mu)
        G[r + 3, col:col + 3] = (0.0, -1.0, -mu)
        G[r + 4, col:col + 3] = (0.0, 0.0, -1.0)
    if stance_points:
        G[-1, [nv + 3 * i + 2 for i in stance_points]] = -1.0
        h[-1] = -min_normal
    return G, h


def actuator_torques(M: np.ndarray, h: np.ndarray, Jc: np.ndarray, dofs: np.ndarray):
    """``tau = T x + t`` of the actuated dofs: ``M_a qdd + h_a - J_c,a^T f``."""
    nv = M.shape[0]
    T = np.zeros((len(dofs), nv + Jc.shape[0]))
    T[:, :nv] = M[dofs]
    T[:, nv:] = -Jc[:, dofs].T
    return T, h[dofs]


def torque_limits(T: np.ndarray, t: np.ndarray, tau_lim: np.ndarray):
    """``tau_min <= T x + t <= tau_max``."""
    return np.vstack([T, -T]), np.concatenate([tau_lim[:, 1] - t, t - tau_lim[:, 0]])


def joint_range_limits(n: int, dofs: np.ndarray, q: np.ndarray, qd: np.ndarray, q_range: np.ndarray,
                       limited: np.ndarray, horizon: float, big: float = 1e4):
    """``q + qd T + qdd T^2 / 2`` inside the joint range over the horizon ``T``: bounds on the
    actuated ``qdd`` (never tighter than the acceleration that stops a joint already past its
    limit; unlimited joints get +-``big``)."""
    lo = 2.0 * (q_range[:, 0] - q - qd * horizon) / horizon ** 2
    hi = 2.0 * (q_range[:, 1] - q - qd * horizon) / horizon ** 2
    lo = np.where(limited, np.minimum(lo, big), -big)
    hi = np.where(limited, np.maximum(hi, -big), big)
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    S = np.zeros((len(dofs), n))
    S[np.arange(len(dofs)), dofs] = 1.0
    return np.vstack([S, -S]), np.concatenate([hi, -lo])
