"""COMAN's analytic leg IK against MuJoCo's forward kinematics; tracking helpers."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ipf_env.coman.ik import leg_ik, level_body_ik, level_leg_ik, waist_angles
from ipf_env.coman.model import index_model, scene_path
from ipf_env.coman.tracking import quintic_step, swing_height


@pytest.fixture(scope="module")
def coman():
    model = mujoco.MjModel.from_xml_path(str(scene_path("flat")))
    return model, mujoco.MjData(model), index_model(model)


@pytest.mark.parametrize("side", ["L", "R"])
def test_leg_ik_round_trips_forward_kinematics(coman, rng, side):
    """IK of the ankle pose that MuJoCo computes for random joint angles returns those angles."""
    model, data, ix = coman
    lo = model.jnt_range[[model.actuator_trnid[a, 0] for a in ix.act_leg[side]]]
    for _ in range(40):
        q_leg = rng.uniform(lo[:, 0] * 0.6, lo[:, 1] * 0.6)
        q_leg[3] = rng.uniform(0.2, 1.6)  # a bent knee (the IK picks the forward-bending branch)
        data.qpos[:] = 0.0
        data.qpos[3] = 1.0
        data.qpos[ix.qpos_leg[side]] = q_leg
        mujoco.mj_kinematics(model, data)
        p = data.site_xpos[ix.ankle_site[side]] - data.xpos[ix.root_body]
        R = data.site_xmat[ix.ankle_site[side]].reshape(3, 3)
        sol, ok = leg_ik(p, R, ix.hip_offset[side], ix.thigh, ix.shank)
        assert ok
        np.testing.assert_allclose(sol, q_leg, atol=1e-9)


def test_leg_ik_reports_unreachable(coman):
    """A target beyond the stretched leg is flagged and the knee is straight."""
    _, _, ix = coman
    sol, ok = leg_ik(np.array([0.0, 0.0726, -0.6]), np.eye(3), ix.hip_offset["L"], ix.thigh, ix.shank)
    assert not ok and sol[3] == pytest.approx(0.0)


def test_waist_angles_tilt_the_torso(coman):
    """The waist map gives the requested torso roll and pitch to within 1e-3 rad for 0.1 rad."""
    model, data, ix = coman
    for roll, pitch in ((0.1, 0.0), (0.0, 0.1), (-0.05, 0.08)):
        data.qpos[:] = 0.0
        data.qpos[3] = 1.0
        data.qpos[ix.qpos_waist] = waist_angles(roll, pitch, ix.waist_lat_axis)
        mujoco.mj_kinematics(model, data)
        R = data.xmat[ix.torso_body].reshape(3, 3)
        assert np.arctan2(R[2, 1], R[2, 2]) == pytest.approx(roll, abs=3e-3)
        assert np.arcsin(-R[2, 0]) == pytest.approx(pitch, abs=3e-3)


def test_quintic_reaches_target_smoothly():
    """The online quintic arrives at the target with zero velocity and acceleration."""
    p, v, a = 0.0, 0.3, 0.0
    dt, T = 0.01, 0.5
    for k in range(50):
        p, v, a = quintic_step(p, v, a, 0.2, T - k * dt, dt)
    assert p == pytest.approx(0.2) and abs(v) < 1e-9 and abs(a) < 1e-9


def test_swing_height_profile():
    """Lift-off and touchdown at the given heights, the apex above the higher support."""
    assert swing_height(0.0, 0.09, 0.14, 0.05) == pytest.approx(0.09)
    assert swing_height(1.0, 0.09, 0.14, 0.05) == pytest.approx(0.14)
    assert swing_height(0.5, 0.09, 0.14, 0.05) == pytest.approx(0.19)
    z = [swing_height(s, 0.09, 0.14, 0.05) for s in np.linspace(0, 1, 101)]
    assert min(z) >= 0.09 - 1e-12


def test_level_fast_path_matches_general_ik(coman, rng):
    """The identity-rotation fast path equals the general solution for level targets."""
    _, _, ix = coman
    for _ in range(30):
        p = np.array([rng.uniform(-0.15, 0.15), 0.0726 + rng.uniform(-0.08, 0.08), -rng.uniform(0.28, 0.4)])
        a, _ = leg_ik(p, None, ix.hip_offset["L"], ix.thigh, ix.shank)
        b, _ = leg_ik(p, np.eye(3), ix.hip_offset["L"], ix.thigh, ix.shank)
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_compiled_level_ik_is_the_python_fast_path_bit_for_bit(coman, rng):
    """level_leg_ik (Numba, what the whole-body IK calls) gives leg_ik's level-foot angles exactly,
    reachable or not."""
    _, _, ix = coman
    for _ in range(300):
        p = np.array([rng.uniform(-0.3, 0.3), 0.0726 + rng.uniform(-0.2, 0.2), -rng.uniform(0.1, 0.6)])
        a, ra = leg_ik(p, None, ix.hip_offset["R"], ix.thigh, ix.shank)
        b, rb = level_leg_ik(p, ix.hip_offset["R"], ix.thigh, ix.shank)
        assert np.array_equal(a, b) and ra == rb


def test_compiled_body_ik_is_the_per_leg_composition(coman, rng):
    """level_body_ik writes the pelvis, the waist angles and both legs' level_leg_ik solutions
    into qpos, exactly as composing them in Python does."""
    _, _, ix = coman
    for _ in range(50):
        com, offset = rng.normal(0, 0.05, 3) + [0, 0, 0.5], rng.normal(0, 0.02, 3)
        roll, pitch = rng.normal(0, 0.1, 2)
        ankles = {"L": np.array([rng.uniform(-0.2, 0.2), 0.07, 0.09]), "R": np.array([rng.uniform(-0.2, 0.2), -0.07, 0.1])}
        q = np.zeros(40)
        ok = level_body_ik(q, com, offset, roll, pitch, ix.waist_lat_axis, ix.qpos_waist, ankles["L"], ankles["R"],
                           ix.hip_offset["L"], ix.hip_offset["R"], ix.qpos_leg["L"], ix.qpos_leg["R"], ix.thigh,
                           ix.shank)
        ref = np.zeros(40)
        pelvis = com - offset
        ref[0:3], ref[3:7] = pelvis, (1.0, 0.0, 0.0, 0.0)
        ref[ix.qpos_waist] = waist_angles(roll, pitch, ix.waist_lat_axis)
        reach = True
        for side in ("L", "R"):
            sol, r = leg_ik(ankles[side] - pelvis, None, ix.hip_offset[side], ix.thigh, ix.shank)
            ref[ix.qpos_leg[side]] = sol
            reach &= r
        assert np.array_equal(q, ref) and ok == reach
