"""The swing foot's reference, re-planned every IK period from its current desired state.

A :class:`SwingGenerator` starts at lift-off from the *measured* ankle and, at each
:meth:`~SwingGenerator.plan`, fits new quintics from the reference's current position, velocity
and acceleration over the time that is left. A re-timed step (a new ``t_end``) or a moved foothold
changes the rest of the curve, never the reference itself: position, velocity and acceleration are
continuous through any re-plan (Khadiv et al., T-RO 2020, regenerate the swing at every control
cycle; IHMC's swing starts from the measured sole and blends foothold changes into its end
constraint).

Along x and y the ankle moves to the foothold and arrives ``settle_fraction`` of the swing before
its end; the foothold is followed until ``freeze_fraction`` of the swing and frozen after, so the
last part of the swing lands where it aims. Vertically it rises to ``lift`` above the higher of
its start and landing heights over the first ``rise_fraction`` of the swing, stays there, and
descends to reach the ground ``land_early`` s before the step's planned end with a downward
velocity ``touchdown_velocity``; it then keeps descending at that velocity, at most ``max_depth``
below the ground, until the foot touches down (the simulation ends the step on contact). A
foothold move during the descent arrives by the landing time, or, with
``descent_max_acceleration``, no faster than that bound allows: the foot lands on time, short of a
late move, rather than the reference stepping.

Times are absolute (s); positions are the ankle's, in the world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Quintic", "SwingGenerator", "SwingParameters"]


@dataclass(frozen=True)
class Quintic:
    """``x(t0 + s) = sum_k c_k s^k`` for ``s`` in ``[0, T]``; beyond ``T`` the end state is kept
    (the end velocity integrated: a constant-velocity extension)."""

    t0: float
    T: float
    c: tuple[float, float, float, float, float, float]

    @classmethod
    def fit(cls, t0: float, T: float, p0: float, v0: float, a0: float, p1: float, v1: float = 0.0,
            a1: float = 0.0) -> Quintic:
        """The quintic from ``(p0, v0, a0)`` at ``t0`` to ``(p1, v1, a1)`` at ``t0 + T`` (``T > 0``)."""
        T2, T3 = T * T, T * T * T
        T4, T5 = T3 * T, T3 * T2
        d = p1 - p0 - v0 * T - 0.5 * a0 * T2
        dv = v1 - v0 - a0 * T
        da = a1 - a0
        c3 = (10.0 * d - 4.0 * dv * T + 0.5 * da * T2) / T3
        c4 = (-15.0 * d + 7.0 * dv * T - da * T2) / T4
        c5 = (6.0 * d - 3.0 * dv * T + 0.5 * da * T2) / T5
        return cls(t0, T, (p0, v0, 0.5 * a0, c3, c4, c5))

    def __call__(self, t: float) -> tuple[float, float, float]:
        """Position, velocity, acceleration at time ``t``."""
        c0, c1, c2, c3, c4, c5 = self.c
        s = t - self.t0
        extra = 0.0
        if s > self.T:
            extra, s = s - self.T, self.T
        p = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        v = c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))
        a = 2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))
        if extra > 0.0:
            p, a = p + v * extra, 0.0
        return p, v, a


@dataclass(frozen=True)
class SwingParameters:
    """The swing's shape (:class:`~ipf_env.core.tracking_config.TrackingConfig` fields)."""

    lift: float = 0.05  # m above the higher of start and landing
    settle_fraction: float = 0.1  # of the swing: x, y arrive this early
    freeze_fraction: float = 0.8  # of the swing: the foothold is frozen after this
    rise_fraction: float = 0.3  # of the swing until the apex (and the descent's length)
    land_early: float = 0.02  # s before the planned end at which the ankle reaches the ground
    touchdown_velocity: float = 0.3  # m/s downward at the ground, and after it until contact
    max_depth: float = 0.02  # m below the ground the reference descends to at most
    max_acceleration: float = 30.0  # m/s^2 a re-planned rest-to-rest move may peak at (bounds a late cut)
    descent_max_acceleration: float | None = None  # m/s^2 a foothold move in the descent may peak at


class SwingGenerator:
    """The swing ankle's reference (see the module docstring): :meth:`start` at lift-off,
    :meth:`plan` at each IK period, :meth:`sample` at any time until the next plan."""

    def __init__(self, params: SwingParameters) -> None:
        self.p = params
        self.t_lift = 0.0
        self.ground_start = 0.0
        self.target = np.zeros(3)
        self._xy: tuple[Quintic, Quintic] | None = None
        self._z: Quintic | None = None
        self._t_land: float | None = None
        self._floor = -math.inf
        self.frozen = False

    def start(self, t: float, ankle: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Lift-off at ``t`` from the measured ankle position (3,) (and velocity, default at rest)."""
        v = np.zeros(3) if velocity is None else np.asarray(velocity, dtype=float)
        p = np.asarray(ankle, dtype=float)
        self.t_lift = float(t)
        self.ground_start = float(p[2])
        self.target = p.copy()
        self._t_land = None
        self._floor = -math.inf
        self.frozen = False
        # a zero-length plan: the start state, moving at its velocity, until the first plan
        self._xy = tuple(Quintic(t, 0.0, (float(p[k]), float(v[k]), 0.0, 0.0, 0.0, 0.0)) for k in range(2))
        self._z = Quintic(t, 0.0, (float(p[2]), float(v[2]), 0.0, 0.0, 0.0, 0.0))

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position, velocity and acceleration (3,) each at time ``t``."""
        x, y, z = self._xy[0](t), self._xy[1](t), self._z(t)
        pos = np.array([x[0], y[0], z[0]])
        vel = np.array([x[1], y[1], z[1]])
        acc = np.array([x[2], y[2], z[2]])
        if self._t_land is not None and pos[2] < self._floor:
            pos[2], vel[2], acc[2] = self._floor, 0.0, 0.0
        return pos, vel, acc

    def plan(self, t: float, t_end: float, foothold: np.ndarray) -> None:
        """Re-plan from the reference's state at ``t`` for a step that ends at ``t_end`` (s) with the
        ankle over ``foothold`` (3,): x, y and the ankle height with the sole on the ground there."""
        prm = self.p
        pos, vel, acc = self.sample(t)
        swing = max(t_end - self.t_lift, 1e-6)
        # the foothold is followed until the descent is planned and freeze_fraction of the swing passed
        if self._t_land is not None and t >= self.t_lift + prm.freeze_fraction * swing:
            self.frozen = True
        if not self.frozen:
            self.target = np.asarray(foothold, dtype=float).copy()
        target = self.target
        # x, y: to the target, arriving settle_fraction of the swing before its end, but no sooner
        # than the acceleration bound allows from here (a late cut or move arrives late)
        d = float(np.hypot(*(target[:2] - pos[:2])))
        t_xy = max(t_end - prm.settle_fraction * swing, t + self._least_time(d))
        if self._t_land is not None:
            t_arrive = self._t_land
            if prm.descent_max_acceleration is not None:  # a move in the descent may arrive after the landing
                t_arrive = max(t_arrive, t + self._least_time(d, prm.descent_max_acceleration))
            t_xy = min(t_xy, max(t_arrive, t))
        if t_xy > t + 1e-9:
            self._xy = tuple(Quintic.fit(t, t_xy - t, float(pos[k]), float(vel[k]), float(acc[k]), float(target[k]))
                             for k in range(2))
        else:  # arrived (or out of time): hold where the reference is
            self._xy = tuple(Quintic(t, 0.0, (float(pos[k]), 0.0, 0.0, 0.0, 0.0, 0.0)) for k in range(2))
        # z: rise to the apex, hold it, descend to the ground with the touchdown velocity. The
        # ground is reached land_early before the step's end, but never sooner than the shape
        # allows: a descent, once planned, is not hurried by a later cut (a late cut lands late)
        ground = float(target[2])
        top = max(self.ground_start, ground) + prm.lift
        vd = prm.touchdown_velocity
        self._floor = ground - prm.max_depth
        if self._t_land is not None:  # a planned descent keeps its landing time
            t_land = self._t_land
        else:
            t_land = max(t_end - prm.land_early, t_xy, t + self._least_time(max(float(pos[2]) - ground, 0.0)))
        span = max(t_land - self.t_lift, 1e-6)
        t_apex = self.t_lift + prm.rise_fraction * span
        t_descent = t_land - prm.rise_fraction * span
        if self._t_land is None and t < t_descent:
            # to the apex (then held), no faster than the acceleration bound allows
            t_goal = max(t_apex if t < t_apex else t_descent, t + self._least_time(abs(top - float(pos[2]))))
            self._z = Quintic.fit(t, max(t_goal - t, 1e-6), float(pos[2]), float(vel[2]), float(acc[2]), top)
            return
        self._t_land = t_land
        if t_land > t + 1e-9:
            self._z = Quintic.fit(t, t_land - t, float(pos[2]), float(vel[2]), float(acc[2]), ground, -vd, 0.0)
        else:  # past the landing time, still in the air: keep descending at the touchdown velocity
            z = max(float(pos[2]), self._floor)
            self._z = Quintic(t, 0.0, (z, -vd if z > self._floor else 0.0, 0.0, 0.0, 0.0, 0.0))

    @property
    def landing_time(self) -> float | None:
        """When the reference reaches the ground, once its descent is planned (else None), s."""
        return self._t_land

    def fraction(self, t: float, t_end: float) -> float:
        """Fraction of the swing elapsed at ``t`` for a step ending at ``t_end`` (in [0, 1])."""
        swing = t_end - self.t_lift
        return 1.0 if swing <= 0.0 else min(max((t - self.t_lift) / swing, 0.0), 1.0)

    def earliest_end(self, t: float) -> float:
        """The earliest end of the step that this swing can land for, planned at ``t``: its landing
        time (or, before its descent, the least descent from where it is) plus ``land_early``. A
        simulation keeps a re-timed step from ending sooner."""
        if self._t_land is not None:
            return self._t_land + self.p.land_early
        pos = self.sample(t)[0]
        d = pos - self.target
        return t + max(self._least_time(float(np.hypot(d[0], d[1]))), self._least_time(max(float(d[2]), 0.0))) \
            + self.p.land_early

    def least_swing_time(self) -> float:
        """The shortest whole swing this shape allows: up ``lift`` and down again within
        ``max_acceleration``, plus ``land_early``, s."""
        return 2.0 * self._least_time(self.p.lift) + self.p.land_early

    def _least_time(self, distance: float, acceleration: float | None = None) -> float:
        """The shortest rest-to-rest quintic over ``distance`` within ``acceleration`` (default
        ``max_acceleration``; its peak acceleration is ``10 / sqrt(3) d / T^2``)."""
        a = self.p.max_acceleration if acceleration is None else acceleration
        return math.sqrt(10.0 / math.sqrt(3.0) * distance / a)

