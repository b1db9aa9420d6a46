"""The scenario file format (docs/design.md, *Scenario files*), validated into typed objects."""

from __future__ import annotations

import copy
from importlib.resources import files
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from ipf_env.core.plant_config import PlantConfig
from ipf_env.core.pushes import Push
from ipf_env.core.tracking_config import TrackingConfig
from nmpc.config import CONFIG_DIR as NMPC_CONFIG_DIR
from nmpc.config import NMPCConfig, load_nmpc_config, parse_nmpc_config, resolve_config_path, validate
from nmpc.gait import GaitConfig

PlantName = Literal["ipf", "ipf_ideal", "coman"]

#: Time between two NMPC solves, s, where a scenario or an env does not say: 20 Hz (the physical
#: plants need it; the Fig. 4 files set their 0.1 s explicitly).
DEFAULT_REPLAN_PERIOD = 0.05

#: Real sole of COMAN about the ankle (URDF box 0.2 x 0.1 m, centred 0.03 m ahead), m: the
#: finite foot of every plant (the IPF plant's CoP clamp, the plots).
COMAN_SOLE_X = (-0.07, 0.13)
COMAN_SOLE_Y = (-0.05, 0.05)

#: Folder of the shipped scenario files (``configs/scenarios`` of the checkout, package data ``ipf_env.configs`` when installed).
SCENARIO_DIR = Path(str(files("ipf_env.configs")))


class Passage(BaseModel):
    """A height-limited passage: ``h_c_ref`` changes by ``com_height_offset`` inside it."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    start_x: float = Field(description="start of the passage along x, m")
    end_x: float = Field(description="end of the passage along x, m")
    ceiling_z: float = Field(gt=0.0, description="ceiling height, m")
    com_height_offset: float = Field(-0.04, ge=-0.2, le=0.0, description="change of h_c_ref inside, m (paper: -4 cm)")

    @model_validator(mode="after")
    def _ordered(self) -> Passage:
        if self.end_x <= self.start_x:
            raise ValueError(f"end_x {self.end_x} must be above start_x {self.start_x}")
        return self


class Scenario(BaseModel):
    """A scenario: which NMPC config, which plant, the gait, pushes and passages."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field("scenario", description="name used in outputs")
    nmpc: str = Field(description="shipped NMPC config name (configs/nmpc/<name>.yaml) or a path")
    nmpc_overrides: dict[str, Any] = Field(
        default_factory=dict, description="nested changes to the NMPC config (validated with it when the scenario is parsed)")
    plant: PlantName = Field("ipf", description="ipf | ipf_ideal | coman")
    duration: float = Field(gt=0.0, le=600.0, description="simulated time, s")
    gait: GaitConfig = GaitConfig()
    pushes: tuple[Push, ...] = ()
    passages: tuple[Passage, ...] = ()
    replan_period: float = Field(DEFAULT_REPLAN_PERIOD, gt=0.0, le=1.0, description="time between NMPC solves, s")
    plant_options: PlantConfig = PlantConfig()
    start_x: float = Field(0.0, description="initial support position along x, m")
    tracking: TrackingConfig = Field(default_factory=TrackingConfig, description="COMAN tracking options (TrackingConfig)")
    scene: str | None = Field(None, description="COMAN scene: flat | point_feet | stairs | passage | an MJCF path (default: from feet and terrain)")

    @field_validator("nmpc")
    @classmethod
    def _nmpc_exists(cls, v: str) -> str:
        resolve_config_path(v, NMPC_CONFIG_DIR, "nmpc")
        return v

    @field_validator("nmpc_overrides")
    @classmethod
    def _overrides_valid(cls, v: dict[str, Any], info: ValidationInfo) -> dict[str, Any]:
        if v and "nmpc" in info.data:
            merged_nmpc_config(info.data["nmpc"], v)
        return v

    def gait_with_passages(self) -> GaitConfig:
        if not self.passages:
            return self.gait
        offsets = tuple((p.start_x, p.end_x, p.com_height_offset) for p in self.passages)
        return self.gait.model_copy(update={"com_height_offsets": offsets})

    def updated(self, **changes: Any) -> Scenario:
        """A copy with ``changes``, validated as a file is (nested options may be dicts; unlike
        ``model_copy``, which validates nothing)."""
        return parse_scenario({**self.model_dump(exclude_unset=True), **changes}, f"{self.name!r} updated")

    def tracking_options(self) -> dict[str, Any]:
        """The tracking options this scenario sets (without the defaults resolved from them)."""
        return self.tracking.model_dump(exclude_unset=True)

    def tracking_config(self) -> TrackingConfig:
        """The COMAN tracking options (validated with the scenario)."""
        return self.tracking

    def nmpc_config(self) -> NMPCConfig:
        return merged_nmpc_config(self.nmpc, self.nmpc_overrides)


def merged_nmpc_config(nmpc: str, overrides: dict[str, Any]) -> NMPCConfig:
    """The NMPC config ``nmpc`` with the nested ``overrides`` applied, validated."""
    base = load_nmpc_config(nmpc)
    if not overrides:
        return base
    return parse_nmpc_config(deep_merge(base.model_dump(), overrides), f"{nmpc} with nmpc_overrides")


def deep_merge(base: dict, changes: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def parse_scenario(data: dict, source: str = "<dict>") -> Scenario:
    return validate(Scenario, data, f"scenario {source}")


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name (``configs/scenarios/<name>.yaml``) or a YAML path."""
    path = resolve_config_path(name_or_path, SCENARIO_DIR, "scenario")
    with open(path) as f:
        data = yaml.safe_load(f)
    if isinstance(data, dict):
        data.setdefault("name", Path(path).stem)
    return parse_scenario(data, str(path))
