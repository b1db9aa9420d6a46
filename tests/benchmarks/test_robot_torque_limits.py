"""The torque-limit harness scales the limits the physics applies and the QP's, the physics feels
them, and its sweep sends the pushes and seeds of ``tuning.sweep``."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.robot_torque_limits import make_env


def test_scale_reaches_the_physics_and_the_qp():
    env = make_env("finite_feet", 1.0)
    base = env.unwrapped.sim.model.actuator_forcerange.copy()
    env2 = make_env("finite_feet", 2.0)
    sim = env2.unwrapped.sim
    np.testing.assert_array_equal(sim.model.actuator_forcerange, 2.0 * base)
    np.testing.assert_array_equal(sim.tracking_controller.qp.tau_lim, 2.0 * base)
    with pytest.raises(ValueError, match="--scale"):
        make_env("finite_feet", 0.0)


def test_weaker_actuators_cannot_stand_through_what_the_model_recovers():
    """A 100 N forward push at 2 s is recovered with the model's limits; with a tenth of them (5 N m at
    hips, knees and ankles: less than the stance leg needs to hold the robot's 31 kg) the robot falls
    (before the push: it cannot stand)."""
    outcomes = {}
    for scale in (1.0, 0.1):
        env = make_env("finite_feet", scale)
        env.reset(seed=0, options={"pushes": [{"time": 2.0, "duration": 0.1, "force": [100.0, 0.0, 0.0]}]})
        while True:
            _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
            if term or trunc:
                outcomes[scale] = info["fallen"]
                break
    assert outcomes == {1.0: False, 0.1: True}


def test_sweep_sends_the_pushes_and_seeds_of_tuning_sweep(monkeypatch):
    import benchmarks.robot_torque_limits as rtl
    import tuning.sweep as ts

    seen = {"harness": [], "tuning": []}

    def recorder(key):
        return lambda env, controller, push, seed: (seen[key].append((push, seed)), (True, 6.0))[1]

    monkeypatch.setattr(rtl, "run_episode", recorder("harness"))
    monkeypatch.setattr(ts, "run_episode", recorder("tuning"))
    rtl.sweep("finite_feet", 1.0, forces="0:20:10")
    spec = ts.SweepSpec(env_id=rtl.ENV, forces=ts.parse_forces("0:20:10"), directions=8, phases=2, seed=1)
    for d in range(spec.directions):
        for p in range(spec.phases):
            for f in range(len(spec.forces)):
                ts.run_cell(spec, "hand-tuned", f, d, p)
    assert len(seen["harness"]) == 8 * 2 * 3
    assert seen["harness"] == seen["tuning"]


def test_lighter_legs_keep_the_standing_robots_mass_com_and_composite_inertia():
    """``--leg-mass 0.25``: MuJoCo's joint-space inertia of the home posture keeps its floating-base
    block (total mass, CoM, composite inertia of the standing robot), while every leg joint's own
    inertia (of the bodies below it, all leg bodies; the rotor's armature aside) is a quarter of the
    robot's."""
    import mujoco

    from benchmarks.robot_torque_limits import leg_bodies

    def home_inertia(env):
        sim = env.unwrapped.sim
        d = mujoco.MjData(sim.model)
        d.qpos[:] = sim.home_qpos
        mujoco.mj_forward(sim.model, d)
        M = np.zeros((sim.model.nv, sim.model.nv))
        mujoco.mj_fullM(sim.model, d, M)
        return sim.model, d, M

    m0, d0, M0 = home_inertia(make_env("finite_feet", 1.0))
    m1, d1, M1 = home_inertia(make_env("finite_feet", 1.0, leg_mass=0.25))
    assert len(leg_bodies(m1)) == 12
    np.testing.assert_allclose(m1.body_mass.sum(), m0.body_mass.sum(), rtol=1e-12)
    np.testing.assert_allclose(m1.body_mass[leg_bodies(m1)].sum(), 0.25 * m0.body_mass[leg_bodies(m0)].sum(), rtol=1e-12)
    np.testing.assert_allclose(d1.subtree_com[1], d0.subtree_com[1], atol=1e-12)
    np.testing.assert_allclose(M1[:6, :6], M0[:6, :6], atol=1e-12)
    for side in ("L", "R"):
        for joint in ("HipSag", "KneeSag", "AnkSag"):
            k = m0.joint(side + joint).dofadr[0]
            a = m0.dof_armature[k]  # the rotor's, not the links'
            np.testing.assert_allclose(M1[k, k] - a, 0.25 * (M0[k, k] - a), rtol=1e-9)
    with pytest.raises(ValueError, match="--leg-mass"):
        make_env("finite_feet", 1.0, leg_mass=0.0)
