"""The simulation protocol: what the runner, the environments and the tuning tools use of a plant.

Both plants implement it (:class:`ipf_env.ipf.simulation.IPFSimulation` and
:class:`ipf_env.coman.simulation.ComanSimulation`); code above the plants types against
:class:`Simulation`, never against one plant's internals. One :meth:`Simulation.control_step`
is one NMPC replan followed by the plant's integration up to the next one.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from ipf_env.core.pushes import Push
from ipf_env.core.results import SimulationResult
from ipf_env.core.step_clock import StepClock
from nmpc import NMPC, IPFState, Plan
from nmpc.exceptions import ConfigError
from nmpc.gait import GaitConfig


@runtime_checkable
class Simulation(Protocol):
    """A closed loop of the NMPC on one plant, advanced one replan period at a time."""

    controller: NMPC
    gait: GaitConfig
    omega: float
    plan: Plan | None
    pushes: tuple[Push, ...]
    fell: bool
    fall_time: float | None
    step_index: int
    clock: StepClock  # when the current step ends (a scheduler may cap it: StepClock.set_cap)

    @property
    def dt(self) -> float:
        """Simulated seconds per :meth:`control_step` (the replan period)."""

    @property
    def time(self) -> float:
        """Simulation clock, s (pushes and outputs use it)."""

    @property
    def gait_start(self) -> float:
        """Simulation time at which the gait starts, s (pushes in sweeps are placed from it)."""

    @property
    def support(self) -> np.ndarray:
        """Position of the current stance foot (ankle), m."""

    @property
    def phase(self) -> float:
        """Fraction of the current step elapsed, in [0, 1)."""

    @property
    def step_time_remaining(self) -> float:
        """Time left in the current step, s (the latest plan's with adaptive step timing)."""

    def reset(self, pushes: Sequence[Push] | None = None) -> None:
        """Back to the initial state, with these pushes (default: the scenario's)."""

    def control_step(self) -> None:
        """One NMPC solve on the measured state, then the plant until the next solve (or a fall)."""

    def measured_state(self) -> IPFState:
        """The state the NMPC is given (CoM, its velocity, body angles and rates)."""

    def plant_state(self) -> IPFState:
        """The plant's true state, for rewards and plots (read-only use)."""

    def result(self) -> SimulationResult:
        """Trajectory, plans, steps and the summary of the run so far."""


def ticks(value: float, h: float, name: str) -> int:
    """``value`` seconds as a whole number of integration steps ``h``; a ConfigError otherwise."""
    n = int(round(value / h))
    if n < 1 or abs(n * h - value) > 1e-9:
        raise ConfigError(f"{name} = {value} s must be a positive multiple of the integration step {h} s")
    return n
