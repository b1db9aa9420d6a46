"""Typed NMPC configuration: Table II weights, horizon, constraints, SQP settings.

A config is a YAML file validated into frozen pydantic models. Every field carries its
unit; a bad value raises :class:`~nmpc.exceptions.ConfigError` naming the field, the value
and what is allowed.
"""

from __future__ import annotations

import math
import numbers
import typing
from importlib.resources import files
from operator import itemgetter
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .exceptions import ConfigError

#: Folder of the shipped NMPC configs (``configs/nmpc``, package data ``nmpc.configs``: Table II and the ablations).
CONFIG_DIR = Path(str(files("nmpc.configs")))

#: Names of the 18 weights of Table II, in the paper's order.
WEIGHT_NAMES: tuple[str, ...] = (
    "alpha_cx", "alpha_cy", "alpha_cz", "alpha_theta_r", "alpha_theta_p",
    "beta_cx", "beta_cy", "beta_cz", "beta_theta_r", "beta_theta_p",
    "gamma_cx", "gamma_cy", "gamma_cz", "gamma_theta_r", "gamma_theta_p",
    "delta_dx", "delta_dy", "lambda_xi",
)

#: Order of the five motion channels of the decision vector (eq. 5).
CHANNELS: tuple[str, ...] = ("cx", "cy", "cz", "theta_r", "theta_p")


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


def _range_field(description: str) -> object:
    return Field(description=description)


class Interval(_Frozen):
    """A closed interval ``[low, high]`` with ``low <= high``."""

    low: float
    high: float

    @model_validator(mode="before")
    @classmethod
    def _from_pair(cls, value: object) -> object:
        if isinstance(value, (list, tuple)):
            if len(value) != 2:
                raise ValueError(f"expected a pair [low, high], got {len(value)} values")
            return {"low": value[0], "high": value[1]}
        return value

    @model_validator(mode="after")
    def _ordered(self) -> Interval:
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            raise ValueError(f"bounds must be finite, got [{self.low}, {self.high}]")
        if self.low > self.high:
            raise ValueError(f"low {self.low} is above high {self.high}")
        return self

    def as_tuple(self) -> tuple[float, float]:
        return (self.low, self.high)


class ModelConfig(_Frozen):
    """Physical parameters of the nonlinear IPF model (eq. 1)."""

    mass: float = Field(31.46, gt=0.0, description="robot mass m, kg")
    gravity: float = Field(9.81, gt=0.0, description="gravitational acceleration g, m/s^2")
    inertia_x: float = Field(0.3146, gt=0.0, description="flywheel inertia I_x about the roll axis, kg m^2")
    inertia_y: float = Field(0.3146, gt=0.0, description="flywheel inertia I_y about the pitch axis, kg m^2")
    com_height: float = Field(0.4668, gt=0.05, lt=2.0, description="nominal pendulum height h_c_ref, m")

    @property
    def omega(self) -> float:
        """Nominal natural frequency omega_0 = sqrt(g / h_c_ref), 1/s (eq. 7)."""
        return math.sqrt(self.gravity / self.com_height)


class HorizonConfig(_Frozen):
    """Prediction grid of eq. 2-3."""

    dt: float = Field(0.1, gt=0.0, le=1.0, description="sampling period Delta t, s")
    n_samples: int = Field(10, ge=2, le=100, description="horizon length N_h, samples")

    @property
    def duration(self) -> float:
        """Horizon length N_h * dt, s."""
        return self.n_samples * self.dt


class Weights(_Frozen):
    """The 18 cost weights of eq. 4 (Table II)."""

    alpha_cx: float = Field(gt=0.0, description="CoM x position tracking, 1/m^2")
    alpha_cy: float = Field(gt=0.0, description="CoM y position tracking, 1/m^2")
    alpha_cz: float = Field(gt=0.0, description="CoM height tracking, 1/m^2")
    alpha_theta_r: float = Field(gt=0.0, description="body roll tracking, 1/rad^2")
    alpha_theta_p: float = Field(gt=0.0, description="body pitch tracking, 1/rad^2")
    beta_cx: float = Field(ge=0.0, description="CoM x velocity, s^2/m^2")
    beta_cy: float = Field(ge=0.0, description="CoM y velocity, s^2/m^2")
    beta_cz: float = Field(ge=0.0, description="CoM z velocity, s^2/m^2")
    beta_theta_r: float = Field(ge=0.0, description="roll rate, s^2/rad^2")
    beta_theta_p: float = Field(ge=0.0, description="pitch rate, s^2/rad^2")
    gamma_cx: float = Field(gt=0.0, description="CoM x acceleration, s^4/m^2")
    gamma_cy: float = Field(gt=0.0, description="CoM y acceleration, s^4/m^2")
    gamma_cz: float = Field(gt=0.0, description="CoM z acceleration, s^4/m^2")
    gamma_theta_r: float = Field(gt=0.0, description="roll acceleration, s^4/rad^2")
    gamma_theta_p: float = Field(gt=0.0, description="pitch acceleration, s^4/rad^2")
    delta_dx: float = Field(gt=0.0, description="foothold x tracking, 1/m^2")
    delta_dy: float = Field(gt=0.0, description="foothold y tracking, 1/m^2")
    lambda_xi: float = Field(gt=0.0, description="CoP slack, 1/m^2")

    def as_dict(self) -> dict[str, float]:
        return {name: float(getattr(self, name)) for name in WEIGHT_NAMES}

    def array(self) -> np.ndarray:
        """The 18 weights as one array, in :data:`WEIGHT_NAMES` order."""
        return np.array(_WEIGHT_GETTER(self.__dict__), dtype=float)

    def scaled(self, factors: dict[str, float]) -> Weights:
        """Weights multiplied by ``factors`` (missing names keep their value)."""
        unknown = set(factors) - set(WEIGHT_NAMES)
        if unknown:
            raise ConfigError(f"unknown weight names {sorted(unknown)}; allowed: {list(WEIGHT_NAMES)}")
        f = [1.0] * len(WEIGHT_NAMES)
        for name, factor in factors.items():
            f[WEIGHT_NAMES.index(name)] = factor
        return self.scaled_by(f)

    def scaled_by(self, factors) -> Weights:
        """Weights multiplied elementwise by ``factors`` (18 real numbers in :data:`WEIGHT_NAMES` order,
        each converted to a float first; a factor of 1 keeps its weight exactly); what a scheduler
        calls every step."""
        if np.shape(factors) != (len(WEIGHT_NAMES),):
            raise ConfigError(f"weight factors must be {len(WEIGHT_NAMES)} numbers, got shape {np.shape(factors)}")
        values = []
        for name, v, x in zip(WEIGHT_NAMES, _WEIGHT_GETTER(self.__dict__), factors):
            if not isinstance(x, numbers.Real):
                raise ConfigError(f"weight factor for {name!r} must be a real number, got {x!r}")
            factor = float(x)
            if not (math.isfinite(factor) and factor > 0.0):
                raise ConfigError(f"weight factor for {name!r} must be finite and > 0, got {factor}")
            values.append(v * factor)
        return Weights(**dict(zip(WEIGHT_NAMES, values)))


_WEIGHT_GETTER = itemgetter(*WEIGHT_NAMES)


class CopConfig(_Frozen):
    """CoP constraints of eq. 9 (soft) or their hard version (slacks fixed at 0)."""

    x: Interval = Field(description="CoP bounds about the ankle along x, m; point feet: [0, 0]")
    y: Interval = Field(description="CoP bounds about the ankle along y, m; point feet: [0, 0]")
    soft: bool = Field(True, description="soft constraints with the 4 slacks (eq. 9); false = hard CoP")
    max_slack: float = Field(1.0, gt=0.0, description="magnitude bound on each slack, m (numerical safeguard)")


class LimitsConfig(_Frozen):
    """Physical limits ("other physical limitations", from arXiv 1902.06770)."""

    step_x: Interval = Field(description="foothold x relative to the previous foothold, m")
    step_y_first: Interval = Field(
        description="first foothold y away from the stance foot (positive = away), m"
    )
    step_y_later: Interval = Field(description="later footholds y away from the previous one, m")
    com_height_band: float = Field(0.1, gt=0.0, description="|c_z - c_z_ref| bound, m")
    roll: Interval = Field(description="body roll theta_r on a left stance (mirrored on a right stance), rad")
    pitch: Interval = Field(description="body pitch theta_p, rad")
    torque_x: Interval = Field(description="hip torque I_x thdd_r on a left stance (mirrored on right), N m")
    torque_y: Interval = Field(description="hip torque I_y thdd_p, N m")
    landing_speed_x: Interval = Field(description="rate of change of the planned landing point along x, m/s")
    landing_speed_y: Interval = Field(description="rate of change of the planned landing point along y, m/s")
    vertical_acc_margin: float = Field(
        1.0, gt=0.0, description="cdd_z >= -g + margin keeps the leg force positive, m/s^2"
    )
    dcm_margin_x: float = Field(
        0.0, ge=0.0, description="sagittal DCM-offset bounds (eq. 11) shrunk by this on both sides, m")
    dcm_margin_y: float = Field(
        0.0, ge=0.0, description="lateral DCM-offset bounds shrunk by this on both sides, m: keeps the final DCM "
                                 "away from the edges of the infinity-step viable set, where any error needs the "
                                 "widest (or narrowest) steps from then on")


class SQPConfig(_Frozen):
    """SQP settings (Sec. IV-C, eq. 12)."""

    max_iterations: int = Field(3, ge=1, le=100, description="N_s, maximum SQP iterations per solve")
    tolerance: float = Field(1e-8, ge=0.0, description="epsilon of eq. 12, in the units of each block (0: always run N_s)")
    termination: Literal["min", "max"] = Field(
        "min", description="eq. 12 uses min over blocks of max |dX|; 'max' is the stricter rule"
    )
    backend: str = Field("daqp", description="qpsolvers backend name")
    scale: bool = Field(True, description="Jacobi-scale variables and normalise constraint rows")


class StrategiesConfig(_Frozen):
    """Which balance strategies the NMPC may use (the paper's ablations, Sec. IV-B.1).

    The ankle strategy (the CoP inside the foot) is always available to finite feet.
    """

    hip: bool = Field(True, description="upper-body rotation; false pins thdd (and the angles) at 0")
    stepping: bool = Field(True, description="foothold adjustment; false pins the footholds to their references")
    height: bool = Field(True, description="height variation; false holds c_z within 2 mm of its reference")


class TimingConfig(_Frozen):
    """Step-timing adaptation (the paper's second future work; docs/nmpc.md, *Step timing*).

    Off (the paper): every step lasts ``gait.step_duration``. On: at every replan whose plan
    needs CoP slack beyond ``trigger_slack``, the NMPC is solved again for ``candidates``
    other remaining durations of the current step, on the replan grid, with the step's total
    duration in ``[min_duration, max_duration]`` and its end no earlier than the next replan;
    the plan with the least slack (then the least cost) is kept. Later steps keep the nominal
    duration, so the DCM-offset bounds (eq. 10-11), which describe the gait after the step, do not
    change. ``swing_speed`` couples the landing point to the remaining time on a plant whose swing
    foot must travel there."""

    adaptive: bool = Field(False, description="decide the remaining duration of the current step at every replan")
    min_duration: float = Field(0.3, gt=0.0, le=5.0, description="shortest step, s")
    max_duration: float = Field(1.0, gt=0.0, le=5.0, description="longest step, s (the step's end must stay "
                                                                  "inside the horizon)")
    candidates: int = Field(4, ge=1, le=20, description="other remaining durations tried when triggered")
    trigger_slack: float = Field(1e-3, ge=0.0, description="largest |CoP slack| of the nominal plan above which "
                                                           "the others are tried, m")
    next_durations: tuple[float, ...] = Field(
        (), description="durations of the step after the current one tried with every remaining time when "
                        "triggered, s, each in [min_duration, max_duration] (the DCM-offset bounds then follow "
                        "that step's duration); empty: later steps keep T")
    swing_speed: float | None = Field(
        None, gt=0.0, description="m/s; with a swing foot position in the gait state (the robot's, or the reduced "
                                  "plant's with its own swing_speed), the first landing point stays within "
                                  "swing_speed * t_rem of it along x and y, so that a shorter step cannot plan a "
                                  "landing its swing cannot reach; None: no limit")

    @field_validator("next_durations")
    @classmethod
    def _unique(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        return tuple(sorted(set(v)))

    def next_within(self, low: float, high: float) -> tuple[float, ...]:
        """``next_durations`` moved into ``[low, high]``: what they become when a caller narrows the
        step-duration bounds (a robot's shortest step, a scheduler's cap)."""
        return tuple(min(max(d, low), high) for d in self.next_durations)

    @model_validator(mode="after")
    def _ordered(self) -> TimingConfig:
        if self.max_duration < self.min_duration:
            raise ValueError(f"max_duration {self.max_duration} must be >= min_duration {self.min_duration}")
        bad = [d for d in self.next_durations if not (self.min_duration - 1e-9 <= d <= self.max_duration + 1e-9)]
        if bad:
            raise ValueError(f"next_durations {list(self.next_durations)}: {bad} outside [min_duration, max_duration] = "
                             f"[{self.min_duration}, {self.max_duration}]")
        return self


class NMPCConfig(_Frozen):
    """Complete NMPC configuration."""

    name: str = Field("custom", description="config name")
    model: ModelConfig = ModelConfig()
    horizon: HorizonConfig = HorizonConfig()
    weights: Weights
    cop: CopConfig
    limits: LimitsConfig
    strategies: StrategiesConfig = StrategiesConfig()
    sqp: SQPConfig = SQPConfig()
    timing: TimingConfig = TimingConfig()

    def with_weights(self, weights: Weights) -> NMPCConfig:
        return self.model_copy(update={"weights": weights})

    def with_sqp(self, **changes: object) -> NMPCConfig:
        return self.model_copy(update={"sqp": SQPConfig(**{**self.sqp.model_dump(), **changes})})

    def with_timing(self, **changes: object) -> NMPCConfig:
        return self.model_copy(update={"timing": TimingConfig(**{**self.timing.model_dump(), **changes})})

    def with_cop(self, **changes: object) -> NMPCConfig:
        return self.model_copy(update={"cop": CopConfig(**{**self.cop.model_dump(), **changes})})


def format_validation_error(error: ValidationError, source: str, model: type[BaseModel] | None = None) -> str:
    """One line per problem: the dotted field path, the value and pydantic's reason; for an unknown
    key, the names allowed there (found from ``model``, the model that was validated)."""
    lines = [f"invalid config {source}:"]
    for item in error.errors():
        path = ".".join(str(p) for p in item["loc"]) or "<root>"
        value = item.get("input")
        line = f"  {path} = {value!r}: {item['msg']}"
        holder = _model_at(model, item["loc"][:-1]) if model is not None and item["type"] == "extra_forbidden" else None
        if holder is not None:
            line += f"; allowed: {', '.join(holder.model_fields)}"
        lines.append(line)
    return "\n".join(lines)


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The model that the field path ``loc`` of ``model`` leads to (list indices and union tags
    skipped), or None where it leads to no model."""
    current = model
    for part in loc:
        field = current.model_fields.get(part) if isinstance(part, str) else None
        if field is None:
            continue
        current = _model_in(field.annotation)
        if current is None:
            return None
    return current


def _model_in(annotation: object) -> type[BaseModel] | None:
    """The pydantic model inside a field's annotation (``X``, ``X | None``, ``tuple[X, ...]``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def resolve_config_path(name_or_path: str | Path, folder: Path, kind: str) -> Path:
    """Resolve a shipped config name (``<folder>/<name>.yaml``) or a YAML file path.

    ``folder`` is the package-data folder of the shipped configs of this ``kind`` (e.g.
    :data:`CONFIG_DIR` for ``nmpc``); ``kind`` only names them in the error.
    """
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") and path.exists():
        return path
    shipped = folder / f"{name_or_path}.yaml"
    if shipped.exists():
        return shipped
    available = sorted(p.stem for p in folder.glob("*.yaml"))
    raise ConfigError(f"{kind} config {str(name_or_path)!r} is neither a file nor one of {available}")


def validate(model: type[BaseModel], data: object, source: str = "<dict>"):
    """Validate a mapping into ``model``; a ConfigError names every bad field and its value."""
    if not isinstance(data, dict):
        raise ConfigError(f"invalid config {source}: expected a mapping, got {type(data).__name__}")
    try:
        return model(**data)
    except ValidationError as e:
        raise ConfigError(format_validation_error(e, source, model)) from e


def parse_nmpc_config(data: dict, source: str = "<dict>") -> NMPCConfig:
    """Validate a mapping into an :class:`NMPCConfig`."""
    return validate(NMPCConfig, data, source)


def load_nmpc_config(name_or_path: str | Path) -> NMPCConfig:
    """Load a shipped config by name (``configs/nmpc/<name>.yaml``) or a YAML path into a validated config."""
    path = resolve_config_path(name_or_path, CONFIG_DIR, "nmpc")
    with open(path) as f:
        data = yaml.safe_load(f)
    return parse_nmpc_config(data, str(path))
