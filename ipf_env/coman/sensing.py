"""What the controller knows of the robot under randomised conditions: a nominal model and a
noisy, delayed measurement of the simulated state.

:class:`Sensing` owns a copy of the nominal MuJoCo model (made before any perturbation) and an
``MjData`` of it, the *mirror*. :meth:`Sensing.measure` writes the measured state into the mirror
and computes its kinematics and dynamics there (``mj_step1``: positions, mass matrix, bias and
passive forces, velocities), so the whole-body QP and the NMPC's state estimate use the nominal
masses, inertias and damping whatever the simulated robot carries. The measurement is the
simulated state ``latency`` ago (a ring of the last physics steps, interpolated linearly between
two of them) with:

* joint encoders: Gaussian noise on each joint angle (``encoder_noise``) and joint velocity
  (``joint_velocity_noise``);
* the IMU: the base orientation rotated by a Gaussian rotation vector (``imu_angle_noise`` per axis)
  and Gaussian noise on the base's angular rate (``imu_rate_noise``);
* the base's position and linear velocity as the simulation has them: the estimate a leg-odometry
  filter gives, which here carries no error of its own.

Contacts (the feet's switches) are read from the simulation as they are.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from ipf_env.core.randomization import Conditions

__all__ = ["Sensing"]


class Sensing:
    """The controller's nominal model and its mirror of the measured state (see the module docstring)."""

    def __init__(self, model: mujoco.MjModel, h: float) -> None:
        self.model = copy.deepcopy(model)
        self.data = mujoco.MjData(self.model)
        self.h = h
        self._ring: list[tuple[np.ndarray, np.ndarray]] = []  # the last states, newest at _head
        self._head = 0
        self._delay, self._fraction = 0, 0.0
        self._c = Conditions()
        self._rng = np.random.default_rng(0)
        self._rotation = np.zeros(4)
        self._quat = np.zeros(4)

    def reset(self, conditions: Conditions, data: mujoco.MjData) -> None:
        """A new episode: its noise levels, latency and noise generator; the ring starts full of the
        initial state."""
        self._c = conditions
        self._rng = np.random.default_rng(conditions.noise_seed)
        ticks, fraction = divmod(conditions.latency / self.h, 1.0)
        self._delay, self._fraction = int(ticks), float(fraction)
        n = self._delay + 2 if conditions.latency > 0.0 else 0
        self._ring = [(data.qpos.copy(), data.qvel.copy()) for _ in range(n)]
        self._head = 0

    def refill(self, data: mujoco.MjData) -> None:
        """The ring full of ``data``'s state: a state set without physics steps (the start-up's
        initial velocity) is what the robot has had all along, not a step change ``latency`` late."""
        for q, v in self._ring:
            q[:] = data.qpos
            v[:] = data.qvel

    @property
    def delayed(self) -> bool:
        """Whether the measurement lags (then :meth:`record` must see every physics step)."""
        return bool(self._ring)

    def record(self, data: mujoco.MjData) -> None:
        """The state after a physics step (called once per step)."""
        if self._ring:
            self._head = (self._head + 1) % len(self._ring)
            q, v = self._ring[self._head]
            q[:] = data.qpos
            v[:] = data.qvel

    def measure(self, data: mujoco.MjData) -> mujoco.MjData:
        """The mirror holding the measured state of ``data`` (the simulation), its kinematics and
        dynamics computed on the nominal model."""
        c, rng, d = self._c, self._rng, self.data
        if self._ring:
            # latency ago: between the states delay and delay + 1 physics steps ago, linearly (the
            # base quaternion renormalised)
            n = len(self._ring)
            q0, v0 = self._ring[(self._head - self._delay) % n]
            q1, v1 = self._ring[(self._head - self._delay - 1) % n]
            a = self._fraction
            np.multiply(q0, 1.0 - a, out=d.qpos)
            d.qpos += a * q1
            np.multiply(v0, 1.0 - a, out=d.qvel)
            d.qvel += a * v1
            d.qpos[3:7] /= np.linalg.norm(d.qpos[3:7])
        else:
            d.qpos[:] = data.qpos
            d.qvel[:] = data.qvel
        if c.encoder_noise:
            d.qpos[7:] += rng.normal(0.0, c.encoder_noise, d.qpos.shape[0] - 7)
        if c.joint_velocity_noise:
            d.qvel[6:] += rng.normal(0.0, c.joint_velocity_noise, d.qvel.shape[0] - 6)
        if c.imu_angle_noise:
            # the base's orientation times a small rotation (a Gaussian rotation vector, body frame)
            rotation = self._rotation_of(rng.normal(0.0, c.imu_angle_noise, 3))
            np.copyto(self._quat, d.qpos[3:7])
            mujoco.mju_mulQuat(d.qpos[3:7], self._quat, rotation)
        if c.imu_rate_noise:
            d.qvel[3:6] += rng.normal(0.0, c.imu_rate_noise, 3)
        mujoco.mj_step1(self.model, d)
        return d

    def _rotation_of(self, rotvec: np.ndarray) -> np.ndarray:
        """The unit quaternion of a rotation vector, in ``self._rotation``."""
        self._rotation[:] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mju_quatIntegrate(self._rotation, rotvec, 1.0)
        return self._rotation
