"""Randomised conditions of a robot episode (``randomize=...`` of the COMAN envs): what they range
over (:class:`RandomizeConfig`, validated) and one episode's draw (:class:`Conditions`).

A draw is made from the env's generator at reset, so it is a function of the reset seed; it goes
to ``info["conditions"]``, never to the observation. The simulation applies it to the *simulated*
robot only: the controller's models (the NMPC's and the whole-body QP's) stay nominal, as on a
real robot whose payload, friction and actuators are not known exactly. This module imports no
simulator; :mod:`ipf_env.coman.perturbation` applies a draw to a MuJoCo model and
:mod:`ipf_env.coman.sensing` gives the controller its noisy, delayed measurement.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

__all__ = ["Conditions", "RandomizeConfig", "draw_conditions"]

Span = tuple[float, float]


class RandomizeConfig(BaseModel):
    """Ranges of the randomised conditions; each value is drawn uniformly in its range per episode
    (sensor noise levels are standard deviations, fixed). The defaults are ``ComanVersatile-v0``'s
    distribution (docs/envs.md, *ComanVersatile-v0*)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    payload: Span = Field((-0.10, 0.20), description="payload on the torso, fraction of the robot's mass "
                                                      "(negative: mass taken off the torso)")
    payload_offset: float = Field(0.05, ge=0.0, le=0.2, description="payload CoM offset from the torso's, "
                                                                     "uniform in [-this, this] per horizontal axis, m")
    link_mass: Span = Field((0.9, 1.1), description="factor on each link's mass and inertia (drawn per link)")
    friction: Span = Field((0.4, 1.0), description="sliding friction of the feet on the floor")
    torque_limit: Span = Field((0.85, 1.0), description="factor on the actuators' torque limits")
    damping: Span = Field((0.75, 1.5), description="factor on the joints' damping")
    floor_tilt: float = Field(0.01, ge=0.0, le=0.1, description="floor tilt the controller is not told of, "
                                                                 "uniform in [0, this] rad, any azimuth")
    imu_angle_noise: float = Field(0.005, ge=0.0, le=0.1, description="IMU orientation noise, std per axis, rad")
    imu_rate_noise: float = Field(0.02, ge=0.0, le=1.0, description="IMU angular-rate noise, std per axis, rad/s")
    encoder_noise: float = Field(4e-4, ge=0.0, le=0.01, description="joint encoder noise, std, rad (12-bit: 2 pi / 4096 / sqrt 12)")
    joint_velocity_noise: float = Field(0.02, ge=0.0, le=1.0, description="joint velocity noise, std, rad/s")
    latency: Span = Field((0.0, 0.002), description="measurement latency, s (a 1 kHz torque loop: 1-2 ms)")
    push_count: tuple[int, int] = Field((1, 2), description="pushes per episode (inclusive range)")
    push_spacing: float = Field(1.5, ge=0.0, le=10.0, description="least time between two push onsets, s")

    @field_validator("payload", "link_mass", "friction", "torque_limit", "damping", "latency")
    @classmethod
    def _span(cls, v: Span, info) -> Span:
        low, high = v
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(f"expected a finite (low, high) with low <= high, got {v}")
        least = {"payload": -0.5, "latency": 0.0}.get(info.field_name, 1e-3)
        if low < least:
            raise ValueError(f"expected low >= {least}, got {v}")
        return v

    @field_validator("push_count")
    @classmethod
    def _count(cls, v: tuple[int, int]) -> tuple[int, int]:
        if not 0 <= v[0] <= v[1] <= 5:
            raise ValueError(f"expected 0 <= low <= high <= 5, got {v}")
        return v


class Conditions(BaseModel):
    """One episode's draw (reported as ``info["conditions"]``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    payload: float = Field(0.0, description="payload, fraction of the robot's mass")
    payload_offset: tuple[float, float] = Field((0.0, 0.0), description="payload CoM offset in the torso frame, m")
    link_mass: tuple[float, ...] = Field((), description="factor per body (empty: none)")
    friction: float | None = Field(None, description="feet-floor friction (None: the model's)")
    torque_limit: float = Field(1.0, description="factor on the torque limits")
    damping: float = Field(1.0, description="factor on the joint damping")
    floor_tilt: tuple[float, float] = Field((0.0, 0.0), description="floor tilt about x and y, rad")
    imu_angle_noise: float = 0.0
    imu_rate_noise: float = 0.0
    encoder_noise: float = 0.0
    joint_velocity_noise: float = 0.0
    latency: float = Field(0.0, description="measurement latency, s")
    noise_seed: int = Field(0, description="seed of the episode's sensor noise")


def draw_conditions(config: RandomizeConfig, rng: np.random.Generator, n_bodies: int) -> Conditions:
    """One episode's conditions from ``rng`` (the env's generator, seeded at reset)."""
    c = config
    tilt = rng.uniform(0.0, c.floor_tilt)
    azimuth = rng.uniform(-math.pi, math.pi)
    return Conditions(
        payload=float(rng.uniform(*c.payload)),
        payload_offset=tuple(float(v) for v in rng.uniform(-c.payload_offset, c.payload_offset, 2)),
        link_mass=tuple(float(v) for v in rng.uniform(*c.link_mass, n_bodies)),
        friction=float(rng.uniform(*c.friction)),
        torque_limit=float(rng.uniform(*c.torque_limit)),
        damping=float(rng.uniform(*c.damping)),
        floor_tilt=(float(tilt * math.cos(azimuth)), float(tilt * math.sin(azimuth))),
        imu_angle_noise=c.imu_angle_noise, imu_rate_noise=c.imu_rate_noise, encoder_noise=c.encoder_noise,
        joint_velocity_noise=c.joint_velocity_noise,
        latency=float(rng.uniform(*c.latency)),
        noise_seed=int(rng.integers(2**31)),
    )
