"""Controller behaviour: NaN state errors, fallback on an infeasible QP, the Plan's contents."""

from __future__ import annotations

import numpy as np
import pytest

from nmpc import NMPC, InvalidStateError, IPFState
from nmpc.model import cop_from_motion
from tests.conftest import initial_state


def test_nan_state_names_the_field():
    """NaN or inf in the measured state is an InvalidStateError (a ValueError) naming the field."""
    with pytest.raises(InvalidStateError, match="com_vel"):
        IPFState(np.zeros(3), np.array([0.0, np.nan, 0.0]), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="angles"):
        IPFState(np.zeros(3), np.zeros(3), np.array([np.inf, 0.0]), np.zeros(2))
    with pytest.raises(InvalidStateError, match="shape"):
        IPFState(np.zeros(2), np.zeros(3), np.zeros(2), np.zeros(2))


def test_plan_contents(finite_config, walking_gait):
    """A plan has DESIGN.md's arrays with the right shapes, and its CoP is eq. 1 of its own motion."""
    ctl = NMPC(finite_config, walking_gait)
    st, support = initial_state(finite_config, walking_gait)
    plan = ctl.solve(st, ctl.gait_state(0.0, support, 0), 0.0)
    n_h, n_f = 10, 2
    assert plan.com_pos.shape == (n_h, 3) and plan.com_vel.shape == (n_h, 3) and plan.com_acc.shape == (n_h, 3)
    assert plan.angles.shape == (n_h, 2) and plan.angle_acc.shape == (n_h, 2)
    assert plan.footholds.shape == (n_f, 3) and plan.cop.shape == (n_h, 2) and plan.slacks.shape == (4,)
    assert plan.dcm_offset.shape == (2,)
    assert plan.qp_status in ("converged", "max_iterations") and not plan.fallback
    assert plan.X.shape == (5 * n_h + 3 * n_f + 4,)
    m = finite_config.model
    cop0 = cop_from_motion(st.com, plan.com_acc[0], plan.angle_acc[0], support[2], m.mass, m.gravity,
                           (m.inertia_x, m.inertia_y))
    np.testing.assert_allclose(plan.cop[0], cop0)
    # the planned CoP lies in the soft box widened by the slacks
    rel = plan.cop - plan.cop_support[:, :2]
    assert np.all(rel[:, 0] <= 0.07 + plan.slacks[1] + 1e-6)
    assert np.all(rel[:, 0] >= -0.03 + plan.slacks[0] - 1e-6)
    assert np.all(np.abs(plan.dcm_offset - plan.dcm_bounds.mean(axis=1)) <= np.ptp(plan.dcm_bounds, axis=1) / 2 + 1e-9)


def test_infeasible_qp_falls_back(finite_config, walking_gait):
    """A QP made infeasible (hard CoP, huge velocity) is reported and the previous plan is reused."""
    cfg = finite_config.with_cop(soft=False)
    ctl = NMPC(cfg, walking_gait)
    st, support = initial_state(cfg, walking_gait)
    first = ctl.solve(st, ctl.gait_state(0.0, support, 0), 0.0)
    assert not first.fallback
    wild = IPFState(st.com, np.array([8.0, 6.0, 0.0]), st.angles, st.angle_rates)
    plan = ctl.solve(wild, ctl.gait_state(0.1, support, 0), 0.1)
    assert plan.qp_status == "failed" and plan.fallback
    assert ctl.qp_failures == 1 and ctl.fallbacks == 1
    # the fallback is the previous plan shifted by one sample
    np.testing.assert_allclose(plan.inputs[:-1], first.inputs[1:])


def test_weights_change_keeps_warm_start(finite_config, walking_gait):
    """set_weights changes the cost without losing the previous plan."""
    ctl = NMPC(finite_config, walking_gait)
    st, support = initial_state(finite_config, walking_gait)
    ctl.solve(st, ctl.gait_state(0.0, support, 0), 0.0)
    ctl.set_weights(finite_config.weights.scaled({"lambda_xi": 10.0}))
    assert ctl.previous is not None
    assert ctl.config.weights.lambda_xi == 5e9
