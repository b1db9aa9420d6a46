"""The reduced plant's optional swing reach (``plant_options.swing_speed``): the support switches to
where a foot moving at a bounded speed has got to, not to the plan's foothold wherever it is."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from ipf_env.core.scenario import parse_scenario
from ipf_env.ipf.plant import swing_reach
from ipf_env.ipf.simulation import IPFSimulation
from nmpc.exceptions import ConfigError


def stepping(nmpc, pushes=(), swing_speed=None, duration=4.0):
    return parse_scenario({"nmpc": nmpc, "plant": "ipf", "duration": duration, "replan_period": 0.05,
                           "gait": {"step_duration": 0.8, "step_length": 0.0, "step_width": 0.145},
                           "plant_options": {"swing_speed": swing_speed}, "pushes": list(pushes)})


def run(sim, until):
    while sim.time < until - 1e-9 and not sim.fell:
        sim.control_step()


def test_swing_reach_moves_at_most_speed_times_time_per_axis_and_stops_on_the_target():
    foot = np.array([0.0, 0.1])
    target = np.array([0.3, 0.05])
    np.testing.assert_allclose(swing_reach(foot, target, 1.0, 0.1), [0.1, 0.05])  # y arrives, x is 0.1 m on
    assert np.array_equal(swing_reach(foot, target, 1.0, 0.5), target)  # exactly on it, no rounding
    np.testing.assert_allclose(swing_reach(foot, -target, 2.0, 0.05), [-0.1, 0.0])


def test_an_unbinding_reach_leaves_the_gait_exactly_as_without_it():
    """Stepping in place the swing lands where it lifted, far inside 1 m/s x 0.8 s: every support and
    state is the same as the paper's plant (the option off) to the last bit."""
    push = {"time": 2.0, "duration": 0.1, "force": [40.0, 0.0, 0.0]}
    a = IPFSimulation(stepping("finite_feet", [push]), record=False)
    b = IPFSimulation(stepping("finite_feet", [push], swing_speed=1.0), record=False)
    run(a, 4.0)
    run(b, 4.0)
    assert len(a.steps) == len(b.steps) == 5
    for sa, sb in zip(a.steps, b.steps):
        assert sa["support"] == sb["support"] and sb["landed"] == sb["landing"]
    assert np.array_equal(a.plant.state.com, b.plant.state.com)


def test_a_slow_swing_lands_short_of_the_plan_by_its_reach():
    """A 150 N forward push at 2.0 s moves the plan's next foothold forward (by 0.13 m); a swing of
    0.25 m/s goes towards it from the first replan that asks for it and gets 0.25 m/s x the time left
    in the step, 0.075 m:
    the support switches there (not to the plan's foothold), and every step keeps to that reach from
    where its swing lifted (the support of two steps before)."""
    push = {"time": 2.0, "duration": 0.1, "force": [150.0, 0.0, 0.0]}
    v = 0.25
    sim = IPFSimulation(stepping("finite_feet", [push], swing_speed=v), record=False)
    lifts = [np.array([0.0, -sim.support[1]]), sim.support[:2].copy()]  # where each swing lifts
    first_ask = {}  # step index -> time of the first replan whose foothold is ahead of the lift point
    while sim.time < 4.0 - 1e-9 and not sim.fell:
        t, i = sim.time, sim.step_index
        sim.control_step()
        if i == 2 and i not in first_ask and sim.plan.footholds[0, 0] > lifts[1][0] + v * sim.dt:
            first_ask[i] = t  # beyond one replan's reach (step 2 lifts where step 0 landed, at x = 0)
    assert not sim.fell
    short = 0
    for i, s in enumerate(sim.steps):
        landed, planned = np.array(s["landed"][:2]), np.array(s["landing"][:2])
        assert np.all(np.abs(landed - lifts[i]) <= v * 0.8 + 1e-12)
        lifts.append(landed)
        if i + 1 < len(sim.steps):
            assert sim.steps[i + 1]["support"][:2] == s["landed"][:2]  # the next step stands on it
        if planned[0] - landed[0] > 0.01:
            short += 1
            assert i == 2  # the step the push falls in (1.6-2.4 s)
            # (plus what it moved before, towards a target less than 1e-5 m ahead)
            assert landed[0] - lifts[i][0] == pytest.approx(v * (s["t_end"] - first_ask[i]), abs=1e-5)
    assert short == 1


def test_the_adaptive_nmpc_plans_within_the_reduced_plants_swing_reach():
    """With ``timing.swing_speed`` set on the NMPC and the plant's swing reach, every plan's first landing
    is within swing_speed x t_rem of the plant's swing foot, along x and y (as on the robot)."""
    push = {"time": 2.0, "duration": 0.1, "force": [250.0, 0.0, 0.0]}
    sc = stepping("finite_feet_timing", [push], swing_speed=1.0)
    sc = sc.model_copy(update={"nmpc_overrides": {"timing": {"swing_speed": 1.0}}})
    sim = IPFSimulation(sc, record=False)
    worst, seen = -1.0, 0
    while sim.time < 4.0 - 1e-9 and not sim.fell:
        foot = sim.swing_foot.copy()
        sim.control_step()
        p = sim.plan
        worst = max(worst, float(np.max(np.abs(p.footholds[0, :2] - foot) - 1.0 * p.time_remaining)))
        seen += 1
    assert seen > 50 and worst <= 1e-6


def test_env_kwarg_is_validated_and_only_for_the_reduced_plant():
    env = gym.make("ipf_env/IPFPush-v0", plant_options={"swing_speed": 1.5})
    assert env.unwrapped.sim.scenario.plant_options.swing_speed == 1.5
    env.close()
    with pytest.raises(ConfigError, match=r"plant_options\.swing_speed = -1"):
        gym.make("ipf_env/IPFPush-v0", plant_options={"swing_speed": -1})
    with pytest.raises(ConfigError, match="plant 'coman' takes tracking options"):
        gym.make("ipf_env/ComanPush-v0", plant_options={"swing_speed": 1.5})


def test_a_swing_that_lifts_between_two_replans_heads_for_its_own_foothold():
    """Replanning every 0.03 s, the 0.8 s steps end between two replans: the foot lifted there moves
    towards the last plan's *next* foothold (its own), not towards the foot just landed on, so
    stepping in place it stays where it lifted (within rounding) until the next replan."""
    sc = stepping("finite_feet", swing_speed=1.0).model_copy(update={"replan_period": 0.03})
    sim = IPFSimulation(sc, record=False)
    switches = 0
    while sim.time < 3.0 - 1e-9 and not sim.fell:
        index = sim.step_index
        sim.control_step()
        if sim.step_index != index:
            lift = np.array(sim.steps[-1]["support"][:2])  # the stance foot before the switch lifted
            assert np.max(np.abs(sim.swing_foot - lift)) < 1e-4
            switches += 1
    assert switches == 3
