"""When the current step ends: fixed (``gait.step_duration``) or the plans' (adaptive step timing).

Both plants keep one :class:`StepClock`. With fixed timing step ``n`` spans ``[n T, (n + 1) T)``
of the gait clock, as before; with ``timing.adaptive`` each plan says how long the current step
still lasts (``Plan.time_remaining``) and the clock moves the step's end there; the next step
starts when it ends (or, on the robot, when the swing foot touches down) and lasts ``T`` until a
plan says otherwise. A scheduler (the envs' ``adjust_timing`` action) may also cap the current
step's duration (:meth:`StepClock.set_cap`). With ``follows_touchdown`` (the robot's
``tracking.landing: contact``) fixed timing too keeps each step's start and end in ticks: a step
starts at the touchdown that ended the one before and ends T later, put on the replan grid
(``grid``), and the NMPC is given the step's remaining and elapsed time. Times are in physics ticks of the gait clock.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from nmpc.gait import GaitState


@dataclass
class StepClock:
    step_ticks: int
    h: float
    adaptive: bool
    nominal: float = 0.0  # gait.step_duration, s (fixed timing's phase uses it as before)
    start: int = 0
    end: int = 0
    cap: int | None = None  # longest duration of the current step, ticks (None: no cap)
    cap_floor: int = 1  # a capped step still lasts this long after the tick the cap applies at
    next_duration: float | None = None  # the latest plan's duration of the next step, s (None: T)
    follows_touchdown: bool = False  # fixed timing: steps start at the touchdowns, not at n T
    grid: int = 1  # follows_touchdown, fixed timing: a step's planned end is put on this grid of ticks

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.start, self.end = 0, self.step_ticks
        self.next_duration = None

    @property
    def ticked(self) -> bool:
        """Whether the step's start and end are kept in ticks (adaptive timing, or a fixed one that
        follows the touchdowns)."""
        return self.adaptive or self.follows_touchdown

    @property
    def duration(self) -> float:
        """Planned duration of the current step, s (fixed timing: the nominal)."""
        return (self.end - self.start) * self.h if self.ticked else self.nominal

    def phase(self, t: float, step_index: int) -> float:
        """Fraction of the current step elapsed at gait time ``t`` (fixed timing: ``t / T - n``)."""
        if not self.ticked:
            return t / self.nominal - step_index
        return (t / self.h - self.start) / max(self.end - self.start, 1)

    def remaining(self, tick: int) -> float:
        return (self.end - tick) * self.h

    def gait_state(self, controller, t: float, support, step_index: int, tick: int) -> GaitState:
        """The NMPC's gait state at gait time ``t`` (with adaptive timing: this step's remaining and
        elapsed time)."""
        if self.adaptive and self.cap is not None:
            self.end = min(self.end, max(self.start + self.cap, tick + self.cap_floor))
        if not self.ticked:
            return controller.gait_state(t, support, step_index)
        # a step waiting for its touchdown past its planned end ends at the next tick for the NMPC
        remaining = max(self.remaining(tick), self.h)
        gs = controller.gait_state(t, support, step_index, remaining, (tick - self.start) * self.h)
        if self.next_duration is not None:  # as the last plan of this step planned it
            gs = dataclasses.replace(gs, next_duration=self.next_duration)
        return gs

    def set_cap(self, duration: float | None, floor: float) -> None:
        """Adaptive timing: the current (and every later) step lasts at most ``duration`` s, but never
        ends sooner than ``floor`` s after the replan that applies the cap (None: no cap)."""
        self.cap = None if duration is None else self._ticks(duration)
        self.cap_floor = self._ticks(floor)

    def follow(self, plan, tick: int) -> None:
        """Adaptive timing: the current step ends where the new plan says (never before the next tick)."""
        if self.adaptive:
            self.end = tick + self._ticks(plan.time_remaining)
            self.next_duration = plan.next_duration

    def due(self, tick: int) -> bool:
        return tick >= self.end

    def next_step(self, tick: int) -> None:
        """The next step starts at ``tick`` with the nominal duration (or the one the last plan gave it)."""
        n = self.step_ticks if self.next_duration is None else self._ticks(self.next_duration)
        self.start, self.end = tick, tick + n
        if self.follows_touchdown and not self.adaptive and self.grid > 1:
            # on the replan grid (the nominal duration within half a replan period): the NMPC meets
            # the remaining times of the fixed gait, not one set per touchdown tick
            self.end = max(int(round(self.end / self.grid)) * self.grid, tick + self.grid)
        self.next_duration = None

    def _ticks(self, seconds: float) -> int:
        """A duration in ticks, at least one."""
        return max(int(round(seconds / self.h)), 1)
