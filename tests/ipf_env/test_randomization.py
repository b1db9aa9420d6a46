"""Randomised conditions: the draw, its application to the simulated robot, the controller's
nominal model and measurement, and ComanVersatile-v0."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from pydantic import ValidationError

import ipf_env  # noqa: F401
from ipf_env.coman.model import index_model, scene_path
from ipf_env.coman.perturbation import Perturbation
from ipf_env.coman.sensing import Sensing
from ipf_env.core.randomization import Conditions, RandomizeConfig, draw_conditions


def _model():
    m = mujoco.MjModel.from_xml_path(str(scene_path("flat")))
    return m, mujoco.MjData(m), index_model(m)


def test_config_errors_name_the_field():
    with pytest.raises(ValidationError, match="friction"):
        RandomizeConfig(friction=(0.8, 0.4))
    with pytest.raises(ValidationError, match="latency"):
        RandomizeConfig(latency=(-0.001, 0.0))
    with pytest.raises(ValidationError, match="extra"):
        RandomizeConfig(payloda=(0.0, 0.1))


def test_draw_is_a_function_of_the_seed():
    c = RandomizeConfig()
    a = draw_conditions(c, np.random.default_rng(3), 30)
    b = draw_conditions(c, np.random.default_rng(3), 30)
    other = draw_conditions(c, np.random.default_rng(4), 30)
    assert a == b and a != other
    assert c.payload[0] <= a.payload <= c.payload[1] and c.friction[0] <= a.friction <= c.friction[1]
    assert np.hypot(*a.floor_tilt) <= c.floor_tilt + 1e-12 and len(a.link_mass) == 30


def test_payload_moves_the_whole_body_com_as_a_point_mass_does():
    m, d, ix = _model()
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    total, com = float(m.body_subtreemass[ix.root_body]), d.subtree_com[ix.root_body].copy()
    torso_com = d.xipos[ix.torso_body].copy()
    R = d.xmat[ix.torso_body].reshape(3, 3).copy()  # the torso body frame
    c = Conditions(payload=0.15, payload_offset=(0.04, -0.03))
    Perturbation(m, ix).apply(c, d)  # (mj_setConst uses d as scratch: reset it)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    # independent: the nominal CoM and a point mass at the torso's CoM plus the offset (torso frame)
    added = 0.15 * total
    where = torso_com + R @ np.array([0.04, -0.03, 0.0])
    expected = (total * com + added * where) / (total + added)
    assert m.body_subtreemass[ix.root_body] == pytest.approx(1.15 * total)
    np.testing.assert_allclose(d.subtree_com[ix.root_body], expected, atol=1e-9)


def test_conditions_are_undone_at_the_next_apply():
    m, d, ix = _model()
    nominal = {f: getattr(m, f).copy() for f in Perturbation.FIELDS}
    p = Perturbation(m, ix)
    p.apply(draw_conditions(RandomizeConfig(floor_tilt=0.02), np.random.default_rng(0), p.n_bodies), d)
    assert not np.array_equal(m.body_mass, nominal["body_mass"])
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert m.geom_friction[floor, 0] == m.geom_friction[ix.foot_geoms["L"][0], 0] != 1.0
    p.apply(Conditions(), d)
    for f, v in nominal.items():
        np.testing.assert_array_equal(getattr(m, f), v, err_msg=f)


def test_measurement_lags_by_the_latency_and_uses_the_nominal_model():
    m, d, ix = _model()
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    h = m.opt.timestep
    sensing = Sensing(m, h)  # nominal copy, before the payload
    Perturbation(m, ix).apply(Conditions(payload=0.2), d)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    sensing.reset(Conditions(latency=2 * h), d)
    states = []
    for _ in range(6):
        mujoco.mj_step(m, d)
        sensing.record(d)
        states.append(d.qpos.copy())
    mirror = sensing.measure(d)
    np.testing.assert_allclose(mirror.qpos, states[-3], atol=1e-12)  # two physics steps ago
    assert sensing.model.body_subtreemass[ix.root_body] == pytest.approx(m.body_subtreemass[ix.root_body] / 1.2)
    # half a step: halfway between two recorded states
    sensing.reset(Conditions(latency=0.5 * h), d)
    mujoco.mj_step(m, d)
    sensing.record(d)
    before = d.qpos.copy()
    mujoco.mj_step(m, d)
    sensing.record(d)
    q = sensing.measure(d).qpos
    np.testing.assert_allclose(q[7:], 0.5 * (before[7:] + d.qpos[7:]), atol=1e-12)


def test_first_delayed_measurement_is_the_start_up_state():
    # the start-up sets the robot's initial velocity without a physics step: a latency must not
    # report the robot at rest to the first plan (that made half the robust constant's falls)
    env = gym.make("ipf_env/ComanPush-v1", pushes=(), randomize={})
    env.reset(seed=0, options={"conditions": {"latency": 0.0015}})
    sim = env.unwrapped.sim
    assert np.linalg.norm(sim.data.qvel[:2]) > 0.1  # the start-up's CoM velocity
    sensed = sim.sensed()
    np.testing.assert_allclose(sensed.qvel, sim.data.qvel, atol=1e-12)
    np.testing.assert_allclose(sensed.qpos, sim.data.qpos, atol=1e-12)
    env.close()


@pytest.mark.parametrize("conditions", [{"payload": 0.2, "payload_offset": (0.05, 0.05), "friction": 0.4},
                                        {"payload": -0.1, "payload_offset": (-0.05, -0.05), "friction": 0.4}])
def test_robot_steps_in_place_with_an_unknown_payload(conditions):
    env = gym.make("ipf_env/ComanPush-v1", pushes=(), randomize={}, episode_duration=3.0)
    env.reset(seed=0, options={"conditions": conditions})
    sim = env.unwrapped.sim
    assert sim.control_model.body_subtreemass[sim.ix.root_body] != pytest.approx(
        sim.model.body_subtreemass[sim.ix.root_body])
    while True:
        _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape))
        if term or trunc:
            break
    assert not info["fallen"] and sim.step_index >= 3
    env.close()


@pytest.mark.parametrize("compensation, falls", [(1.0, True), (0.0, False)])
def test_cancelling_the_models_damping_topples_a_less_damped_robot(compensation, falls):
    # 0.75x the model's joint damping, all else nominal, unpushed: a QP that cancels the model's
    # damping drives the robot with 0.25x of it negative and it falls within 2 s (traced on
    # ComanVersatile-v0's low-impulse falls); one that leaves the damping alone steps in place
    env = gym.make("ipf_env/ComanPush-v1", pushes=(), randomize={}, episode_duration=3.0,
                   tracking={"wbc": {"damping_compensation": compensation}})
    env.reset(seed=0, options={"conditions": {"damping": 0.75}})
    while True:
        _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape))
        if term or trunc:
            break
    assert info["fallen"] is falls
    env.close()


def test_versatile_env_leaves_the_damping_uncancelled():
    env = gym.make("ipf_env/ComanVersatile-v0", tracking={"wbc": {"kp_com": 100.0}})
    assert env.unwrapped.config.tracking.wbc.damping_compensation == 0.0
    assert gym.make("ipf_env/ComanPush-v1").unwrapped.config.tracking.wbc.damping_compensation == 1.0


def test_versatile_env_reports_its_draw_in_info_only():
    env = gym.make("ipf_env/ComanVersatile-v0")
    obs, info = env.reset(seed=11)
    again = env.reset(seed=11)[1]
    other = env.reset(seed=12)[1]
    assert info["conditions"] == again["conditions"] != other["conditions"]
    assert info["pushes"] == again["pushes"] and 1 <= len(info["pushes"]) <= 2
    v1 = gym.make("ipf_env/ComanPush-v1")
    assert env.observation_space == v1.observation_space and env.action_space == v1.action_space
    onsets = [p["time"] for p in info["pushes"]]
    assert all(b - a >= 1.5 - 1e-9 for a, b in zip(onsets, onsets[1:]))
    env.close()
    v1.close()


def test_versatile_env_passes_check_env():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("ipf_env/ComanVersatile-v0", episode_duration=0.3)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_randomize_is_refused_on_the_reduced_plant():
    with pytest.raises(Exception, match="randomize"):
        gym.make("ipf_env/IPFPush-v0", randomize={})


def test_versatile_episode_is_a_function_of_its_seed():
    """The same reset seed gives the same draw, noise and trajectory; another seed another one."""
    env = gym.make("ipf_env/ComanVersatile-v0", episode_duration=1.0)

    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        while True:
            obs, _, term, trunc, _ = env.step(np.full(env.action_space.shape, 0.2, np.float32))
            out.append(obs)
            if term or trunc:
                return np.array(out)

    a, b, c = rollout(5), rollout(5), rollout(6)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)
    env.close()
