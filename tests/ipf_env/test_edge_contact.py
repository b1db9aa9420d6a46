"""A box foot on an edge (``tracking.wbc.edge_contact``): the corners that touch, the roll
about them, and the whole-body QP's solution checked with MuJoCo's own Jacobians."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import ipf_env.coman.wbc as wbc_module
from ipf_env.coman.edge_contact import edge_corners, roll_flat


def tilted_sole(theta: float, half=(0.1, 0.05)):
    """A sole pitched by ``theta`` about y (its +x end down for theta > 0), resting on its lowest edge:
    its rotation, corners (world) and centre."""
    R = np.array([[math.cos(theta), 0.0, math.sin(theta)], [0.0, 1.0, 0.0], [-math.sin(theta), 0.0, math.cos(theta)]])
    local = np.array([[sx * half[0], sy * half[1], 0.0] for sx in (1, -1) for sy in (1, -1)])
    points = local @ R.T
    points[:, 2] -= points[:, 2].min()  # the lowest corners on the ground
    centre = -local[3] @ R.T + points[3]  # the sole centre, from a lowest corner
    return R, points, centre


def test_edge_corners_are_the_lowest_of_a_tilted_sole_and_none_when_flat():
    R, points, _ = tilted_sole(0.1)
    normal = R[:, 2]
    mask = edge_corners(points, normal, 0.03, 0.003)
    # pitched by +0.1 about y the sole's -x end is 0.2 sin 0.1 = 20 mm above its +x end, which touches
    assert mask.tolist() == [True, True, False, False]
    assert edge_corners(points, normal, 0.2, 0.003) is None  # sin 0.1 < 0.2: counted flat
    flat = np.array([[sx * 0.1, sy * 0.05, 0.0] for sx in (1, -1) for sy in (1, -1)])
    assert edge_corners(flat, np.array([0.0, 0.0, 1.0]), 0.03, 0.003) is None


@pytest.mark.parametrize("unload", [False, True])
def test_roll_flat_turns_the_sole_down_about_its_edge(unload):
    theta, kp, kd = 0.1, 400.0, 40.0
    R, points, centre = tilted_sole(theta)
    normal = R[:, 2]
    mask = edge_corners(points, normal, 0.03, 0.003)
    n_x, rows = 12, 6
    lower, upper = np.full(n_x + rows, -1e30), np.full(n_x + rows, 1e30)
    lower[n_x:] = upper[n_x:] = 0.5  # -Jdot qd, the rows' targets before
    omega = np.array([0.0, 0.2, 0.0])
    roll_flat(lower, upper, 0, n_x, mask, points, centre, normal, omega, kp, kd, unload)
    # partial: the normal forces of the two corners in the air bounded to 0, the others untouched
    assert upper[[8, 11]].tolist() == ([0.0, 0.0] if unload else [1e30, 1e30])
    assert upper[[2, 5]].tolist() == [1e30, 1e30] and np.all(upper[:n_x][[0, 1, 3, 4, 6, 7, 9, 10]] == 1e30)
    # closed form: the rotation from the sole normal to the vertical is -theta about y
    dw = np.array([0.0, -kp * math.sin(theta) - kd * 0.2, 0.0])
    np.testing.assert_allclose(upper[n_x + 3:] - 0.5, dw, atol=1e-12)
    pivot = points[mask].mean(axis=0)
    np.testing.assert_allclose(upper[n_x:n_x + 3] - 0.5, np.cross(dw, centre - pivot), atol=1e-12)
    np.testing.assert_array_equal(lower[n_x:], upper[n_x:])
    # the centre, behind and above the touching edge, drops as the raised end comes down
    assert upper[n_x + 2] - 0.5 < 0.0


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["roll", "partial"])
def test_the_qp_rolls_an_edge_foot_flat(mode):
    """The traced 270 N forward push: every solve that found a foot on an edge returned joint
    accelerations under which the foot (MuJoCo's Jacobian and its derivative at the sole centre)
    turns and moves as the roll asks; with ``partial``, zero normal force at its corners in the air."""
    import gymnasium as gym

    import ipf_env  # noqa: F401

    original = wbc_module.WholeBodyQP.torques
    checked = []

    def torques(self, d, *args, **kwargs):
        self.last_edges = []
        tau = original(self, d, *args, **kwargs)
        if tau is None:
            return tau
        for side, force_start, touching, target, centre in self.last_edges:
            body = self.foot_body[side]
            Jp, Jr, dJp, dJr = (np.zeros((3, self.nv)) for _ in range(4))
            mujoco.mj_jac(self.m, d, Jp, Jr, centre, body)
            mujoco.mj_jacDot(self.m, d, dJp, dJr, centre, body)
            qdd, qd = self.last_qdd, d.qvel
            np.testing.assert_allclose(Jp @ qdd + dJp @ qd, target[:3], atol=1e-6)
            np.testing.assert_allclose(Jr @ qdd + dJr @ qd, target[3:], atol=1e-6)
            fz = self._x[force_start + 2:force_start + 12:3]
            if mode == "partial":
                assert np.all(np.abs(fz[~touching]) < 1e-6)  # DAQP's tolerance
            checked.append(fz[touching].sum())
        return tau

    env = gym.make("ipf_env/ComanPush-v1", nmpc="finite_feet_timing",
                   tracking={"freeze_fraction": 0.9, "wbc": {"edge_contact": mode}})
    env.reset(seed=1, options={"pushes": [{"time": 2.0, "duration": 0.1, "force": [270.0, 0.0, 0.0]}]})
    sim = env.unwrapped.sim
    wbc_module.WholeBodyQP.torques = torques
    try:
        action = np.zeros(env.action_space.shape, np.float32)
        while sim.time < 3.5 and not sim.fell:
            env.step(action)
    finally:
        wbc_module.WholeBodyQP.torques = original
    assert len(checked) >= 5 and max(checked) > 50.0  # some edge carried the robot
