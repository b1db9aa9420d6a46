"""External pushes: a force held for a duration (applied to the CoM or the pelvis)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator


class Push(BaseModel):
    """A constant force ``force`` (N, world frame) on ``[time, time + duration)``."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    time: float = Field(ge=0.0, description="onset, s")
    duration: float = Field(gt=0.0, le=10.0, description="duration, s")
    force: tuple[float, float, float] = Field(description="force [F_x, F_y, F_z], N")

    @field_validator("force")
    @classmethod
    def _finite(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(math.isfinite(f) and abs(f) <= 1e4 for f in v):
            raise ValueError(f"force components must be finite and at most 1e4 N, got {v}")
        return v

    @property
    def end(self) -> float:
        return self.time + self.duration


def force_at(pushes: Sequence[Push], t: float) -> np.ndarray:
    """Sum of the forces of the pushes active at ``t``."""
    f = np.zeros(3)
    for p in pushes:
        if p.time <= t < p.end:
            f += p.force
    return f
