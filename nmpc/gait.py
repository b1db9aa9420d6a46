"""Gait: step timing, stance sides, reference footholds and the DCM-offset bounds.

Step ``n`` (``n = 0`` is the initial stance) is the stance on foothold ``n`` over
``[n T, (n + 1) T)``. The stance side alternates, starting with ``first_stance``.
Foothold references are relative to the *actual* current support: each future step
advances ``step_length`` and moves ``step_width`` towards the other side; its height is
the terrain height ``step_heights[n]`` (the last value repeats), or, with ``terrain``, the
height of the ground under the reference foothold's x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from .exceptions import ConfigError


class GaitConfig(BaseModel):
    """The walking task: timing, step length and width, terrain heights."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    step_duration: float = Field(0.8, gt=0.0, le=5.0, description="step period T, s")
    step_length: float = Field(0.0, ge=-0.5, le=0.5, description="reference step length s_x, m")
    step_width: float = Field(0.145, gt=0.0, le=0.6, description="reference step width w, m")
    step_heights: tuple[float, ...] = Field(
        (0.0,), description="terrain height of foothold n (n = 0: initial stance), m; last repeats"
    )
    terrain: tuple[tuple[float, float], ...] = Field(
        (), description="(x_start, height) pairs: from x_start on the ground is at height, m; when given, reference "
                        "footholds take the height under their (reference) x and step_heights is ignored; near an "
                        "edge a planned foothold that moves across it keeps the reference's height")
    first_stance: Literal["left", "right"] = Field("left", description="side of the initial stance foot")
    com_height_offsets: tuple[tuple[float, float, float], ...] = Field(
        (), description="(start_x, end_x, dh) windows in which h_c_ref is changed by dh (m)"
    )

    @field_validator("step_heights")
    @classmethod
    def _heights_finite(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        if len(v) == 0:
            raise ValueError("step_heights needs at least one value")
        if not all(math.isfinite(h) and abs(h) < 5.0 for h in v):
            raise ValueError(f"step_heights must be finite and below 5 m, got {v}")
        return v

    @field_validator("terrain")
    @classmethod
    def _terrain_sorted(cls, v: tuple[tuple[float, float], ...]) -> tuple[tuple[float, float], ...]:
        xs = [x for x, _ in v]
        if xs != sorted(xs) or not all(math.isfinite(x) and math.isfinite(h) and abs(h) < 5.0 for x, h in v):
            raise ValueError(f"terrain must be finite (x_start, height) pairs with increasing x_start, got {v}")
        return v

    def height(self, n: int) -> float:
        """Terrain height under foothold ``n`` (by index, ``step_heights``), m."""
        return float(self.step_heights[min(max(n, 0), len(self.step_heights) - 1)])

    def height_at(self, x: float) -> float:
        """Terrain height at ``x`` (``terrain``; 0 before its first x_start), m."""
        h = 0.0
        for x_start, height in self.terrain:
            if x >= x_start:
                h = height
        return float(h)

    def side(self, n: int) -> int:
        """Stance side of step ``n``: +1 left, -1 right."""
        s0 = 1 if self.first_stance == "left" else -1
        return s0 if n % 2 == 0 else -s0

    def com_height_offset(self, x: float) -> float:
        """Change of h_c_ref at horizontal position ``x`` (passage windows), m."""
        for start, end, dh in self.com_height_offsets:
            if start <= x <= end:
                return dh
        return 0.0


def n_future_footholds(horizon_duration: float, step_duration: float) -> int:
    """N_f: the most footholds whose step starts inside a horizon of this length.

    The current step ends after ``t_rem`` in (0, T]; footholds start at ``t_rem + j T``.
    The count is largest when ``t_rem -> 0``: ``floor(H / T)`` boundaries strictly inside
    ``[0, H)`` plus the one at 0+. T = 0.8 s, H = 1 s gives 2; T = 0.2 s gives 5.
    """
    return int(math.floor(horizon_duration / step_duration - 1e-9)) + 1


def dcm_offset_bounds_x(step_x: tuple[float, float], omega: float, step_duration: float,
                        margin: float = 0.0) -> tuple[float, float]:
    """Sagittal DCM-offset bounds of eq. 11: ``b = s / (exp(omega T) - 1)``, shrunk by ``margin``."""
    e = math.exp(omega * step_duration) - 1.0
    return _shrunk((step_x[0] / e, step_x[1] / e), margin, "dcm_margin_x")


def dcm_offset_bounds_next(step_x: tuple[float, float], width: tuple[float, float], omega: float,
                           step_duration: float, next_duration: float, side: int, margin_x: float = 0.0,
                           margin_y: float = 0.0) -> tuple[tuple[float, float], tuple[float, float]]:
    """DCM-offset bounds at the end of the current step when the next step lasts ``next_duration``
    (``T_2``) and every later one ``T``: the offsets from which one step of ``T_2``, landing in the
    step range, reaches the ``T``-periodic gait's bounds (eq. 11 and :func:`dcm_offset_bounds_y`).

    With ``E_2 = exp(omega T_2)`` the LIP offset at the end of the next step is ``E_2 z`` relative
    to its stance foot: along x ``E_2 z - s`` must lie in ``b(T)`` for some ``s`` in ``step_x``, so
    ``z`` in ``[(s_min + b_min), (s_max + b_max)] / E_2``; along y (side-normalised, the map
    ``u' = w - E_2 u`` of the alternating gait) ``u`` in ``[(w_min - hi), (w_max - lo)] / E_2``.
    For ``T_2 = T`` both are the periodic bounds. Margins shrink the result, as there.
    """
    bx = dcm_offset_bounds_x(step_x, omega, step_duration)
    lo, hi = dcm_offset_bounds_y(width, omega, step_duration, 1)
    E2 = math.exp(omega * next_duration)
    x = _shrunk(((step_x[0] + bx[0]) / E2, (step_x[1] + bx[1]) / E2), margin_x, "dcm_margin_x")
    ylo, yhi = _shrunk(((width[0] - hi) / E2, (width[1] - lo) / E2), margin_y, "dcm_margin_y")
    return x, ((ylo, yhi) if side > 0 else (-yhi, -ylo))


def _shrunk(bounds: tuple[float, float], margin: float, name: str) -> tuple[float, float]:
    lo, hi = bounds[0] + margin, bounds[1] - margin
    if lo > hi:
        raise ConfigError(f"limits.{name} = {margin} m leaves no DCM offset: the bounds are "
                          f"[{bounds[0]:.4f}, {bounds[1]:.4f}] m, so it must be at most {(bounds[1] - bounds[0]) / 2:.4f} m")
    return lo, hi


def dcm_offset_bounds_y(width: tuple[float, float], omega: float, step_duration: float, side: int,
                        margin: float = 0.0) -> tuple[float, float]:
    """Lateral DCM-offset bounds for the alternating gait (infinity-step capturability).

    With ``E = exp(omega T)`` and the step width limited to ``[w_min, w_max]``, the LIP
    DCM relative to the stance foot, mapped step to step by ``z' = -(E z + w)``, stays
    bounded iff ``side * b`` lies in ``[(E w_min - w_max), (E w_max - w_min)] / (E^2 - 1)``.
    The periodic gait of width ``w`` has ``side * b = w / (1 + E)``, strictly inside for
    ``w_min < w < w_max``. ``side`` is that of the current stance foot (+1 left).
    ``margin`` shrinks the interval on both sides (``limits.dcm_margin_y``).
    """
    w_min, w_max = width
    E = math.exp(omega * step_duration)
    lo = (E * w_min - w_max) / (E * E - 1.0)
    hi = (E * w_max - w_min) / (E * E - 1.0)
    lo, hi = _shrunk((lo, hi), margin, "dcm_margin_y")
    return (lo, hi) if side > 0 else (-hi, -lo)


@dataclass(frozen=True)
class GaitState:
    """What the NMPC needs to know of the gait at one instant.

    Attributes:
        step_index: index n of the current step (stance on foothold n).
        time_remaining: time left in the current step t_rem, s, in (0, T].
        support: actual position of the current stance foot (ankle), m, shape (3,).
        side: stance side of the current step, +1 left, -1 right.
        foothold_refs: reference footholds n+1 .. n+N_f+1, m, shape (N_f + 1, 3). The
            last row is only used as the far boundary of the CoM reference (eq. 8).
        com_height_refs: h_c_ref for the current and the N_f+1 next steps, m.
        elapsed: time since the current step started, s (fixed timing: T - t_rem).
        swing_foot: where the swing foot is now (x, y), m, for a plant whose swing foot travels
            (the robot): with ``timing.swing_speed`` the landing point stays within its reach in
            the remaining time. None: it can land anywhere in the step range (the IPF plants).
        next_duration: duration of the step after the current one, s (adaptive timing with
            ``timing.next_durations``); None: T, as every later step.
        landing: the first landing point (x, y), m, fixed: the plant's swing foot is committed to
            it (late in its swing); None: the NMPC chooses it.
        min_time_remaining: adaptive timing: the soonest the plant can end the current step, s (its
            swing foot's earliest landing); None: ``timing.min_duration`` alone bounds it.
        cop_offset: how far the plant's CoP lies from the model's (eq. 1) in each interval of the
            horizon, for what the model leaves out, m, shape (N_h, 2): a robot's swinging leg, whose
            angular momentum rate ``Ld`` about the CoM moves the CoP by ``(-Ld_y, Ld_x) / (m g)``.
            The CoP bounds hold for the model's CoP plus this offset, and the plan's CoP includes it.
            None: zero.
    """

    step_index: int
    time_remaining: float
    support: np.ndarray
    side: int
    foothold_refs: np.ndarray
    com_height_refs: np.ndarray
    elapsed: float = 0.0
    swing_foot: np.ndarray | None = None
    next_duration: float | None = None
    landing: np.ndarray | None = None
    min_time_remaining: float | None = None
    cop_offset: np.ndarray | None = None


def gait_state(gait: GaitConfig, time_in_gait: float, support: np.ndarray, n_future: int,
               com_height: float, step_index: int | None = None, time_remaining: float | None = None,
               elapsed: float | None = None) -> GaitState:
    """Gait state at ``time_in_gait`` (s since the gait started) on the given support.

    ``step_index`` may be passed by a simulation that counts steps itself; otherwise it is
    derived from the time. With adaptive step timing the simulation also passes the current
    step's ``time_remaining`` and ``elapsed`` time (the step's end is the plans', not ``(n + 1) T``).
    """
    T = gait.step_duration
    if not math.isfinite(time_in_gait) or time_in_gait < 0.0:
        raise ConfigError(f"time_in_gait must be finite and >= 0, got {time_in_gait}")
    n = int(math.floor(time_in_gait / T + 1e-9)) if step_index is None else int(step_index)
    if time_remaining is None:
        t_rem = (n + 1) * T - time_in_gait
        t_rem = min(max(t_rem, 1e-9), T)
        elapsed = T - t_rem
    else:
        if not (math.isfinite(time_remaining) and time_remaining > 0.0):
            raise ConfigError(f"time_remaining must be finite and > 0, got {time_remaining}")
        t_rem = float(time_remaining)
        elapsed = max(float(elapsed if elapsed is not None else 0.0), 0.0)
    support = np.asarray(support, dtype=float).reshape(3)
    refs = np.empty((n_future + 1, 3))
    px, py = support[:2].tolist()  # as floats: the same arithmetic as on the array's entries
    xs = []
    for j in range(n_future + 1):
        k = n + 1 + j
        side_prev = gait.side(k - 1)
        x = px + gait.step_length
        z = gait.height_at(x) if gait.terrain else gait.height(k)
        py = py - side_prev * gait.step_width
        refs[j] = (x, py, z)
        xs.append(x)
        px = x
    heights = np.array([com_height + gait.com_height_offset(float(support[0]))]
                       + [com_height + gait.com_height_offset(x) for x in xs])
    return GaitState(n, t_rem, support, gait.side(n), refs, heights, elapsed)


def periodic_initial_state(gait: GaitConfig, omega: float, support: np.ndarray,
                           com_height: float) -> tuple[np.ndarray, np.ndarray]:
    """CoM position and velocity at rest on the periodic gait's initial DCM offset.

    At the start of a stance the LIP DCM relative to the stance foot is
    ``s / (E - 1)`` along x and ``-side * w / (1 + E)`` along y (``E = exp(omega T)``);
    with zero velocity the CoM sits at that DCM.
    """
    E = math.exp(omega * gait.step_duration)
    side = gait.side(0)
    support = np.asarray(support, dtype=float)
    com = support.copy()
    com[0] += gait.step_length / (E - 1.0)
    com[1] += -side * gait.step_width / (1.0 + E)
    com[2] += com_height
    return com, np.zeros(3)
