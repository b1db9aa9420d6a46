"""The touchdown benchmark: its aggregates count what they say, and its support error tells a
support recorded in the air (``ComanPush-v0``) from one re-anchored to the landed sole (v1)."""

from __future__ import annotations

import math

import pytest

from benchmarks.touchdown import aggregate, trace_episode


def step(duration, lateness, landing=0.004, support=0.003, at_solves=0.002, disc=0.001):
    return {"duration": duration, "lateness_s": lateness, "landing_error_m": landing, "support_error_p95_m": support,
            "support_error_at_solves_p95_m": at_solves, "discontinuity_m": disc, "torque_limit_fraction": 0.0,
            "stance_not_flat_fraction": 0.0}


def test_aggregate_counts_retimed_steps_and_their_lateness():
    h, T = 0.005, 0.8
    steps = [step(0.8, -0.005), step(0.8 + h, 0.0),  # nominal: within one tick of T
             step(0.6, 0.010), step(0.5, 0.030), step(0.45, 0.020),  # re-timed: two of three on time
             {**step(0.7, None), "landing_error_m": None}]  # never landed
    agg = aggregate(steps, T, h)
    assert (agg["steps"], agg["landed"], agg["retimed"]) == (6, 5, 3)
    assert agg["retimed_contact_within_20ms"] == pytest.approx(2 / 3)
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
