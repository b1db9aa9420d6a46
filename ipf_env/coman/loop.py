"""What the robot's helpers read of the closed loop: the references (:mod:`ipf_env.coman.references`),
the start-up (:mod:`ipf_env.coman.startup`) and the trackers (:mod:`ipf_env.coman.trackers`) are
given a :class:`RobotLoop` (:class:`~ipf_env.coman.simulation.ComanSimulation` is one) and use
nothing else of it; none of them imports the simulation.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from ipf_env.coman.model import ComanIndex
from ipf_env.coman.swing import SwingGenerator
from ipf_env.coman.tracking import SwingFoot, WholeBodyTracker
from ipf_env.core.pushes import Push
from ipf_env.core.step_clock import StepClock
from ipf_env.core.tracking_config import TrackingConfig
from nmpc import NMPC, Plan
from nmpc.gait import GaitConfig

__all__ = ["RobotLoop"]


class RobotLoop(Protocol):
    """The closed loop's state and the two actions its helpers take (see the module docstring)."""

    model: mujoco.MjModel  # the simulated robot
    data: mujoco.MjData
    control_model: mujoco.MjModel  # the controller's (nominal) model
    ix: ComanIndex
    tracking: TrackingConfig
    tracker: WholeBodyTracker  # the whole-body IK and its feed-forward
    controller: NMPC
    gait: GaitConfig
    plan: Plan | None
    clock: StepClock
    pushes: tuple[Push, ...]
    ankle_target: dict[str, np.ndarray]  # per side, the ankle's IK target (world), m
    swing: SwingFoot  # landing: clock: the swing foot's commanded state
    swing_gen: SwingGenerator  # landing: contact: the swing's reference
    lifted: bool  # landing: contact: the swing foot has left the ground this step
    contact_landing: bool
    step_index: int
    tick: int
    h: float  # the physics step, s
    ik_ticks: int
    shift_ticks: int
    omega: float
    home_ctrl: np.ndarray
    fell: bool

    @property
    def time(self) -> float: ...

    @property
    def phase(self) -> float: ...

    @property
    def support(self) -> np.ndarray: ...

    @property
    def step_end(self) -> float: ...

    def stance_side(self, step_index: int) -> str: ...

    def sole_point(self, side: str) -> np.ndarray: ...

    def swing_may_land(self) -> bool: ...

    def sensed(self) -> mujoco.MjData:
        """The controller's view of the robot's state (the simulation's data, or its measurement)."""

    def integrate(self, q_prev: np.ndarray, q_next: np.ndarray, n: int, force: np.ndarray) -> None:
        """``n`` physics steps towards the joint targets ``q_next`` under the push ``force``."""
