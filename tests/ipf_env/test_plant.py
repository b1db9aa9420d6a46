"""The reduced IPF plant against closed-form LIP solutions and momentum balances."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ipf_env.plant import IPFPlant, PlantConfig
from nmpc.config import ModelConfig

MODEL = ModelConfig()


def make_plant(mode, cop, acc, n, com, vel, sole=((-0.07, 0.13), (-0.05, 0.05))):
    """A plant at (com, vel) on a support at the origin, holding a constant command for n steps."""
    plant = IPFPlant(MODEL, PlantConfig(), mode, sole[0], sole[1])
    plant.reset(com, vel, [0.0, 0.0, 0.0])
    plant._commands = SimpleNamespace(cop=np.tile(cop, (n, 1)), acc=np.tile(acc, (n, 1)), n_steps=n)
    return plant


def test_lip_diverges_as_cosh():
    """CoP held at the support, no vertical or hip input: x - d = (x0 - d) cosh(omega t)."""
    h0 = 0.4668
    n = 1000
    plant = make_plant("ipf", [0.0, 0.0], np.zeros(5), n, [0.01, -0.005, h0], [0.0, 0.0, 0.0])
    plant.step(np.zeros(3), n)
    omega = math.sqrt(MODEL.gravity / h0)
    t = n * plant.h
    np.testing.assert_allclose(plant.state.com[:2], [0.01 * math.cosh(omega * t), -0.005 * math.cosh(omega * t)], rtol=1e-9)
    np.testing.assert_allclose(plant.state.com_vel[:2], [0.01 * omega * math.sinh(omega * t), -0.005 * omega * math.sinh(omega * t)], rtol=1e-9)
    assert plant.state.com[2] == pytest.approx(h0)


def test_orbital_energy_is_conserved():
    """Under a constant CoP the LIP orbital energy xdot^2/2 - omega^2 (x - p)^2/2 is constant."""
    h0 = 0.4668
    omega2 = MODEL.gravity / h0
    plant = make_plant("ipf", [0.02, 0.0], np.zeros(5), 500, [0.0, 0.0, h0], [0.3, 0.1, 0.0])
    e0 = 0.5 * 0.3**2 - 0.5 * omega2 * 0.02**2
    plant.step(np.zeros(3), 500)
    x, v = plant.state.com[0], plant.state.com_vel[0]
    assert 0.5 * v * v - 0.5 * omega2 * (x - 0.02) ** 2 == pytest.approx(e0, rel=1e-8, abs=1e-12)


def test_cop_is_clamped_to_the_sole():
    """A CoP asked outside the sole is realised on its edge, and the dynamics use the clamped CoP."""
    plant = make_plant("ipf", [0.5, -0.3], np.zeros(5), 1, [0.0, 0.0, 0.4668], [0.0, 0.0, 0.0])
    cop = plant.step(np.zeros(3), 1)
    np.testing.assert_allclose(cop, [0.13, -0.05])
    assert plant.state.com_vel[0] < 0 and plant.state.com_vel[1] > 0  # pushed away from the CoP


def test_push_impulse_changes_momentum():
    """In ipf_ideal with zero planned accelerations a push of F for dt adds F dt / m of velocity."""
    plant = make_plant("ipf_ideal", [0.0, 0.0], np.zeros(5), 100, [0.0, 0.0, 0.4668], [0.0, 0.0, 0.0])
    force = np.array([180.0, 100.0, 0.0])
    plant.step(force, 100)
    np.testing.assert_allclose(plant.state.com_vel, force * 0.1 / MODEL.mass, rtol=1e-12)


def test_leg_force_is_unilateral():
    """A vertical acceleration below -g is not realised: the CoM falls freely, no horizontal force."""
    acc = np.array([0.0, 0.0, -2 * MODEL.gravity, 0.0, 0.0])
    plant = make_plant("ipf", [0.05, 0.0], acc, 100, [0.0, 0.0, 0.4668], [0.1, 0.0, 0.0])
    plant.step(np.zeros(3), 100)
    assert plant.state.com_vel[2] == pytest.approx(-MODEL.gravity * 0.1)
    assert plant.state.com_vel[0] == pytest.approx(0.1)


def test_hip_torque_acts_like_a_cop_shift():
    """Hip torque I thdd_p moves the CoM as a CoP shift of I thdd_p / (m g) (eq. 1)."""
    ap = 20.0
    acc = np.array([0.0, 0.0, 0.0, 0.0, ap])
    shift = MODEL.inertia_y * ap / (MODEL.mass * MODEL.gravity)
    a = make_plant("ipf", [0.0, 0.0], acc, 50, [0.0, 0.0, 0.4668], [0.0, 0.0, 0.0])
    a.step(np.zeros(3), 50)
    b = make_plant("ipf", [shift, 0.0], np.zeros(5), 50, [0.0, 0.0, 0.4668], [0.0, 0.0, 0.0])
    b.step(np.zeros(3), 50)
    np.testing.assert_allclose(a.state.com[:2], b.state.com[:2], atol=1e-12)
    assert a.state.angles[1] == pytest.approx(0.5 * ap * 0.05**2)
