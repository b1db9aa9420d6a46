"""DCM-offset bounds (eq. 10-11) against the LIP integrated as an ODE; gait bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nmpc.gait import GaitConfig, dcm_offset_bounds_next, dcm_offset_bounds_x, dcm_offset_bounds_y, gait_state, n_future_footholds

OMEGA = math.sqrt(9.81 / 0.4668)


def lip_step(x0: float, v0: float, p: float, T: float) -> tuple[float, float]:
    """Integrate xdd = omega^2 (x - p) for T seconds with a generic ODE solver."""
    sol = solve_ivp(lambda t, s: [s[1], OMEGA**2 * (s[0] - p)], (0, T), [x0, v0], rtol=1e-11, atol=1e-12)
    return sol.y[0, -1], sol.y[1, -1]


@pytest.mark.parametrize("T", [0.8, 0.2, 0.5])
def test_lateral_periodic_offset(T):
    """An alternating LIP gait of width w started on its periodic DCM repeats the offset w / (1 + e^{wT})."""
    w = 0.145
    E = math.exp(OMEGA * T)
    side, foot = 1, w / 2
    dcm0 = foot - side * w / (1 + E)  # periodic DCM at the start of a left stance
    x, v = dcm0, 0.0  # at rest on its DCM
    offsets = []
    for _ in range(3):
        x, v = lip_step(x, v, foot, T)
        nxt = foot - side * w
        offsets.append(x + v / OMEGA - nxt)
        foot, side = nxt, -side
    expected = [w / (1 + E), -w / (1 + E), w / (1 + E)]
    np.testing.assert_allclose(offsets, expected, atol=1e-6)
    lo, hi = dcm_offset_bounds_y((0.11, 0.3452), OMEGA, T, +1)
    assert lo < w / (1 + E) < hi  # the nominal gait lies strictly inside
    lo, hi = dcm_offset_bounds_y((0.11, 0.3452), OMEGA, T, -1)
    assert lo < -w / (1 + E) < hi


@pytest.mark.parametrize("T", [0.8, 0.2])
def test_sagittal_periodic_offset(T):
    """Walking with step s, the periodic offset s / (e^{wT} - 1) repeats (eq. 11 at s) and lies inside."""
    s = 0.15
    E = math.exp(OMEGA * T)
    foot = 0.0
    x, v = foot + s / (E - 1), 0.0
    for _ in range(3):
        x, v = lip_step(x, v, foot, T)
        foot += s
        assert x + v / OMEGA - foot == pytest.approx(s / (E - 1), abs=1e-7)
    lo, hi = dcm_offset_bounds_x((-0.2, 0.3), OMEGA, T)
    assert lo < s / (E - 1) < hi and lo < 0.0 < hi


def test_lateral_bounds_are_viability_limits():
    """Starting on the upper bound, the widest step keeps the offset bounded; beyond it, it diverges."""
    T, w_min, w_max = 0.8, 0.11, 0.3452
    E = math.exp(OMEGA * T)
    lo, hi = dcm_offset_bounds_y((w_min, w_max), OMEGA, T, +1)

    def run(b0: float, n: int = 6) -> float:
        # b = offset of the DCM from the next foot; next step of the other side, mirror each step
        z = -b0  # DCM relative to the new stance foot, in that foot's outward coordinate
        for _ in range(n):
            # choose the width that brings the next offset closest to the nominal
            best = min((-(E * z + w) for w in np.linspace(w_min, w_max, 200)), key=lambda zz: abs(zz + 0.145 / (1 + E)))
            z = best
        return abs(z)

    assert run(hi * 0.999) < 0.2
    assert run(hi * 1.05 + 1e-3) > 1.0


def test_future_footholds_count():
    """N_f = 2 for T = 0.8 s and 5 for T = 0.2 s with a 1 s horizon (docs/design.md)."""
    assert n_future_footholds(1.0, 0.8) == 2
    assert n_future_footholds(1.0, 0.2) == 5
    assert n_future_footholds(1.0, 0.5) == 2


def test_gait_state_references():
    """Reference footholds advance by the step length, alternate sides and follow the terrain."""
    gait = GaitConfig(step_duration=0.8, step_length=0.15, step_width=0.145, step_heights=(0.0, 0.05, 0.1))
    gs = gait_state(gait, 0.9, np.array([0.15, -0.0725, 0.05]), 2, 0.4668)
    assert gs.step_index == 1 and gs.side == -1
    assert gs.time_remaining == pytest.approx(0.7)
    np.testing.assert_allclose(gs.foothold_refs[0], [0.30, 0.0725, 0.10])
    np.testing.assert_allclose(gs.foothold_refs[1], [0.45, -0.0725, 0.10])


def test_terrain_by_position_sets_reference_heights():
    """With ``terrain``, reference footholds take the ground height under their x, not their index."""
    from nmpc.gait import gait_state

    gait = GaitConfig(step_duration=0.4, step_length=0.1, step_width=0.145, terrain=((2.0, 0.02),),
                      step_heights=(0.0, 0.5))  # step_heights ignored
    gs = gait_state(gait, 0.0, np.array([1.85, 0.07, 0.0]), 3, 0.47)
    assert np.allclose(gs.foothold_refs[:, 0], [1.95, 2.05, 2.15, 2.25])
    assert np.allclose(gs.foothold_refs[:, 2], [0.0, 0.02, 0.02, 0.02])
    with pytest.raises(Exception, match="increasing x_start"):
        GaitConfig(terrain=((2.0, 0.02), (1.0, 0.0)))


def test_dcm_margin_shrinks_the_bounds_and_is_validated():
    """``limits.dcm_margin_*`` moves both DCM-offset bounds inwards by the margin (mirrored on a right
    stance); a margin that leaves nothing is a ConfigError naming the field and its largest value."""
    from nmpc import NMPC
    from nmpc.config import load_nmpc_config
    from nmpc.exceptions import ConfigError

    T, width = 0.3, (0.11, 0.3452)
    lo, hi = dcm_offset_bounds_y(width, OMEGA, T, +1)
    assert dcm_offset_bounds_y(width, OMEGA, T, +1, 0.02) == pytest.approx((lo + 0.02, hi - 0.02))
    assert dcm_offset_bounds_y(width, OMEGA, T, -1, 0.02) == pytest.approx((-hi + 0.02, -lo - 0.02))
    xlo, xhi = dcm_offset_bounds_x((-0.2, 0.3), OMEGA, T)
    assert dcm_offset_bounds_x((-0.2, 0.3), OMEGA, T, 0.01) == pytest.approx((xlo + 0.01, xhi - 0.01))
    with pytest.raises(ConfigError, match=r"limits.dcm_margin_y = 0.1 m .* at most"):
        dcm_offset_bounds_y(width, OMEGA, T, +1, 0.1)
    cfg = load_nmpc_config("point_feet")
    cfg = cfg.model_copy(update={"limits": cfg.limits.model_copy(update={"dcm_margin_y": 0.1})})
    with pytest.raises(ConfigError, match="dcm_margin_y"):
        NMPC(cfg, GaitConfig(step_duration=T), 0.05)


def lip_closed_form(y: float, v: float, p: float, T: float) -> tuple[float, float]:
    """The LIP about p after T seconds (closed form, independent of the controller's code)."""
    ch, sh = math.cosh(OMEGA * T), math.sinh(OMEGA * T)
    return p + (y - p) * ch + v * sh / OMEGA, (y - p) * OMEGA * sh + v * ch


def viable(b0: float, side: int, step: tuple[float, float], T: float, lateral: bool, n: int = 30,
           first: float | None = None) -> bool:
    """Whether a DCM offset ``b0`` at the end of a step of stance ``side`` can be kept bounded.

    The robot lands on the next foot (at 0, the DCM ``b0`` away, at rest on it) and keeps
    stepping with steps inside ``step`` (lateral: the width towards the other side; sagittal:
    the length), each chosen greedily to bring the next offset closest to the nominal one. For
    an expanding 1-D system with an interval of inputs, greedy-towards-an-interior-point keeps
    every viable state viable, so this decides viability exactly (up to the ``n`` steps). ``first``:
    the duration of the first of those steps (the others last T).
    """
    E = math.exp(OMEGA * T)
    y, v, foot = b0, 0.0, 0.0
    side = -side  # now standing on the next foot
    for i in range(n):
        y, v = lip_closed_form(y, v, foot, first if (i == 0 and first is not None) else T)
        dcm = y + v / OMEGA
        if lateral:  # next foot at foot - side * w; nominal offset side * w0 / (1 + E)
            target = side * 0.145 / (1 + E)
            w = min(max(side * (target - (dcm - foot)), step[0]), step[1])
            foot = foot - side * w
        else:  # next foot at foot + s; nominal offset 0.15 / (E - 1)
            target = 0.15 / (E - 1)
            s = min(max((dcm - foot) - target, step[0]), step[1])
            foot = foot + s
        side = -side
        if abs(dcm - foot) > 1.0:
            return False
    return True


def viability_edge(inside: float, outside: float, *args) -> float:
    """Bisection between a viable and a non-viable offset, to 1e-10 m."""
    assert viable(inside, *args) and not viable(outside, *args)
    while abs(outside - inside) > 1e-10:
        mid = 0.5 * (inside + outside)
        inside, outside = (mid, outside) if viable(mid, *args) else (inside, mid)
    return 0.5 * (inside + outside)


@pytest.mark.parametrize("T", [0.8, 0.3])
@pytest.mark.parametrize("side", [1, -1])
def test_lateral_bounds_are_the_exact_viability_limits(T, side):
    """Both lateral bounds (eq. 10-11 for the alternating gait) equal the edges of the viable set."""
    width = (0.11, 0.3452)
    lo, hi = dcm_offset_bounds_y(width, OMEGA, T, side)
    nominal = side * 0.145 / (1 + math.exp(OMEGA * T))
    assert viability_edge(nominal, hi + 0.5, side, width, T, True) == pytest.approx(hi, abs=1e-8)
    assert viability_edge(nominal, lo - 0.5, side, width, T, True) == pytest.approx(lo, abs=1e-8)


@pytest.mark.parametrize("T", [0.8, 0.3])
def test_sagittal_bounds_are_the_exact_viability_limits(T):
    """Eq. 11: b = s / (e^{omega T} - 1) at the shortest and the longest step, exactly."""
    step = (-0.2, 0.3)
    lo, hi = dcm_offset_bounds_x(step, OMEGA, T)
    E = math.exp(OMEGA * T)
    assert (lo, hi) == pytest.approx((step[0] / (E - 1), step[1] / (E - 1)), abs=1e-15)
    nominal = 0.15 / (E - 1)
    assert viability_edge(nominal, hi + 0.5, 1, step, T, False) == pytest.approx(hi, abs=1e-8)
    assert viability_edge(nominal, lo - 0.5, 1, step, T, False) == pytest.approx(lo, abs=1e-8)


@pytest.mark.parametrize("T2", [0.3, 0.5, 0.8])
@pytest.mark.parametrize("side", [1, -1])
def test_bounds_before_a_shorter_next_step_are_the_exact_viability_limits(T2, side):
    """With the next step lasting T2 and the later ones T = 0.8 s (``timing.next_durations``), the
    DCM-offset bounds at the end of the current step are the edges of the set from which a bounded
    gait exists (LIP closed form, greedy steps), along x and along y; for T2 = T they are eq. 10-11."""
    T, step, width = 0.8, (-0.2, 0.3), (0.11, 0.3452)
    (xlo, xhi), (ylo, yhi) = dcm_offset_bounds_next(step, width, OMEGA, T, T2, side)
    mid_y, mid_x = 0.5 * (ylo + yhi), 0.5 * (xlo + xhi)  # inside, if the bounds are right (checked by viable)
    assert viability_edge(mid_y, yhi + 0.5, side, width, T, True, 30, T2) == pytest.approx(yhi, abs=1e-8)
    assert viability_edge(mid_y, ylo - 0.5, side, width, T, True, 30, T2) == pytest.approx(ylo, abs=1e-8)
    assert viability_edge(mid_x, xhi + 0.5, 1, step, T, False, 30, T2) == pytest.approx(xhi, abs=1e-8)
    assert viability_edge(mid_x, xlo - 0.5, 1, step, T, False, 30, T2) == pytest.approx(xlo, abs=1e-8)
    if T2 == T:
        assert (xlo, xhi) == pytest.approx(dcm_offset_bounds_x(step, OMEGA, T), abs=1e-15)
        assert (ylo, yhi) == pytest.approx(dcm_offset_bounds_y(width, OMEGA, T, side), abs=1e-15)
    else:  # a quicker next step catches larger offsets
        assert xhi > dcm_offset_bounds_x(step, OMEGA, T)[1] and yhi - ylo > np.diff(dcm_offset_bounds_y(width, OMEGA, T, side))[0]
