"""Controller behaviour: NaN state errors, fallback on an infeasible QP, the Plan's contents."""

from __future__ import annotations

import numpy as np
import pytest

from nmpc import NMPC, InvalidStateError, IPFState
from tests.conftest import initial_state


def eq1_cop(plan, state, config) -> np.ndarray:
    """Eq. 1 written out, on the motion recursed from the plan's inputs with eq. 2 (not the
    prediction matrices): the CoP of interval i from the state at its start and its input, (N_h, 2)."""
    m, dt, n_h = config.model, config.horizon.dt, config.horizon.n_samples
    u = plan.X[: 5 * n_h].reshape(5, n_h).T  # (N_h, 5): cdd_x, cdd_y, cdd_z, thdd_r, thdd_p
    c, v = state.com.copy(), state.com_vel.copy()
    out = np.empty((n_h, 2))
    for i in range(n_h):
        ax, ay, az, ar, ap = u[i]
        d = plan.cop_support[i]
        gz = m.gravity + az
        out[i] = (c[0] - (c[2] - d[2]) * ax / gz - m.inertia_y * ap / (m.mass * gz),
                  c[1] - (c[2] - d[2]) * ay / gz + m.inertia_x * ar / (m.mass * gz))
        c, v = c + v * dt + 0.5 * u[i, :3] * dt * dt, v + u[i, :3] * dt
    return out


def test_nan_state_names_the_field():
    """NaN or inf in the measured state is an InvalidStateError (a ValueError) naming the field."""
    with pytest.raises(InvalidStateError, match="com_vel"):
        IPFState(np.zeros(3), np.array([0.0, np.nan, 0.0]), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="angles"):
        IPFState(np.zeros(3), np.zeros(3), np.array([np.inf, 0.0]), np.zeros(2))
    with pytest.raises(InvalidStateError, match="shape"):
        IPFState(np.zeros(2), np.zeros(3), np.zeros(2), np.zeros(2))


def test_plan_contents(finite_config, walking_gait):
    """A plan has the documented arrays (docs/nmpc.md) with the right shapes, and its CoP is eq. 1 of its own motion."""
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
    np.testing.assert_allclose(plan.cop, eq1_cop(plan, st, finite_config), atol=1e-12)
    np.testing.assert_allclose(plan.cop_support[0], support)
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


def test_the_same_weights_again_keep_the_qp_builders(finite_config, walking_gait):
    """An env's reset applies its base weights every episode: the same weights keep the cached QP
    builders (the same objects), other weights rebuild them for the new H when used; the builders of
    one weight set share its scaling, which is what a builder of its own computes."""
    from nmpc.mpc_qp import QPBuilder

    ctl = NMPC(finite_config, walking_gait)
    st, support = initial_state(finite_config, walking_gait)
    gs = ctl.gait_state(0.0, support, 0)
    ctl.solve(st, gs, 0.0)
    _, b0 = ctl._structure(gs)
    ctl.set_weights(finite_config.weights.scaled({}))
    assert ctl._structure(gs)[1] is b0
    ctl.set_weights(finite_config.weights.scaled({"lambda_xi": 10.0}))
    structure, b1 = ctl._structure(gs)
    assert b1 is not b0 and not np.array_equal(b1.T, b0.T)
    own = QPBuilder(structure, ctl.H)
    c = own._cop_row0  # the CoP rows below are written per iterate
    assert np.array_equal(b1.T, own.T) and np.array_equal(b1.G[:c], own.G[:c])
    # another timing of the same weight set: the same scaling object, its own linear rows
    _, b2 = ctl._structure(ctl.gait_state(0.35, support, 0))
    assert b2.T is b1.T and b2 is not b1


def test_weights_change_keeps_warm_start(finite_config, walking_gait):
    """set_weights changes the Hessian by exactly the weight change of eq. 4 and the next plan with
    it, and keeps the previous plan as the warm start."""
    from nmpc.mpc_problem import DecisionLayout

    ctl = NMPC(finite_config, walking_gait)
    st, support = initial_state(finite_config, walking_gait)
    ctl.solve(st, ctl.gait_state(0.0, support, 0), 0.0)
    previous, H0 = ctl.previous, ctl.H.copy()
    w0 = finite_config.weights
    ctl.set_weights(w0.scaled({"lambda_xi": 10.0, "gamma_cx": 100.0}))
    assert ctl.previous is previous
    assert ctl.config.weights.lambda_xi == pytest.approx(10 * w0.lambda_xi)
    lay = DecisionLayout(10, 2)
    dH = ctl.H - H0
    expected = np.zeros_like(dH)
    expected[lay.acc(0), lay.acc(0)] = 99 * w0.gamma_cx * np.eye(10)  # gamma/2 |cdd_x|^2: gamma I in H
    expected[lay.slack, lay.slack] = 9 * w0.lambda_xi * np.eye(4)
    np.testing.assert_allclose(dH, expected, rtol=1e-12, atol=1e-9 * np.abs(H0).max())
    # the plan changes: a heavier x-acceleration weight gives smaller x accelerations
    gs = ctl.gait_state(0.05, support, 0)
    new = ctl.solve(st, gs, 0.05)
    old_ctl = NMPC(finite_config, walking_gait)
    old_ctl.solve(st, old_ctl.gait_state(0.0, support, 0), 0.0)
    old = old_ctl.solve(st, old_ctl.gait_state(0.05, support, 0), 0.05)
    assert np.abs(new.com_acc[:, 0]).sum() < np.abs(old.com_acc[:, 0]).sum()


def _plans(ctl, st, support, times):
    out = []
    for t in times:
        plan = ctl.solve(st, ctl.gait_state(t, support, 0), t)
        out.append(plan.X.copy())
    return out


def test_controllers_share_structures_without_changing_plans(finite_config, walking_gait):
    """The problem structures are shared by the controllers of one process (a sweep builds each once):
    a second controller reuses the first one's, its plans bit for bit those of a controller that
    built its own, and a structural change (another step range) gets structures of its own."""
    import nmpc.controller as controller

    controller._SHARED_STRUCTURES.clear()
    st, support = initial_state(finite_config, walking_gait)
    times = [0.0, 0.05, 0.1, 0.35]
    first = NMPC(finite_config, walking_gait)
    cold = _plans(first, st, support, times)
    second = NMPC(finite_config, walking_gait)
    assert second._shared is first._shared
    warm = _plans(second, st, support, times)
    gs = second.gait_state(0.35, support, 0)
    assert second._structure(gs)[0] is first._structure(gs)[0]
    for a, b in zip(cold, warm):
        assert np.array_equal(a, b)
    # the shared structure is what build_structure gives on its own
    from nmpc.mpc_problem import build_structure

    own = build_structure(finite_config, walking_gait, gs.time_remaining, gs.side, second.pred)
    shared = second._structure(gs)[0]
    assert np.array_equal(own.A_lin, shared.A_lin) and np.array_equal(own.lin_bounds, shared.lin_bounds)
    other = finite_config.model_copy(update={"limits": finite_config.limits.model_copy(
        update={"step_x": finite_config.limits.step_x.model_copy(update={"high": 0.2})})})
    assert NMPC(other, walking_gait)._shared is not first._shared


def test_a_reset_controller_plans_as_a_new_one(finite_config, walking_gait):
    """Two remaining times that round to the same microsecond (a clock's 70 ticks of 5 ms against the
    replan grid's 0.35 s) share a structure within one run of a controller; after a reset it plans the
    other as a new controller does, bit for bit (before 0.7.0 it kept the first one's structure, and
    a sweep's results depended on how its episodes fell to the worker processes)."""
    a, b = 70 * 0.005, 0.35
    assert a != b and round(a * 1e6) == round(b * 1e6)
    st, support = initial_state(finite_config, walking_gait)

    def plan(ctl, t_rem):
        ctl.reset()
        return ctl.solve(st, ctl.gait_state(0.45, support, 0, t_rem, 0.8 - t_rem), 0.45).X

    seasoned = NMPC(finite_config, walking_gait)
    plan(seasoned, a)
    for t_rem in (b, a):
        assert np.array_equal(plan(seasoned, t_rem), plan(NMPC(finite_config, walking_gait), t_rem))
    assert not np.array_equal(plan(seasoned, a), plan(seasoned, b))


def test_plan_sample_integrates_the_planned_accelerations(finite_config, walking_gait):
    """Plan.sample is eq. 2 in continuous time: from the measured state, each interval's constant
    acceleration integrated in closed form up to the sampled instant, past the horizon the last
    one held."""
    ctl = NMPC(finite_config, walking_gait)
    st, support = initial_state(finite_config, walking_gait)
    plan = ctl.solve(st, ctl.gait_state(0.0, support, 0), 0.0)
    u = plan.inputs  # (N_h, 5)
    dt, n_h = plan.dt, u.shape[0]
    for target in (0.0, 0.037, 0.1, 0.55, 0.999, n_h * dt + 0.13):
        x = np.concatenate([st.com, st.angles])
        v = np.concatenate([st.com_vel, st.angle_rates])
        t, k = 0.0, 0
        while t < target - 1e-12:
            d = target - t if k == n_h - 1 else min(dt, target - t)
            x, v, t, k = x + v * d + 0.5 * u[k] * d * d, v + u[k] * d, t + d, k + 1
        pos, vel, acc = plan.sample(target)
        np.testing.assert_allclose(pos, x, rtol=0, atol=1e-12, err_msg=f"position at {target}")
        np.testing.assert_allclose(vel, v, rtol=0, atol=1e-12, err_msg=f"velocity at {target}")
        np.testing.assert_array_equal(acc, u[min(int(target / dt + 1e-9), n_h - 1)])


def test_problem_vectors_follow_the_weights_of_each_call(finite_config, walking_gait):
    """build_problem reads the weights of each call: alternating two weight sets (alpha and beta
    rescaled) gives each its own cost gradient, bit for bit the one of a first call, and the two
    differ."""
    from tests.conftest import problem_at

    st, _ = initial_state(finite_config, walking_gait)
    other = finite_config.with_weights(finite_config.weights.scaled({"alpha_cx": 50.0, "beta_cy": 7.0}))
    g = {}
    for _ in range(2):
        for name, cfg in (("table2", finite_config), ("other", other)):
            _, p = problem_at(cfg, walking_gait, 0.3, st)
            if name in g:
                assert np.array_equal(p.g, g[name])
            g[name] = p.g.copy()
    assert not np.array_equal(g["table2"], g["other"])


def test_a_cop_offset_moves_the_bounds_and_the_plans_cop(finite_config, walking_gait):
    """``GaitState.cop_offset``: the plan's CoP is eq. 1 of its own motion plus the offset (a hand
    computation), and that CoP, not the model's, lies in the soft box widened by the slacks."""
    import dataclasses

    from nmpc.exceptions import ConfigError

    ctl = NMPC(finite_config, walking_gait)
    st, support = initial_state(finite_config, walking_gait)
    gs = ctl.gait_state(0.3, support, 0)
    n_h = finite_config.horizon.n_samples
    offset = np.column_stack([np.linspace(0.0, 0.06, n_h), np.full(n_h, -0.03)])
    plan = ctl.solve(st, dataclasses.replace(gs, cop_offset=offset), 0.3)
    ctl.reset()
    plain = ctl.solve(st, gs, 0.3)
    np.testing.assert_allclose(plan.cop, eq1_cop(plan, st, finite_config) + offset, atol=1e-12)
    rel = plan.cop - plan.cop_support[:, :2]
    assert np.all(rel[:, 0] <= 0.07 + plan.slacks[1] + 1e-6) and np.all(rel[:, 0] >= -0.03 + plan.slacks[0] - 1e-6)
    assert np.all(rel[:, 1] <= 0.05 + plan.slacks[3] + 1e-6) and np.all(rel[:, 1] >= -0.05 + plan.slacks[2] - 1e-6)
    assert not np.allclose(plan.X, plain.X)  # the offset changed the plan
    with pytest.raises(ConfigError, match="cop_offset"):
        ctl.solve(st, dataclasses.replace(gs, cop_offset=np.zeros((n_h - 1, 2))), 0.3)
