"""The touchdown benchmark: its aggregates count what they say, and its support error tells a
support recorded in the air (``ComanPush-v0``) from one re-anchored to the landed sole (v1)."""

from __future__ import annotations

import math

import pytest

from benchmarks.touchdown import aggregate, trace_episode
from ipf_env.core.tracking_config import TrackingConfig


def step(duration, lateness, landing=0.004, support=0.003, at_solves=0.002, disc=0.001):
    return {"duration": duration, "lateness_s": lateness, "landing_error_m": landing, "support_error_p95_m": support,
            "support_error_at_solves_p95_m": at_solves, "discontinuity_m": disc, "torque_limit_fraction": 0.0,
            "stance_not_flat_fraction": 0.0}


def test_aggregate_counts_retimed_steps_and_their_lateness():
    h, T = 0.005, 0.8
    steps = [step(0.8, -0.005), step(0.8 + h, 0.0),  # nominal: within one tick of T
             # re-timed: two of three on time; the late one touched (a heel, say) on time, one not at all
             {**step(0.6, 0.010), "touch_lateness_s": 0.0}, {**step(0.5, 0.030), "touch_lateness_s": 0.015},
             {**step(0.45, 0.020), "touch_lateness_s": None},
             {**step(0.7, None), "landing_error_m": None}]  # never landed
    agg = aggregate(steps, T, h)
    assert (agg["steps"], agg["landed"], agg["retimed"]) == (6, 5, 3)
    assert agg["retimed_contact_within_20ms"] == pytest.approx(2 / 3)
    assert agg["retimed_touch_within_20ms"] == pytest.approx(2 / 3)
    assert agg["contact_within_20ms"] == pytest.approx(4 / 5)
    assert agg["discontinuity_max_m"] == pytest.approx(0.001)
    assert agg["support_error_at_solves_p95_m"] == pytest.approx(0.002)


@pytest.mark.slow
def test_support_error_tells_a_support_in_the_air_from_the_landed_sole():
    """The issue's traced push (100 N backwards at 2.0 s, adaptive timing). On v0 the support of a
    re-timed step is recorded in the air: over the next stance it lies tens of millimetres off the
    sole (the issue traced 39-67 mm). On v1 it is re-anchored: each solve is given the flat sole
    within the deadband (2 mm per axis, a norm of 2 sqrt(3) mm) plus what the foot moves in the one
    physics tick after the solve; between solves the stance foot rocks flat after its touchdown."""
    push = {"time": 2.0, "duration": 0.1, "force": [-100.0, 0.0, 0.0]}
    ticks, solves = {}, {}
    for env_id in ("ipf_env/ComanPush-v0", "ipf_env/ComanPush-v1"):
        steps = trace_episode(env_id, {"nmpc": "finite_feet_timing"}, push, 1, 3.6)
        ticks[env_id] = max(s["support_error_p95_m"] or 0.0 for s in steps)
        at = [s["support_error_at_solves_p95_m"] for s in steps if s["support_error_at_solves_p95_m"] is not None]
        assert len(at) >= 2
        solves[env_id] = max(at)
    assert ticks["ipf_env/ComanPush-v0"] > 0.04 and ticks["ipf_env/ComanPush-v1"] < 0.02
    assert solves["ipf_env/ComanPush-v1"] < 2.0 * math.sqrt(3.0) * 1e-3 + 1e-3


@pytest.mark.slow
def test_lateness_is_the_landing_that_ended_the_step():
    """A step that the simulation ends on its landing (checked once per IK period) has its first
    flat contact within that period, even when the landed foot rolls off flat at the next tick.
    The traced push (220 N forwards at 2.0 s, the recommended adaptive timing): the re-timed step 2
    is planned to end at 2.275 s and lands flat at 2.295 s (20 ms late, traced tick by tick); its
    foot then rocks on an edge until 2.380 s, which the benchmark took for the contact when it
    looked for one only once the step had ended."""
    push = {"time": 2.0, "duration": 0.1, "force": [220.0, 0.0, 0.0]}
    kwargs = {"nmpc": "finite_feet_timing", "tracking": {"freeze_fraction": 0.9}}
    steps = trace_episode("ipf_env/ComanPush-v1", kwargs, push, 1, 3.5)
    tc = TrackingConfig()  # the env's IK period and max_lateness are the defaults
    ik_period, max_lateness = tc.ik_period, tc.max_lateness
    on_landing = [s for s in steps if s["ended_s"] is not None and s["contact_time"] is not None
                  and s["ended_s"] < s["planned_end"] + max_lateness - 1e-9]
    assert len(on_landing) >= 4
    for s in on_landing:
        assert s["ended_s"] - ik_period - 1e-9 <= s["contact_time"] <= s["ended_s"] + 1e-9
        assert s["touch_time"] <= s["contact_time"]  # a flat contact is a contact
    cut = next(s for s in steps if s["index"] == 2)
    assert cut["planned_end"] == pytest.approx(2.275) and cut["lateness_s"] == pytest.approx(0.020)


def summary(env_kwargs, best, offset=0.0):
    """A two-direction, one-phase sweep summary as ``tuning.evaluate`` writes it."""
    return {"env": "ipf_env/ComanPush-v1", "env_kwargs": env_kwargs, "forces_N": [0.0, 10.0, 20.0, 30.0],
            "directions_deg": [offset, offset + 180.0], "phases": 1, "push_duration_s": 0.1,
            "direction_offset_deg": offset, "base_onset_s": 2.0, "seeds": {"base": 7},
            "max_recoverable_force_N": {"per_direction": {str(offset): {"per_phase": [best[0]]},
                                                         str(offset + 180.0): {"per_phase": [best[1]]}}}}


def test_episodes_of_another_sweep_are_its_pushes_with_this_sweeps_kwargs():
    """``--episodes-of``: the other sweep's conditions, seeds and largest pushes, this sweep's env
    kwargs; by default each sweep's own."""
    from benchmarks.touchdown import episodes

    mine = summary({"nmpc": "finite_feet_timing"}, (30.0, 10.0))
    other = summary({}, (20.0, 0.0), offset=90.0)
    own = episodes(mine)
    assert [(round(e[2]["force"][0]), round(e[2]["force"][1]), e[3]) for e in own] == \
        [(10, 0, 7), (20, 0, 7), (30, 0, 7), (-10, 0, 1007)]
    shared = episodes(mine, other)
    assert all(e[1] == {"nmpc": "finite_feet_timing"} for e in shared)
    assert [(round(e[2]["force"][0]), round(e[2]["force"][1]), e[3]) for e in shared] == [(0, 10, 7), (0, 20, 7)]
    assert {e[2]["time"] for e in own} == {e[2]["time"] for e in shared}  # the clock's onset, 2.0 s after the start
