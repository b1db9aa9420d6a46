"""The reduced nonlinear IPF plant (paper Sec. IV-A, docs/design.md, *Scenario files*).

Two modes:

``ipf`` (physically consistent)
    The controller commands the vertical acceleration (the unilateral leg force
    ``m (g + cdd_z) >= 0``), the hip torque ``I thdd`` and the CoP it wants (eq. 1 along the
    plan). The plant clamps that CoP to the real support (the sole box, or the contact
    point of a point foot) and computes the horizontal CoM acceleration from eq. 1 with
    the clamped CoP, plus ``F_ext / m`` of any push::

        cdd_x = [(g + cdd_z)(c_x - p_x) - I_y thdd_p / m] / (c_z - d_z) + F_x / m
        cdd_y = [(g + cdd_z)(c_y - p_y) + I_x thdd_r / m] / (c_z - d_z) + F_y / m

``ipf_ideal``
    The NMPC's own model integrated with the planned accelerations plus the push: the
    planned CoP is realised wherever it is (the foot is unbounded).

Integration: 1 ms steps; the vertical and angular channels are exact double integrators;
the horizontal channels use the exact solution of the linear ODE ``cdd = k (c - c*)``
with its coefficients frozen at the step midpoint (exact for the LIP).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ipf_env.core.plant_config import PlantConfig
from nmpc.config import ModelConfig
from nmpc.plan import Plan

PlantMode = Literal["ipf", "ipf_ideal"]


def swing_reach(foot: np.ndarray, target: np.ndarray, speed: float, duration: float) -> np.ndarray:
    """Where a foot at ``foot`` (x, y) is after ``duration`` s moving towards ``target`` at most ``speed`` m/s
    along each axis (it stops on the target)."""
    step = speed * duration
    d = target - foot
    return np.where(np.abs(d) <= step, target, foot + np.clip(d, -step, step))


@dataclass
class PlantState:
    com: np.ndarray
    com_vel: np.ndarray
    angles: np.ndarray
    angle_rates: np.ndarray


class PlanCommands:
    """The plan's commands sampled at the plant's step midpoints (precomputed per plan)."""

    def __init__(self, plan: Plan, h: float, n_steps: int, model: ModelConfig) -> None:
        U = plan.inputs  # (N_h, 5)
        dt = plan.dt
        n_h = U.shape[0]
        tau = (np.arange(n_steps) + 0.5) * h
        q = np.minimum(np.floor(tau / dt + 1e-9).astype(int), n_h - 1)
        s = tau - q * dt
        x0 = np.array([plan.state.channel(c) for c in range(5)])  # (5, 2)
        # positions / velocities at interval starts
        start_vel = x0[:, 1][None, :] + np.vstack([np.zeros((1, 5)), np.cumsum(U, axis=0)[:-1]]) * dt
        incr = start_vel * dt + 0.5 * U * dt * dt
        start_pos = x0[:, 0][None, :] + np.vstack([np.zeros((1, 5)), np.cumsum(incr, axis=0)[:-1]])
        pos = start_pos[q] + start_vel[q] * s[:, None] + 0.5 * U[q] * (s * s)[:, None]
        acc = U[q]
        gz = model.gravity + acc[:, 2]
        hz = pos[:, 2] - plan.cop_support[q, 2]
        px = pos[:, 0] - hz / gz * acc[:, 0] - model.inertia_y * acc[:, 4] / (model.mass * gz)
        py = pos[:, 1] - hz / gz * acc[:, 1] + model.inertia_x * acc[:, 3] / (model.mass * gz)
        self.cop = np.column_stack([px, py])
        self.acc = acc
        self.n_steps = n_steps


class IPFPlant:
    """Integrates the IPF under the NMPC's commands (see module docstring)."""

    def __init__(self, model: ModelConfig, options: PlantConfig, mode: PlantMode,
                 sole_x: tuple[float, float], sole_y: tuple[float, float]) -> None:
        self.model = model
        self.options = options
        self.mode = mode
        self.sole_x = sole_x
        self.sole_y = sole_y
        self.h = options.integration_dt
        self.state: PlantState | None = None
        self.support = np.zeros(3)
        self._commands: PlanCommands | None = None
        self._k = 0

    def reset(self, com: np.ndarray, com_vel: np.ndarray, support: np.ndarray) -> None:
        self.state = PlantState(np.array(com, float), np.array(com_vel, float), np.zeros(2), np.zeros(2))
        self.support = np.array(support, float)
        self._commands = None
        self._k = 0

    def set_plan(self, plan: Plan, n_steps: int) -> None:
        """Hold ``plan`` for the next ``n_steps`` integration steps (zero-order hold of its inputs)."""
        self._commands = PlanCommands(plan, self.h, max(n_steps, 1), self.model)
        self._k = 0

    def switch_support(self, foothold: np.ndarray) -> None:
        self.support = np.array(foothold, float)

    @property
    def desired_cop(self) -> np.ndarray:
        """The CoP the plan commands for the next integration step (before the sole's clamp), m."""
        cmd = self._commands
        return cmd.cop[min(self._k, cmd.n_steps - 1)]

    def step(self, force: np.ndarray, n: int = 1) -> np.ndarray:
        """Advance ``n`` integration steps under a constant external force; returns the last CoP."""
        cmd = self._commands
        st = self.state
        m, g = self.model.mass, self.model.gravity
        Ix, Iy = self.model.inertia_x, self.model.inertia_y
        h = self.h
        cx, cy, cz = st.com
        vx, vy, vz = st.com_vel
        tr, tp = st.angles
        wr, wp = st.angle_rates
        fx, fy, fz = force[0] / m, force[1] / m, force[2] / m
        dx, dy, dz = self.support
        xlo, xhi = dx + self.sole_x[0], dx + self.sole_x[1]
        ylo, yhi = dy + self.sole_y[0], dy + self.sole_y[1]
        ideal = self.mode == "ipf_ideal"
        cop = (dx, dy)
        for _ in range(n):
            k = min(self._k, cmd.n_steps - 1)
            self._k += 1
            a = cmd.acc[k]
            ar, ap = a[3], a[4]
            pxd, pyd = cmd.cop[k]
            if ideal:
                az = a[2] + fz
                ax = a[0] + fx
                ay = a[1] + fy
                cop = (pxd, pyd)
                # exact double integration over the step
                cx += vx * h + 0.5 * ax * h * h
                cy += vy * h + 0.5 * ay * h * h
                vx += ax * h
                vy += ay * h
            else:
                px = min(max(pxd, xlo), xhi)
                py = min(max(pyd, ylo), yhi)
                cop = (px, py)
                gz = max(g + a[2], 0.0)  # unilateral leg force
                az = gz - g + fz
                hz = cz + 0.5 * vz * h - dz  # pendulum height at the step midpoint
                if gz > 0.0 and hz > 1e-3:
                    kk = gz / hz
                    # cdd = kk (c - p) + f  =>  c* = p - f / kk
                    sx = px + (Iy * ap / m - fx * hz) / gz
                    sy = py + (-Ix * ar / m - fy * hz) / gz
                    r = math.sqrt(kk)
                    ch = math.cosh(r * h)
                    sh = math.sinh(r * h)
                    ex, ey = cx - sx, cy - sy
                    cx, vx = sx + ex * ch + vx * sh / r, ex * r * sh + vx * ch
                    cy, vy = sy + ey * ch + vy * sh / r, ey * r * sh + vy * ch
                else:  # no ground force: ballistic
                    cx += vx * h + 0.5 * fx * h * h
                    cy += vy * h + 0.5 * fy * h * h
                    vx += fx * h
                    vy += fy * h
            cz += vz * h + 0.5 * az * h * h
            vz += az * h
            tr += wr * h + 0.5 * ar * h * h
            tp += wp * h + 0.5 * ap * h * h
            wr += ar * h
            wp += ap * h
        st.com[:] = (cx, cy, cz)
        st.com_vel[:] = (vx, vy, vz)
        st.angles[:] = (tr, tp)
        st.angle_rates[:] = (wr, wp)
        return np.array(cop)

    def fallen(self) -> bool:
        st = self.state
        horizontal = math.hypot(st.com[0] - self.support[0], st.com[1] - self.support[1])
        height = st.com[2] - self.support[2]
        finite = bool(np.all(np.isfinite(st.com)) and np.all(np.isfinite(st.com_vel)))
        return (not finite) or horizontal > self.options.fall_distance or height < self.options.fall_height
