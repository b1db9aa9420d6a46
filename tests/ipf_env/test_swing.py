"""The swing generator alone: quintics against their boundary conditions and finite differences;
a re-timing or a moved foothold never steps the reference; the foot lands on its target with the
set velocity and keeps descending until contact."""

from __future__ import annotations

import numpy as np
import pytest

from ipf_env.coman.swing import Quintic, SwingGenerator, SwingParameters

DT = 0.01  # the IK period


def test_quintic_meets_its_boundary_conditions_and_its_derivatives_are_finite_differences():
    q = Quintic.fit(1.0, 0.4, 0.1, -0.3, 2.0, 0.35, 0.2, -1.0)
    assert q(1.0) == pytest.approx((0.1, -0.3, 2.0), abs=1e-12)
    assert q(1.4) == pytest.approx((0.35, 0.2, -1.0), abs=1e-9)
    eps = 1e-6
    for t in (1.05, 1.2, 1.37):
        p_plus, v_plus, _ = q(t + eps)
        p_minus, v_minus, _ = q(t - eps)
        _, v, a = q(t)
        assert v == pytest.approx((p_plus - p_minus) / (2 * eps), rel=1e-6, abs=1e-6)
        assert a == pytest.approx((v_plus - v_minus) / (2 * eps), rel=1e-6, abs=1e-5)
    # beyond its end: the end state, moving at the end velocity
    assert q(1.5) == pytest.approx((0.35 + 0.2 * 0.1, 0.2, 0.0), abs=1e-9)


def run(events, t_lift=0.16, t_end=0.8, start=(0.0, 0.07, 0.08), target=(0.1, 0.07, 0.08), until=None,
        params=None):
    """Plan every IK period; ``events``: {time: (t_end, target)} changes. Samples at every period."""
    gen = SwingGenerator(params or SwingParameters())
    gen.start(t_lift, np.array(start))
    target = np.array(target)
    out = []
    t = t_lift
    until = until or t_end + 0.06
    while t < until - 1e-9:
        for te, change in events.items():
            if abs(t - te) < 1e-9:
                t_end, target = change[0], np.array(change[1])
        gen.plan(t, t_end, target)
        out.append((t, *gen.sample(t)))
        t = round(t + DT, 9)
    return gen, out, t_end, target


def largest_discontinuity(samples) -> tuple[float, float]:
    """Largest position change beyond the previous velocity's extrapolation over one IK period
    (the touchdown benchmark's measure), and the largest velocity change beyond the previous
    acceleration's."""
    dp = dv = 0.0
    for (t0, p0, v0, a0), (t1, p1, v1, _) in zip(samples[:-1], samples[1:]):
        h = t1 - t0
        dp = max(dp, float(np.max(np.abs(p1 - (p0 + v0 * h)))))
        dv = max(dv, float(np.max(np.abs(v1 - (v0 + a0 * h)))))
    return dp, dv


def test_a_retiming_and_a_moved_foothold_never_step_the_reference():
    """The step is shortened from 0.8 to 0.55 s at 0.5 s (the issue's trace: a phase-based
    reference jumps 42 mm there) and the foothold moves 5 cm sideways at 0.3 s: no IK period moves
    the reference more than 5 mm beyond its previous velocity (at most 0.5 a h^2 with a within
    ``max_acceleration``: 4 mm), the velocity changes by at most a h; the late cut lands late
    (``earliest_end``), not abruptly."""
    _, steady, _, _ = run({})
    _, moved, _, _ = run({0.3: (0.8, (0.1, 0.12, 0.08)), 0.5: (0.55, (0.1, 0.12, 0.08))}, until=0.7)
    for samples in (steady, moved):
        dp, dv = largest_discontinuity(samples)
        assert dp < 5e-3 and dv < SwingParameters().max_acceleration * DT * 1.2, (dp, dv)
    landed = [t for t, p, _, _ in moved if t > 0.3 and p[2] <= 0.08 + 1e-9]
    assert 0.55 - 0.02 < landed[0] <= 0.7


def test_a_foothold_move_in_the_descent_is_bounded_by_descent_max_acceleration():
    """The descent is planned to land at 0.78 s; the step is then lengthened to 0.9 s (its freeze
    comes later, its landing time stays) and at 0.76 s the foothold moves 4 cm sideways. Arriving
    by the landing time takes a 20 mm step of the reference in one IK period (the touchdown
    benchmark's 25 mm); with ``descent_max_acceleration`` 100 m/s^2 the reference moves at most
    0.5 a h^2 (5 mm) beyond its velocity, lands on time short of the new foothold, and gets there
    later, at the rest-to-rest bound's time."""
    events = {0.70: (0.9, (0.1, 0.07, 0.08)), 0.76: (0.9, (0.1, 0.11, 0.08))}
    free = run(events, params=SwingParameters(freeze_fraction=0.9), until=0.9)[1]
    assert largest_discontinuity(free)[0] > 0.015
    prm = SwingParameters(freeze_fraction=0.9, descent_max_acceleration=100.0)
    gen, bounded, _, _ = run(events, params=prm, until=0.9)
    assert largest_discontinuity(bounded)[0] < 0.5 * 100.0 * DT**2
    at = {round(t, 9): p for t, p, _, _ in bounded}
    assert gen.landing_time == pytest.approx(0.78)
    assert at[0.78][2] == pytest.approx(0.08, abs=1e-9) and 0.07 < at[0.78][1] < 0.1  # on time, short
    arrive = 0.76 + np.sqrt(10.0 / np.sqrt(3.0) * 0.04 / 100.0)
    later = [t for t, p, _, _ in bounded if abs(p[1] - 0.11) < 1e-6]
    assert arrive - DT < later[0] <= arrive + 2 * DT


def test_the_foot_lands_on_its_target_with_the_set_velocity_then_keeps_descending():
    prm = SwingParameters()
    gen, samples, t_end, target = run({}, until=0.8 + 0.2)
    t_land = t_end - prm.land_early
    at = {round(t, 9): (p, v) for t, p, v, _ in samples}
    p, v = at[round(t_land, 9)]
    assert p == pytest.approx(target, abs=1e-9) and v[2] == pytest.approx(-prm.touchdown_velocity, abs=1e-9)
    assert v[:2] == pytest.approx([0.0, 0.0], abs=1e-9)  # x, y arrived settle_fraction earlier
    # after the planned landing: down at the touchdown velocity, at most max_depth below the ground
    later = [(t, p) for t, p, _, _ in samples if t > t_land + 1e-9]
    assert later[0][1][2] < target[2]
    assert min(p[2] for _, p in later) == pytest.approx(target[2] - prm.max_depth, abs=1e-9)
    # the apex: lift above the higher support
    assert max(p[2] for _, p, _, _ in samples) == pytest.approx(target[2] + prm.lift, abs=1e-6)


def test_the_foothold_is_frozen_in_the_last_part_of_the_swing():
    prm = SwingParameters()
    t_lift, t_end = 0.16, 0.8
    late = round(t_lift + (prm.freeze_fraction + 0.05) * (t_end - t_lift), 2)
    gen, samples, _, _ = run({late: (0.8, (0.2, 0.2, 0.08))})
    assert gen.target == pytest.approx([0.1, 0.07, 0.08])
    assert samples[-1][1][:2] == pytest.approx([0.1, 0.07], abs=1e-9)


def test_the_first_state_is_the_measured_foot():
    gen = SwingGenerator(SwingParameters())
    measured = np.array([0.013, 0.071, 0.083])
    gen.start(0.2, measured)
    assert gen.sample(0.2)[0] == pytest.approx(measured)
    gen.plan(0.2, 0.8, np.array([0.1, 0.07, 0.08]))
    assert gen.sample(0.2)[0] == pytest.approx(measured) and gen.sample(0.2)[1] == pytest.approx(np.zeros(3))


def test_a_new_swing_starts_free_of_the_last_one():
    """A generator reused for the next step follows the new foothold and plans a new descent."""
    gen, _, _, _ = run({}, until=0.8 + 0.1)
    assert gen.frozen and gen.landing_time is not None
    gen.start(0.96, np.array([0.1, 0.07, 0.08]))
    assert not gen.frozen and gen.landing_time is None
    gen.plan(0.96, 1.6, np.array([0.0, -0.07, 0.08]))
    assert gen.target == pytest.approx([0.0, -0.07, 0.08])


def test_descent_max_acceleration_needs_contact_landing():
    from ipf_env.coman.simulation import ComanSimulation
    from ipf_env.core.scenario import load_scenario
    from nmpc.exceptions import ConfigError

    sc = load_scenario("coman_step_in_place")
    sc = sc.updated(tracking={**sc.tracking_options(), "landing": "clock", "descent_max_acceleration": 100.0})
    with pytest.raises(ConfigError, match="descent_max_acceleration = 100.0 .*landing = 'clock'"):
        ComanSimulation(sc, record=False)
