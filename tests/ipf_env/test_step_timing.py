"""Adaptive step timing on the plants and in the envs: the support switches when the plan's step
ends, durations stay in their bounds, an unpushed gait keeps its nominal duration."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from ipf_env.core.scenario import parse_scenario
from ipf_env.ipf.simulation import IPFSimulation


def stepping(nmpc, duration=6.0, pushes=(), plant="ipf"):
    return parse_scenario({"nmpc": nmpc, "plant": plant, "duration": duration, "replan_period": 0.05,
                           "gait": {"step_duration": 0.8, "step_length": 0.0, "step_width": 0.145},
                           "pushes": list(pushes)})


def durations(sim):
    ends = [0.0] + [s["t_end"] for s in sim.steps]
    return np.diff(ends)


def run(sim, until):
    ends_planned = []
    while sim.time < until - 1e-9 and not sim.fell:
        index = sim.step_index  # the plan of this control step is made in this step
        sim.control_step()
        ends_planned.append((index, sim.plan.time + sim.plan.time_remaining))
    return ends_planned


def test_unpushed_gait_keeps_the_nominal_duration():
    sim = IPFSimulation(stepping("finite_feet_timing"), record=False)
    run(sim, 6.0)
    assert not sim.fell and len(sim.steps) == 7
    np.testing.assert_allclose(durations(sim), 0.8, atol=1e-9)
    assert sim.controller.candidate_solves == 0


@pytest.mark.parametrize("angle_deg,force", [(0.0, 300.0), (180.0, 200.0)])
def test_a_push_shortens_the_step_within_the_bounds_and_the_support_switches_when_planned(angle_deg, force):
    """300 N forward / 200 N backward at 2.0 s: fixed timing falls (measured), adaptive timing recovers with
    shorter steps; every step lasts within the configured bounds (0.2-1.0 s), and each step ends exactly when the last plan made
    during it said (the plan's time + its remaining time)."""
    a = math.radians(angle_deg)
    push = {"time": 2.0, "duration": 0.1, "force": [force * math.cos(a), force * math.sin(a), 0.0]}
    fixed = IPFSimulation(stepping("finite_feet", pushes=[push]), record=False)
    run(fixed, 6.0)
    sim = IPFSimulation(stepping("finite_feet_timing", pushes=[push]), record=False)
    planned = run(sim, 6.0)
    assert fixed.fell and not sim.fell
    d = durations(sim)
    tc = sim.controller.config.timing
    assert np.all(d >= tc.min_duration - 1e-9) and np.all(d <= tc.max_duration + 1e-9) and d.min() < 0.8 - 1e-9
    last_plan = {}
    for index, end in planned:  # the last plan of each step (later plans overwrite earlier ones)
        last_plan[index] = end
    for st in sim.steps:
        assert st["t_end"] == pytest.approx(last_plan[st["index"]], abs=1e-9)


@pytest.mark.parametrize("env_id", ["ipf_env/IPFPush-v0", "ipf_env/ComanPush-v0"])
def test_envs_observe_the_time_left_in_the_step_with_adaptive_timing(env_id):
    fixed = gym.make(env_id)
    env = gym.make(env_id, nmpc="finite_feet_timing")
    assert env.observation_space.shape[0] == fixed.observation_space.shape[0] + 1
    obs, _ = env.reset(seed=3)
    for _ in range(3):
        obs, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    assert obs[-1] == pytest.approx(env.unwrapped.sim.step_time_remaining, abs=1e-6)
    assert info["step_time_remaining"] == pytest.approx(0.8 - 3 * 0.05, abs=1e-9)  # unpushed: the nominal step
    fixed.close()
    env.close()


@pytest.mark.slow
def test_the_robot_re_times_its_swing_and_recovers_a_push_fixed_timing_does_not():
    """COMAN (whole-body QP): 150 N backward at 2.0 s falls with fixed timing and is recovered with
    adaptive timing, whose shortened steps the swing foot follows (the steps end when planned or at
    touchdown, all within the configured bounds); unpushed, the robot's steps keep 0.8 s. One
    condition at the edge of recovery, where re-timing pays on the robot (0.7.0, 10 N grid, this
    onset and direction: fixed timing recovers up to 130 N; adaptive timing recovers 150 and 160 N
    but falls at 100, 130 and 140 N: on the robot re-timing gains at some edges and loses at others,
    docs/nmpc.md)."""
    from ipf_env.coman.simulation import ComanSimulation

    push = {"time": 2.0, "duration": 0.1, "force": [-150.0, 0.0, 0.0]}
    out = {}
    for nmpc in ("finite_feet", "finite_feet_timing"):
        sim = ComanSimulation(stepping(nmpc, 5.0, [push], plant="coman"), record=False)
        run(sim, 5.0)
        out[nmpc] = sim
    assert out["finite_feet"].fell and not out["finite_feet_timing"].fell
    d = durations(out["finite_feet_timing"])
    tc = out["finite_feet_timing"].controller.config.timing
    assert np.all(d >= tc.min_duration - 1e-9) and np.all(d <= tc.max_duration + 1e-9) and d.min() < 0.7
    calm = ComanSimulation(stepping("finite_feet_timing", 3.3, plant="coman"), record=False)
    run(calm, 3.3)
    np.testing.assert_allclose(durations(calm), 0.8, atol=1e-9)


def test_the_robot_plans_its_landing_within_reach_of_its_swing_foot():
    """COMAN with ``tracking.swing_speed`` v: every plan's first landing point lies within v t_rem of
    where the swing ankle is at that replan (MuJoCo's site position), along x and y, through a push
    that shortens steps; without it (the default) the same push plans landings beyond that reach."""
    from ipf_env.coman.model import OTHER
    from ipf_env.coman.simulation import ComanSimulation

    push = {"time": 2.0, "duration": 0.1, "force": [150.0, 0.0, 0.0]}
    sc = stepping("finite_feet_timing", 3.5, [push], plant="coman")
    excess = {}
    for v in (0.8, None):
        sim = ComanSimulation(sc.updated(tracking={"swing_speed": v}), record=False)
        assert sim.controller.config.timing.swing_speed == v
        worst, seen = -1.0, 0
        while sim.time < 3.5 - 1e-9 and not sim.fell:
            swing = sim.data.site_xpos[sim.ix.ankle_site[OTHER[sim.stance_side(sim.step_index)]]][:2].copy()
            sim.control_step()
            p = sim.plan
            worst = max(worst, float(np.max(np.abs(p.footholds[0, :2] - swing) - 0.8 * p.time_remaining)))
            seen += 1
        assert seen > 50
        excess[v] = worst
    assert excess[0.8] <= 1e-6 and excess[None] > 0.01, excess  # the bound is what holds the landing


def test_a_planned_next_step_duration_is_what_the_plant_starts_the_next_step_with():
    """``timing.next_durations``: under a 250 N push forward-left at 2.2 s the pushed step is cut short
    and its last plan gives the next step 0.2 s, which the plant then executes; every step starts
    with what the last plan before it said (``Plan.next_duration``, None: T; its own replans may
    re-time it after that) and stays in the bounds; unpushed the gait keeps T with no candidate
    solve."""
    overrides = {"nmpc_overrides": {"timing": {"next_durations": [0.2, 0.4]}}}
    calm = IPFSimulation(stepping("finite_feet_timing").model_copy(update=overrides), record=False)
    run(calm, 6.0)
    np.testing.assert_allclose(durations(calm), 0.8, atol=1e-9)
    assert calm.controller.candidate_solves == 0

    a = math.radians(45.0)
    push = {"time": 2.2, "duration": 0.1, "force": [250.0 * math.cos(a), 250.0 * math.sin(a), 0.0]}
    sim = IPFSimulation(stepping("finite_feet_timing", pushes=[push]).model_copy(update=overrides), record=False)
    last_next, started = {}, {}
    while sim.time < 6.0 - 1e-9 and not sim.fell:
        index = sim.step_index
        sim.control_step()
        last_next[index] = sim.plan.next_duration  # this control step's plan was made in step `index`
        if sim.step_index != index:
            started[sim.step_index] = (sim.clock.end - sim.clock.start) * sim.h  # as the new step starts
    assert not sim.fell
    d = durations(sim)
    tc = sim.controller.config.timing
    assert np.all(d >= tc.min_duration - 1e-9) and np.all(d <= tc.max_duration + 1e-9)
    assert last_next[2] == pytest.approx(0.2) and d[3] == pytest.approx(0.2) and d[2] < 0.8
    for i, duration in started.items():
        assert duration == pytest.approx(last_next[i - 1] or 0.8, abs=1e-9)


def test_next_durations_run_with_the_timing_action_and_shorter_gait_periods():
    """The timing action's cap also caps the next step's durations (no config error at its lowest
    value), and with T = 0.5 s a next step that would put one more foothold in the horizon is not
    tried (no error in a pushed run)."""
    env = gym.make("ipf_env/IPFPush-v0", nmpc="finite_feet_timing_next", adjust_timing=True,
                   pushes=[{"time": 1.0, "duration": 0.1, "force": [150.0, 0.0, 0.0]}])
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, env.action_space.dtype)
    a[-1] = -1.0  # the shortest cap: min_duration
    for _ in range(40):
        env.step(a)
    assert env.unwrapped.sim.controller.config.timing.next_durations == (0.2,)
    env.close()
    sc = parse_scenario({"nmpc": "finite_feet_timing_next", "plant": "ipf", "duration": 4.0, "replan_period": 0.05,
                         "gait": {"step_duration": 0.5, "step_length": 0.0, "step_width": 0.145},
                         "pushes": [{"time": 1.2, "duration": 0.1, "force": [0.0, -150.0, 0.0]}]})
    sim = IPFSimulation(sc, record=False)
    run(sim, 4.0)
    assert sim.controller.candidate_solves > 0
