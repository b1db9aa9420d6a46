"""The swing leg's angular momentum model (``tracking.leg_momentum``): its map against MuJoCo's own
whole-body angular momentum, its CoP offset against eq. 1's flywheel term, its horizon."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ipf_env.coman.leg_momentum import LegMomentum, momentum_map
from ipf_env.coman.model import index_model, scene_path
from ipf_env.coman.swing import SwingGenerator, SwingParameters
from nmpc.exceptions import ConfigError


def _coman():
    m = mujoco.MjModel.from_xml_path(str(scene_path("flat")))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    ix = index_model(m)
    d.qpos[ix.qpos_leg["R"]] += np.array([-0.4, 0.05, 0.0, 0.7, 0.0, -0.3])  # a swing posture, knee bent
    mujoco.mj_forward(m, d)
    return m, d, ix


@pytest.mark.parametrize("v", [(0.4, 0.0, 0.0), (0.0, -0.5, 0.0), (0.0, 0.0, 0.6), (0.3, -0.2, 0.5)])
def test_the_map_gives_mujocos_whole_body_angular_momentum(v):
    """With the leg's joints alone moving so that the ankle moves at ``v`` with the foot's
    orientation held (checked with MuJoCo's site velocity), ``K v`` is MuJoCo's angular momentum of
    the whole body about its CoM (``subtree_angmom`` of the root, a different computation)."""
    m, d, ix = _coman()
    leg = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "RHipMot")
    dofs = m.jnt_dofadr[m.actuator_trnid[ix.act_leg["R"], 0]]
    K = momentum_map(m, d, leg, dofs, ix.ankle_site["R"], ix.root_body)
    nv = m.nv
    Jp, Jr = np.zeros((3, nv)), np.zeros((3, nv))
    mujoco.mj_jacSite(m, d, Jp, Jr, ix.ankle_site["R"])
    qd = np.linalg.solve(np.vstack([Jp[:, dofs], Jr[:, dofs]]), np.concatenate([v, np.zeros(3)]))
    d.qvel[:] = 0.0
    d.qvel[dofs] = qd
    mujoco.mj_forward(m, d)
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, ix.ankle_site["R"], vel, 0)
    np.testing.assert_allclose(vel[3:], v, atol=1e-9)  # the ankle's linear velocity
    np.testing.assert_allclose(vel[:3], 0.0, atol=1e-9)  # the foot does not turn
    mujoco.mj_subtreeVel(m, d)
    np.testing.assert_allclose(K @ np.asarray(v), d.subtree_angmom[ix.root_body], rtol=1e-9, atol=1e-12)


def test_the_cop_offset_is_eq1s_flywheel_term():
    """Rates ``(Ld_x, Ld_y) = (I_x thdd_r, I_y thdd_p)`` shift the CoP as eq. 1's flywheel term does:
    ``p_x -= I_y thdd_p / (m g)``, ``p_y += I_x thdd_r / (m g)``."""
    mass, g, I = 31.46, 9.81, 0.3146
    lm = LegMomentum(mass, g, 3, 0.1, 0.05)
    thdd = np.array([[2.0, -1.0], [0.0, 3.0], [-4.0, 0.5]])  # (roll, pitch) per interval
    rates = np.column_stack([I * thdd[:, 0], I * thdd[:, 1], np.zeros(3)])
    expected = np.column_stack([-I * thdd[:, 1] / (mass * g), I * thdd[:, 0] / (mass * g)])
    np.testing.assert_allclose(lm.cop_offset(rates), expected, rtol=1e-12)


def test_the_rates_are_the_swings_mean_accelerations_until_it_lands():
    """Each interval's rate is ``K`` times the swing's mean acceleration over it (its velocity's
    change, checked against the integral of its sampled acceleration), the first interval as long as a
    replan period; none after the landing."""
    gen = SwingGenerator(SwingParameters())
    gen.start(0.0, np.array([0.0, -0.07, 0.08]))
    gen.plan(0.0, 0.4, np.array([0.15, -0.12, 0.08]))
    K = np.arange(9.0).reshape(3, 3) - 4.0
    lm = LegMomentum(31.46, 9.81, 10, 0.1, 0.05)
    rates = lm.rates(gen, 0.0, 0.25, K)
    for i, (start, span) in enumerate([(0.0, 0.05), (0.1, 0.1), (0.2, 0.1)]):
        end = min(start + span, 0.25)
        ts = np.linspace(start, end, 2001)
        acc = np.array([gen.sample(t)[2] for t in ts])
        mean = np.trapezoid(acc, ts, axis=0) / span
        np.testing.assert_allclose(rates[i], K @ mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(rates[3:], 0.0)


def test_leg_momentum_needs_contact_landing():
    from ipf_env.coman.simulation import ComanSimulation
    from ipf_env.core.scenario import load_scenario

    sc = load_scenario("coman_step_in_place")
    sc = sc.updated(tracking={**sc.tracking_options(), "landing": "clock", "leg_momentum": True})
    with pytest.raises(ConfigError, match="leg_momentum.*landing"):
        ComanSimulation(sc, record=False)


def test_the_predicted_reaction_follows_mujocos_while_stepping():
    """Stepping in place with ``leg_momentum``: the CoP offset predicted at each solve for the next
    replan period against the one of the swing leg's angular momentum change that MuJoCo measures
    over it (``mj_angmomMat`` and the subtree velocities, finite-differenced): correlated, at the
    same scale (measured 2026-12-22: roll 0.79, pitch 0.94 with the map's slopes 1.3 and 1.0)."""
    from ipf_env.coman.model import OTHER
    from ipf_env.coman.simulation import ComanSimulation
    from ipf_env.core.scenario import load_scenario

    sc = load_scenario("coman_step_in_place")
    sim = ComanSimulation(sc.updated(tracking={**sc.tracking_options(), "landing": "contact", "leg_momentum": True}),
                          record=False)
    m, d = sim.model, sim.data
    A = np.zeros((3, m.nv))

    def leg_momentum(side):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{side}HipMot")
        mujoco.mj_subtreeVel(m, d)
        mujoco.mj_angmomMat(m, d, A, b)
        r = d.subtree_com[b] - d.subtree_com[sim.ix.root_body]
        v = d.subtree_linvel[b] - d.subtree_linvel[sim.ix.root_body]
        return A @ d.qvel + m.body_subtreemass[b] * np.cross(r, v)

    predicted, measured = [], []
    while sim.time < 4.0 and not sim.fell:
        side = OTHER[sim.stance_side(sim.step_index)]
        lifted, t0, L0 = sim.lifted, sim.time, leg_momentum(side)
        if lifted:
            sg = sim.swing_gen
            t_stop = sg.landing_time if sg.landing_time is not None else sim.step_end - sim.tracking.land_early
            offset = sim.leg_momentum.offset(sg, sim.time, t_stop, d, side)[0]
        sim.control_step()
        if lifted and OTHER[sim.stance_side(sim.step_index)] == side:
            predicted.append(offset)
            measured.append(sim.leg_momentum.cop_offset(((leg_momentum(side) - L0) / (sim.time - t0))[None])[0])
    predicted, measured = np.array(predicted), np.array(measured)
    assert not sim.fell and len(predicted) > 30
    for k in range(2):
        assert np.corrcoef(predicted[:, k], measured[:, k])[0, 1] > 0.7
        slope = np.dot(predicted[:, k], measured[:, k]) / np.dot(predicted[:, k], predicted[:, k])
        assert 0.6 < slope < 1.6
