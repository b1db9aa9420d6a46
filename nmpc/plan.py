"""What one NMPC solve returns (docs/nmpc.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .compiled import interval_starts, sample_plan
from .model import IPFState
from .mpc_problem import DecisionLayout


@dataclass(frozen=True)
class Plan:
    """One NMPC solution.

    Attributes:
        time: time of the solve, s (the simulation's clock).
        step_index: index of the step the plan was made in.
        state: the measured state the plan starts from.
        X: the decision vector (eq. 5).
        layout: its index map.
        dt: sampling period, s.
        com_pos, com_vel, com_acc: CoM at the end of each interval / acceleration over it, (N_h, 3).
        angles, angle_acc: body angles at the end of each interval / accelerations, (N_h, 2).
        footholds: planned footholds 1..N_f, (N_f, 3).
        cop: CoP of eq. 1 for each interval (state at its start, its acceleration), (N_h, 2).
        cop_support: support foot at the start of each interval, (N_h, 3).
        slacks: [xi_xl, xi_xu, xi_yl, xi_yu], m.
        dcm_offset: DCM at the end of the current step minus the first foothold, (2,), m.
        dcm_bounds: its bounds [[x_lo, x_hi], [y_lo, y_hi]], m.
        com_ref: the CoM reference of eq. 6-8 at the end of each interval, (N_h, 3).
        foothold_refs: reference footholds, (N_f, 3).
        time_remaining: time left in the current step when planned, s.
        next_duration: the planned duration of the step after it, s (``timing.next_durations``;
            None: T).
        sqp_iterations: QP solves that succeeded.
        termination: value of eq. 12 at the last iteration (min or max over blocks of max |dX|).
        qp_status: "converged", "max_iterations" or "failed".
        qp_failures: QPs that failed in this solve.
        fallback: True when the plan is the previous plan shifted in time (first QP failed).
        solve_time_ms: wall time of the solve (build + SQP), ms.
        cost: value of eq. 4 (without its constant term).
    """

    time: float
    step_index: int
    state: IPFState
    X: np.ndarray
    layout: DecisionLayout
    dt: float
    com_pos: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    angles: np.ndarray
    angle_acc: np.ndarray
    footholds: np.ndarray
    cop: np.ndarray
    cop_support: np.ndarray
    slacks: np.ndarray
    dcm_offset: np.ndarray
    dcm_bounds: np.ndarray
    com_ref: np.ndarray
    foothold_refs: np.ndarray
    time_remaining: float
    sqp_iterations: int
    termination: float
    qp_status: str
    qp_failures: int
    fallback: bool
    solve_time_ms: float
    cost: float
    next_duration: float | None = None

    @property
    def inputs(self) -> np.ndarray:
        """Planned accelerations (N_h, 5): cdd_x, cdd_y, cdd_z, thdd_r, thdd_p."""
        return self.X[: 5 * self.layout.n_h].reshape(5, self.layout.n_h).T

    @property
    def max_abs_slack(self) -> float:
        return float(np.max(np.abs(self.slacks)))

    def interval(self, elapsed: float) -> int:
        """Index of the interval containing ``elapsed`` seconds after the plan (clipped)."""
        return min(max(math.floor(elapsed / self.dt + 1e-9), 0), self.layout.n_h - 1)

    @cached_property
    def _interval_starts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions and velocities of the 5 channels at the start of each interval, and the inputs."""
        u = self.inputs
        x0, v0 = self.state.channels()
        pos, vel = interval_starts(x0, v0, np.ascontiguousarray(u), self.dt)
        return pos, vel, u

    def sample(self, elapsed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planned positions, velocities and accelerations of the 5 channels ``elapsed`` after the plan.

        Past the horizon the last acceleration is held.
        """
        pos, vel, u = self._interval_starts
        q = self.interval(elapsed)
        out = sample_plan(pos, vel, u, q, elapsed - q * self.dt)
        return out[0], out[1], out[2]
