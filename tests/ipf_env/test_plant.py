"""The reduced IPF plant against closed-form LIP solutions and momentum balances."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ipf_env.core.plant_config import PlantConfig
from ipf_env.ipf.plant import IPFPlant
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


def pendulum(x0: float, v0: float, fixed_point: float, omega: float, t: float) -> tuple[float, float]:
    """xdd = omega^2 (x - fixed_point): the closed form over t seconds."""
    ch, sh = math.cosh(omega * t), math.sinh(omega * t)
    return fixed_point + (x0 - fixed_point) * ch + v0 * sh / omega, (x0 - fixed_point) * omega * sh + v0 * ch


def test_clamped_cop_path_is_the_pendulum_about_the_sole_edge():
    """Over one 0.2 s interval with a CoP asked far outside the sole, the CoM follows the LIP about
    the sole's edge (x 0.13 m, y -0.05 m), not about the asked CoP."""
    h0, n = 0.4668, 200
    x0, v0 = np.array([0.02, 0.01]), np.array([0.1, -0.05])
    asked = np.array([0.5, -0.3])
    plant = make_plant("ipf", asked, np.zeros(5), n, [*x0, h0], [*v0, 0.0])
    cop = plant.step(np.zeros(3), n)
    np.testing.assert_allclose(cop, [0.13, -0.05])
    omega, t = math.sqrt(MODEL.gravity / h0), n * plant.h
    for axis, edge in ((0, 0.13), (1, -0.05)):
        x, v = pendulum(x0[axis], v0[axis], edge, omega, t)
        assert plant.state.com[axis] == pytest.approx(x, rel=1e-9)
        assert plant.state.com_vel[axis] == pytest.approx(v, rel=1e-9)
        unclamped, _ = pendulum(x0[axis], v0[axis], asked[axis], omega, t)
        assert abs(unclamped - x) > 0.05  # the check can tell the two apart


@pytest.mark.parametrize("mode", ["ipf", "ipf_ideal"])
def test_push_path_is_the_closed_form(mode):
    """A constant push on both plants over one 0.1 s interval, CoP held at the ankle.

    ipf: xdd = omega^2 (x - p) + F / m, a pendulum about p - F / (m omega^2);
    ipf_ideal: the planned acceleration (0 here) plus F / m, a parabola.
    """
    h0, n = 0.4668, 100
    x0, v0 = np.array([0.01, -0.02]), np.array([0.05, 0.1])
    force = np.array([180.0, -100.0, 0.0])
    plant = make_plant(mode, [0.0, 0.0], np.zeros(5), n, [*x0, h0], [*v0, 0.0])
    plant.step(force, n)
    omega, t, m = math.sqrt(MODEL.gravity / h0), n * plant.h, MODEL.mass
    for axis in (0, 1):
        if mode == "ipf":
            x, v = pendulum(x0[axis], v0[axis], -force[axis] / (m * omega**2), omega, t)
        else:
            x, v = x0[axis] + v0[axis] * t + 0.5 * force[axis] / m * t * t, v0[axis] + force[axis] / m * t
        assert plant.state.com[axis] == pytest.approx(x, rel=1e-9)
        assert plant.state.com_vel[axis] == pytest.approx(v, rel=1e-9)
    assert plant.state.com[2] == pytest.approx(h0)


def placed(mode: str, offset, height: float = 0.4668, vel=(0.0, 0.0, 0.0)) -> IPFPlant:
    """A plant whose CoM is ``offset`` (x, y) from a support at (1, 2, 0.3)."""
    plant = IPFPlant(MODEL, PlantConfig(), mode, (-0.07, 0.13), (-0.05, 0.05))
    plant.reset([1.0 + offset[0], 2.0 + offset[1], 0.3 + height], vel, [1.0, 2.0, 0.3])
    return plant


@pytest.mark.parametrize("mode", ["ipf", "ipf_ideal"])
def test_fall_rule(mode):
    """Documented rule (PlantConfig): fallen when the CoM is more than 0.35 m from the support
    horizontally (Euclidean), less than 0.25 m above it, or not finite."""
    assert not placed(mode, (0.34, 0.0)).fallen()
    assert placed(mode, (0.36, 0.0)).fallen()
    assert not placed(mode, (0.0, -0.34)).fallen()
    assert placed(mode, (0.0, -0.36)).fallen()
    assert placed(mode, (0.25, 0.25)).fallen()  # 0.354 m: the distance, not each axis
    assert not placed(mode, (0.24, -0.24)).fallen()  # 0.339 m
    assert not placed(mode, (0.0, 0.0), height=0.26).fallen()
    assert placed(mode, (0.0, 0.0), height=0.24).fallen()
    assert placed(mode, (float("nan"), 0.0)).fallen()
    assert placed(mode, (0.0, 0.0), vel=(0.0, float("inf"), 0.0)).fallen()
