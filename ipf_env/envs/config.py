"""The environments' keyword arguments (validated; errors name the kwarg) and what they select:
the weight groups of the action, the scenario each env simulates."""

from __future__ import annotations

import math
from functools import cache
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ipf_env.core.plant_config import PlantConfig
from ipf_env.core.pushes import Push
from ipf_env.core.randomization import RandomizeConfig
from ipf_env.core.scenario import DEFAULT_REPLAN_PERIOD, Scenario, deep_merge, load_scenario
from ipf_env.core.tracking_config import TrackingConfig
from nmpc.config import WEIGHT_NAMES, validate
from nmpc.gait import GaitConfig

#: Weight groups, one action each, by balance strategy (``adjusted_weights="strategies"``).
STRATEGY_GROUPS: dict[str, tuple[str, ...]] = {
    "com": ("alpha_cx", "alpha_cy"),
    "height": ("alpha_cz",),
    "hip": ("alpha_theta_r", "alpha_theta_p"),
    "stepping": ("delta_dx", "delta_dy"),
    "ankle": ("lambda_xi",),
}


class PushEnvConfig(BaseModel):
    """Keyword arguments of the push-recovery environments (validated; errors name the kwarg)."""

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    feet: Literal["finite", "point"] = Field("finite", description="finite (box) or point feet")
    nmpc: str | None = Field(None, description="NMPC config name/path; default finite_feet / point_feet by feet")
    plant: Literal["ipf", "ipf_ideal", "coman"] = Field(
        "ipf", description="ipf or ipf_ideal (IPFPush envs), coman (ComanPush envs, set by the id)")
    walking: bool = Field(False, description="walk forward with step_length instead of stepping in place")
    step_length: float = Field(0.15, ge=-0.3, le=0.3, description="step length when walking, m")
    step_duration: float | None = Field(
        None, gt=0.0, le=1.0, description="T, s; default 0.8 finite / 0.2 point (0.3 point feet on the robot)")
    step_width: float = Field(0.145, gt=0.05, le=0.3, description="step width, m")
    replan_period: float = Field(DEFAULT_REPLAN_PERIOD, gt=0.0, le=0.1, description="simulated seconds per env step")
    episode_duration: float = Field(6.0, gt=0.0, le=600.0, description="simulated seconds before truncation")
    adjusted_weights: str | tuple[str, ...] = Field(
        "strategies", description="'strategies' (5 groups), 'all' (18 weights) or a list of weight names")
    log_range: float = Field(1.0, gt=0.0, le=4.0, description="weights span Table II x 10^[-log_range, log_range]")
    adjust_timing: bool = Field(
        False, description="one more action: how readily the current step ends (adaptive-timing NMPC only)")
    timing_log_range: float = Field(
        4.0, gt=0.0, le=8.0, description="adjust_timing, u > 0: trigger slack x 10^(u timing_log_range)")
    push_force_range: tuple[float, float] = Field((0.0, 200.0), description="push magnitude range, N")
    push_direction_range: tuple[float, float] = Field((-math.pi, math.pi), description="push direction range, rad (0 = +x)")
    push_onset_range: tuple[float, float] = Field(
        (1.5, 3.5), description="push onset range (simulation clock; COMAN's QP and the IPF plants start stepping at 0), s")
    push_duration_range: tuple[float, float] = Field((0.1, 0.1), description="push duration range, s")
    pushes: tuple[Push, ...] | None = Field(None, description="fixed pushes; replaces the random draw")
    randomize: RandomizeConfig | None = Field(
        None, description="ComanPush: randomised conditions per episode (RandomizeConfig; the controller not told), "
                          "e.g. {} for ComanVersatile-v0's ranges; None: the nominal robot")
    alive_bonus: float = Field(1.0, ge=0.0, description="reward per step standing")
    velocity_weight: float = Field(0.5, ge=0.0, description="reward -this x |v_xy - v_ref|^2, (m/s)^-2")
    upright_weight: float = Field(1.0, ge=0.0, description="reward -this x (roll^2 + pitch^2), rad^-2")
    action_weight: float = Field(0.05, ge=0.0, description="reward -this x mean(a^2)")
    fall_penalty: float = Field(50.0, ge=0.0, description="reward -this on the step the robot falls")
    tracking: TrackingConfig = Field(
        default_factory=TrackingConfig, description="ComanPush: the robot's tracking options (TrackingConfig), e.g. "
                                                    "{'controller': 'servo'}; default the whole-body QP")
    plant_options: PlantConfig = Field(
        PlantConfig(), description="IPFPush: options of the reduced plant (PlantConfig), e.g. {'swing_speed': 1.5}")
    render_width: int = Field(480, ge=64, le=2048, description="rgb_array frame width, px")
    render_height: int = Field(360, ge=64, le=2048, description="rgb_array frame height, px")

    @field_validator("push_force_range", "push_direction_range", "push_onset_range", "push_duration_range")
    @classmethod
    def _ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not (math.isfinite(v[0]) and math.isfinite(v[1]) and v[0] <= v[1]):
            raise ValueError(f"expected a finite (low, high) with low <= high, got {v}")
        return v

    @field_validator("adjusted_weights")
    @classmethod
    def _weights(cls, v: str | tuple[str, ...]) -> str | tuple[str, ...]:
        if isinstance(v, str):
            if v not in ("strategies", "all"):
                raise ValueError(f"expected 'strategies', 'all' or a list of weight names, got {v!r}")
            return v
        unknown = [w for w in v if w not in WEIGHT_NAMES]
        if unknown or not v:
            raise ValueError(f"unknown weight names {unknown}; allowed: {list(WEIGHT_NAMES)}")
        return tuple(v)

    @model_validator(mode="after")
    def _durations(self) -> PushEnvConfig:
        if self.push_duration_range[0] <= 0.0:
            raise ValueError(f"push_duration_range must be > 0, got {self.push_duration_range}")
        if self.push_force_range[0] < 0.0:
            raise ValueError(f"push_force_range must be >= 0, got {self.push_force_range}")
        if self.plant == "coman" and self.plant_options != PlantConfig():
            raise ValueError(f"plant_options = {self.plant_options.model_dump(exclude_defaults=True)} are the reduced "
                             "plant's; plant 'coman' takes tracking options instead")
        if self.plant != "coman" and self.randomize is not None:
            raise ValueError(f"randomize = {self.randomize.model_dump()} randomises the robot; plant {self.plant!r} "
                             "has none (use plant 'coman')")
        if self.plant != "coman" and self.tracking.model_fields_set:
            raise ValueError(f"tracking = {self.tracking.model_dump(exclude_unset=True)} are the robot's; plant "
                             f"{self.plant!r} takes plant_options instead")
        return self

    @property
    def groups(self) -> tuple[tuple[str, ...], ...]:
        if self.adjusted_weights == "strategies":
            return tuple(STRATEGY_GROUPS.values())
        if self.adjusted_weights == "all":
            return tuple((w,) for w in WEIGHT_NAMES)
        return tuple((w,) for w in self.adjusted_weights)

    @property
    def group_names(self) -> tuple[str, ...]:
        """Names of the weight groups (one action each; ``adjust_timing`` adds ``timing`` after them)."""
        if self.adjusted_weights == "strategies":
            return tuple(STRATEGY_GROUPS)
        return tuple(g[0] for g in self.groups)

    @property
    def action_names(self) -> tuple[str, ...]:
        return self.group_names + (("timing",) if self.adjust_timing else ())

    def scenario(self, duration: float = 60.0) -> Scenario:
        robot_points = self.plant == "coman" and self.feet == "point"
        T = self.step_duration or (0.8 if self.feet == "finite" else 0.3 if robot_points else 0.2)
        gait = GaitConfig(step_duration=T, step_length=self.step_length if self.walking else 0.0,
                          step_width=self.step_width)
        nmpc = self.nmpc or ("finite_feet" if self.feet == "finite" else "point_feet")
        overrides, tracking = {}, self.tracking
        if robot_points and self.nmpc is None:  # the settings of the shipped point-foot robot scenario
            robot = point_feet_robot()
            overrides = robot.nmpc_overrides
            tracking = deep_merge(robot.tracking.model_dump(exclude_unset=True),
                                  self.tracking.model_dump(exclude_unset=True))
        return Scenario(name="push_env", nmpc=nmpc, nmpc_overrides=overrides, plant=self.plant, duration=duration,
                        gait=gait, replan_period=self.replan_period, tracking=tracking,
                        plant_options=self.plant_options)


#: The shipped scenario whose NMPC overrides and tracking options the point-foot robot env takes.
POINT_FEET_ROBOT_SCENARIO = "coman_passage_point_feet"


@cache
def point_feet_robot() -> Scenario:
    """The shipped point-foot robot scenario (hard CoP, lateral DCM bounds 2 cm inside, T = 0.3 s,
    one QP per 4 ms on a 2 ms physics step): its settings are the env's with ``feet="point"``."""
    return load_scenario(POINT_FEET_ROBOT_SCENARIO)


def parse_env_config(kwargs: dict[str, Any]) -> PushEnvConfig:
    return validate(PushEnvConfig, kwargs, "environment kwargs")
