"""Prediction matrices of the double-integrator channels (eq. 2-3).

Each channel ``x`` has the state ``[x, xdot]`` and a piecewise-constant acceleration
``u_i`` on ``[i dt, (i + 1) dt)``, ``i = 0 .. N_h - 1``. Eq. 2 gives
``x_{i+1} = x_i + dt xdot_i + dt^2 / 2 u_i`` and ``xdot_{i+1} = xdot_i + dt u_i``; eq. 3
stacks the positions and velocities at the end of each interval:

    x = P_ps xhat + P_pu u,    xdot = P_vs xhat + P_vu u.

The "start" matrices give the state at the start of each interval (row 0 is the current
state), and :func:`rows_at_time` the state at any time inside the horizon; both are what
the CoP and DCM constraints need.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class PredictionMatrices:
    """Eq. 3 matrices for ``n`` samples of period ``dt`` (arrays are read-only)."""

    dt: float
    n: int
    P_ps: np.ndarray  # (n, 2) positions at the end of each interval, state part
    P_pu: np.ndarray  # (n, n) positions at the end of each interval, input part
    P_vs: np.ndarray  # (n, 2) velocities, state part
    P_vu: np.ndarray  # (n, n) velocities, input part
    S_ps: np.ndarray  # (n, 2) positions at the start of each interval, state part
    S_pu: np.ndarray  # (n, n) positions at the start of each interval, input part

    @classmethod
    def build(cls, dt: float, n: int) -> PredictionMatrices:
        i = np.arange(1, n + 1)[:, None]  # sample index of the end of interval
        j = np.arange(n)[None, :]  # input index
        P_ps = np.column_stack([np.ones(n), i[:, 0] * dt])
        P_pu = np.where(j < i, dt * dt * (i - j - 0.5), 0.0)
        P_vs = np.column_stack([np.zeros(n), np.ones(n)])
        P_vu = np.where(j < i, dt, 0.0)
        S_ps = np.vstack([[1.0, 0.0], P_ps[:-1]])
        S_pu = np.vstack([np.zeros((1, n)), P_pu[:-1]])
        for a in (P_ps, P_pu, P_vs, P_vu, S_ps, S_pu):
            a.setflags(write=False)
        return cls(dt, n, P_ps, P_pu, P_vs, P_vu, S_ps, S_pu)

    @cached_property
    def gram(self) -> tuple[np.ndarray, np.ndarray]:
        """``P_pu^T P_pu`` and ``P_vu^T P_vu``, the input parts of the cost Hessian (read-only)."""
        PtP, VtV = self.P_pu.T @ self.P_pu, self.P_vu.T @ self.P_vu
        PtP.setflags(write=False)
        VtV.setflags(write=False)
        return PtP, VtV

    def rows_at_time(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position and velocity at time ``t`` in ``[0, n dt]`` as linear maps.

        Returns ``(ps, pu, vs, vu)`` with ``x(t) = ps @ xhat + pu @ u`` and
        ``xdot(t) = vs @ xhat + vu @ u``.
        """
        q = min(int(np.floor(t / self.dt + 1e-9)), self.n - 1)
        q = max(q, 0)
        tau = t - q * self.dt
        ps = self.S_ps[q] + np.array([0.0, tau])
        pu = self.S_pu[q].copy()
        pu[:q] += tau * self.dt  # velocity at the start of interval q times tau
        pu[q] += 0.5 * tau * tau
        vs = np.array([0.0, 1.0])
        vu = np.zeros(self.n)
        vu[:q] = self.dt
        vu[q] += tau
        return ps, pu, vs, vu
