"""The references of Sec. III-C (eq. 6-8) against a boundary-value solve of the LIP.

Eq. 7-8: on each step the horizontal CoM reference is the LIP ``xdd = omega^2 (x - d)``
about that step's support, from a start position to the midpoint of this and the next
support at the step's end. scipy's ``solve_bvp`` solves that two-point problem here
independently of the closed form used by the controller.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from nmpc.references import horizontal_com_reference, lip_boundary_reference, step_index_of_times
from tests.conftest import problem_at


def bvp_lip(start: float, end: float, support: float, duration: float, omega: float, t: np.ndarray) -> np.ndarray:
    """x(t) of xdd = omega^2 (x - support), x(0) = start, x(duration) = end (numerically)."""
    mesh = np.linspace(0.0, duration, 50)
    guess = np.vstack([np.linspace(start, end, mesh.size), np.full(mesh.size, (end - start) / duration)])
    sol = solve_bvp(lambda _, y: np.vstack([y[1], omega**2 * (y[0] - support)]),
                    lambda ya, yb: np.array([ya[0] - start, yb[0] - end]), mesh, guess, tol=1e-8, max_nodes=20000)
    assert sol.success, sol.message
    return sol.sol(t)[0]


def test_lip_boundary_reference_solves_the_two_point_problem(rng):
    omega = np.sqrt(9.81 / 0.4668)
    for _ in range(5):
        start, end, support = rng.uniform(-0.2, 0.2, 3)
        duration = rng.uniform(0.2, 1.0)
        t = np.linspace(0.0, duration, 17)
        got = lip_boundary_reference(np.full(t.size, start), np.full(t.size, end), np.full(t.size, support),
                                     np.full(t.size, duration), omega, t)
        np.testing.assert_allclose(got, bvp_lip(start, end, support, duration, omega, t), atol=1e-7)


def test_horizontal_reference_over_several_steps(rng):
    """Eq. 7-8 across two step switches: every segment is its own two-point LIP problem.

    Current step: from the CoM now to the midpoint of support and foothold 1, about the
    support. Step j >= 1: from the midpoint of footholds j-1 and j to that of j and j+1,
    about foothold j.
    """
    omega, T, t_rem = np.sqrt(9.81 / 0.4668), 0.4, 0.25
    support = np.array([0.0, 0.07])
    footholds = np.array([[0.15, -0.075], [0.32, 0.07], [0.45, -0.07]])  # 1 .. N_f + 1
    com = np.array([0.03, 0.02])
    t = np.linspace(0.01, 1.0, 60)
    steps = step_index_of_times(t, t_rem, T)
    assert steps.max() == 2
    got = horizontal_com_reference(com, support, footholds, t, steps, t_rem, T, omega)
    supports = np.vstack([support, footholds])
    for j in range(3):
        sel = steps == j
        seg_start = 0.0 if j == 0 else t_rem + (j - 1) * T
        duration = t_rem if j == 0 else T
        start = com if j == 0 else 0.5 * (supports[j - 1] + supports[j])
        end = 0.5 * (supports[j] + supports[j + 1])
        for axis in (0, 1):
            want = bvp_lip(start[axis], end[axis], supports[j, axis], duration, omega, t[sel] - seg_start)
            np.testing.assert_allclose(got[sel, axis], want, atol=1e-7, err_msg=f"step {j} axis {axis}")


def test_reference_is_continuous_across_step_switches():
    """Each segment ends where the next begins: at the midpoint of the two supports."""
    omega, T, t_rem = np.sqrt(9.81 / 0.4668), 0.4, 0.25
    support = np.array([0.0, 0.07])
    footholds = np.array([[0.15, -0.075], [0.32, 0.07], [0.45, -0.07]])
    eps = 1e-7
    for k, boundary in enumerate([t_rem, t_rem + T]):
        t = np.array([boundary - eps, boundary + eps])
        ref = horizontal_com_reference(np.array([0.03, 0.02]), support, footholds, t,
                                       step_index_of_times(t, t_rem, T), t_rem, T, omega)
        sup = np.vstack([support, footholds])
        np.testing.assert_allclose(ref, np.tile(0.5 * (sup[k] + sup[k + 1]), (2, 1)), atol=1e-5)


@pytest.mark.parametrize("time_in_gait", [0.1, 0.5])
def test_height_reference_is_eq6(finite_config, walking_gait, time_in_gait):
    """Eq. 6: c_z_ref = h_c_ref + the terrain height of the step under each sample (stairs)."""
    _, problem = problem_at(finite_config, walking_gait, time_in_gait)
    gs = problem.gait_state
    dt, T = finite_config.horizon.dt, walking_gait.step_duration
    t_end = (np.arange(finite_config.horizon.n_samples) + 1) * dt
    # step under each sample end, by time: (time_in_gait + t) // T, heights 0, 0.05, 0.10, ...
    n = np.floor((time_in_gait + t_end) / T + 1e-9).astype(int)
    heights = np.array([walking_gait.height(k) for k in n])
    np.testing.assert_allclose(problem.com_ref[:, 2], finite_config.model.com_height + heights, atol=1e-12)
    assert gs.support[2] == 0.0 and heights.max() > 0.0  # the horizon does reach the first stair
