"""Options of the reduced IPF plant (``plant_options`` of a scenario or an env)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from nmpc.config import Interval

__all__ = ["PlantConfig"]


class PlantConfig(BaseModel):
    """Options of the reduced plant."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    integration_dt: float = Field(0.001, gt=0.0, le=0.01, description="integration step, s")
    sole_x: Interval | None = Field(None, description="real sole along x about the ankle, m (None: from the feet type)")
    sole_y: Interval | None = Field(None, description="real sole along y about the ankle, m")
    fall_distance: float = Field(0.35, gt=0.0, description="horizontal CoM-to-support distance that counts as a fall, m")
    fall_height: float = Field(0.25, gt=0.0, description="CoM height above the support below which the robot fell, m")
    swing_speed: float | None = Field(
        None, gt=0.0, description="m/s; a swing foot that lifts where the previous support was and travels towards "
                                  "the plan's foothold at most this fast along x and along y, from the step's start; "
                                  "the support switches to where it is when the step ends (None: to the plan's "
                                  "foothold, wherever it is, as in the paper)")
