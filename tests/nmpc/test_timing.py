"""Step-timing adaptation (``timing.adaptive``): the candidates, the choice against the closed-form
capture time of the linear inverted pendulum, and the fixed-timing default left unchanged."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from nmpc import NMPC, GaitConfig, IPFState, load_nmpc_config
from nmpc.exceptions import ConfigError
from nmpc.gait import dcm_offset_bounds_x, periodic_initial_state

GAIT = GaitConfig(step_duration=0.8, step_length=0.0, step_width=0.145)


def test_shipped_timing_configs_are_table_ii_plus_timing():
    for base in ("finite_feet", "point_feet"):
        a, b = load_nmpc_config(base), load_nmpc_config(f"{base}_timing")
        assert not a.timing.adaptive and b.timing.adaptive
        assert a.model_dump(exclude={"name", "timing"}) == b.model_dump(exclude={"name", "timing"})
        assert b.timing.next_durations == ()
    a, b = load_nmpc_config("finite_feet_timing"), load_nmpc_config("finite_feet_timing_next")
    assert a.model_dump(exclude={"name", "timing"}) == b.model_dump(exclude={"name", "timing"})
    assert b.timing.model_dump(exclude={"next_durations"}) == a.timing.model_dump(exclude={"next_durations"})
    assert b.timing.next_durations == (0.2, 0.4)


def test_timing_bounds_are_validated():
    from nmpc.config import parse_nmpc_config

    cfg = load_nmpc_config("finite_feet_timing")
    with pytest.raises(ConfigError, match="timing.*max_duration 0.5 must be >= min_duration 0.6"):
        parse_nmpc_config({**cfg.model_dump(), "timing": {"adaptive": True, "min_duration": 0.6, "max_duration": 0.5}})


def test_next_durations_are_validated():
    from nmpc.config import parse_nmpc_config

    cfg = load_nmpc_config("finite_feet_timing")
    with pytest.raises(ConfigError, match=r"timing.*next_durations \[0.1, 0.4\]: \[0.1\] outside \[min_duration, max_duration\]"):
        parse_nmpc_config({**cfg.model_dump(), "timing": {**cfg.timing.model_dump(), "next_durations": [0.1, 0.4]}})


@pytest.mark.parametrize("elapsed", [0.0, 0.2, 0.45, 0.7])
def test_candidates_stay_in_the_bounds_and_on_the_replan_grid(elapsed):
    """Every candidate gives the step a total duration in [min, max], ends no earlier than the next
    replan and inside the horizon, and lies on the grid t_rem + k * replan of the current step."""
    ctl = NMPC(load_nmpc_config("finite_feet_timing"), GAIT, 0.05)
    tc = ctl.config.timing
    gs = ctl.gait_state(elapsed, np.zeros(3), 0, 0.8 - elapsed, elapsed)
    cands = ctl.candidate_remaining_times(gs)
    assert cands and len(cands) <= tc.candidates
    for c in cands:
        assert tc.min_duration - 1e-9 <= elapsed + c <= tc.max_duration + 1e-9
        assert 0.05 - 1e-9 <= c <= ctl.config.horizon.duration + 1e-9
        k = (c - gs.time_remaining) / 0.05
        assert abs(k - round(k)) < 1e-6 and abs(c - gs.time_remaining) > 1e-9


def _pushed_state(ctl, d):
    """Stepping in place, the DCM ``d`` m ahead of the stance ankle (lateral state periodic)."""
    m = ctl.config.model
    com, vel = periodic_initial_state(GAIT, m.omega, np.zeros(3), m.com_height)
    vel = vel.copy()
    vel[0] = d * m.omega  # CoM over the ankle, moving: DCM = c + v / omega
    return IPFState(com, vel, np.zeros(2), np.zeros(2))


def test_the_chosen_step_end_captures_the_dcm_as_the_lip_says():
    """LIP with the CoP held at the front bound c: the DCM offset d grows as c + (d - c) e^{omega t};
    it is still caught by the next step (at most s_max ahead, with the end-of-step offset bound b of
    eq. 11) iff t <= t* = ln((s_max + b - c) / (d - c)) / omega. For a d whose t* (0.35 s) is well
    inside the nominal remaining time (0.7 s): fixed timing needs CoP slack; every candidate step end
    beyond t* needs slack too (it cannot capture); adaptive timing ends the step no later than t*
    and needs less slack than fixed timing (Table II's slack weight lets the plan trade some slack
    against a shorter step, so not none), the least of all candidates."""
    fixed = NMPC(load_nmpc_config("finite_feet"), GAIT, 0.05)
    adaptive = NMPC(load_nmpc_config("finite_feet_timing"), GAIT, 0.05)
    cfg = fixed.config
    m, lim = cfg.model, cfg.limits
    s_max = lim.step_x.high
    b = dcm_offset_bounds_x(lim.step_x.as_tuple(), m.omega, GAIT.step_duration, lim.dcm_margin_x)[1]
    c = cfg.cop.x.high
    elapsed = 0.1
    d = c + (s_max + b - c) / math.exp(m.omega * 0.35)
    t_star = math.log((s_max + b - c) / (d - c)) / m.omega
    state = _pushed_state(fixed, d)
    p_fixed = fixed.solve(state, fixed.gait_state(elapsed, np.zeros(3), 0), 0.0)
    gs = adaptive.gait_state(elapsed, np.zeros(3), 0, 0.8 - elapsed, elapsed)
    p = adaptive.solve(state, gs, 0.0)
    assert p_fixed.time_remaining == pytest.approx(0.7) and p_fixed.max_abs_slack > 0.01
    assert p.time_remaining <= t_star + 1e-9
    assert p.max_abs_slack < 0.6 * p_fixed.max_abs_slack
    assert adaptive.candidate_solves == len(adaptive.candidate_remaining_times(gs)) and adaptive.n_solves == 1
    for t_rem in adaptive.candidate_remaining_times(gs):  # each alone, on the fixed-timing NMPC
        fixed.previous = None
        other = fixed.solve(state, fixed.gait_state(elapsed, np.zeros(3), 0, t_rem, elapsed), 0.0)
        assert other.time_remaining == pytest.approx(t_rem)
        assert other.max_abs_slack >= p.max_abs_slack - 1e-6
        if t_rem > t_star + 0.05:
            assert other.max_abs_slack > 0.01, t_rem


def test_an_unpushed_state_keeps_the_nominal_duration():
    """On the periodic gait no plan needs slack: no candidate is tried, the remaining time is the nominal."""
    ctl = NMPC(load_nmpc_config("finite_feet_timing"), GAIT, 0.05)
    m = ctl.config.model
    com, vel = periodic_initial_state(GAIT, m.omega, np.zeros(3), m.com_height)
    p = ctl.solve(IPFState(com, vel, np.zeros(2), np.zeros(2)), ctl.gait_state(0.0, np.zeros(3), 0, 0.8, 0.0), 0.0)
    assert p.time_remaining == pytest.approx(0.8) and ctl.candidate_solves == 0


def test_the_landing_stays_within_reach_of_the_swing_foot():
    """``timing.swing_speed`` v with the swing foot at p: whatever remaining time t the adaptive NMPC
    chooses, the first landing point is within v t of p along x and y (a robot's swing foot must
    travel there). The same push without a swing foot (the IPF plants) lands further than that
    reach, so the bound is what holds the landing back."""
    free = NMPC(load_nmpc_config("finite_feet_timing"), GAIT, 0.05)
    cfg = free.config.with_timing(swing_speed=0.4)
    reach = NMPC(cfg, GAIT, 0.05)
    m, lim = cfg.model, cfg.limits
    c = cfg.cop.x.high
    b = dcm_offset_bounds_x(lim.step_x.as_tuple(), m.omega, GAIT.step_duration, lim.dcm_margin_x)[1]
    d = c + (lim.step_x.high + b - c) / math.exp(m.omega * 0.35)
    state = _pushed_state(free, d)
    elapsed = 0.1
    gs = free.gait_state(elapsed, np.zeros(3), 0, 0.8 - elapsed, elapsed)
    swing = np.array([0.0, -gs.side * GAIT.step_width])  # the other foot, lifting where it stood
    p_free = free.solve(state, gs, 0.0)
    p = reach.solve(state, dataclasses.replace(gs, swing_foot=swing), 0.0)
    r = 0.4 * p.time_remaining
    assert np.all(np.abs(p.footholds[0, :2] - swing) <= r + 1e-6), (p.footholds[0, :2], swing, r)
    assert p_free.footholds[0, 0] - swing[0] > 0.4 * p_free.time_remaining + 0.01
    assert gs.swing_foot is None and free.config.timing.swing_speed is None
