"""COMAN closed loop: the robot steps without falling; a push beyond its limits is a clean fall."""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest

from ipf_env.coman.simulation import SUPPORT_DEADBAND, ComanSimulation, run_coman
from ipf_env.core.pushes import Push
from ipf_env.core.scenario import load_scenario, parse_scenario
from nmpc.exceptions import ConfigError


def short(duration, pushes=(), tracking=None, **gait):
    return parse_scenario({"nmpc": "finite_feet", "plant": "coman", "duration": duration, "replan_period": 0.05,
                           "gait": {"step_duration": 0.8, "step_length": 0.0, "step_width": 0.145, **gait},
                           "pushes": [p.model_dump() for p in pushes], "tracking": tracking or {}})


SERVO = {"controller": "servo"}


@pytest.mark.slow
def test_stepping_in_place_does_not_fall():
    """A few seconds of stepping in place (default tracker, gait from t = 0): no fall, a step every
    0.8 s, the stance foot alternates."""
    r = run_coman(short(4.4))
    s = r.summary
    assert not s["fell"] and s["steps"] == 5 and s["qp_failures"] == 0 and s["wbc_failures"] == 0
    ys = [st["landed"][1] for st in r.steps]
    assert all(np.sign(ys[i]) != np.sign(ys[i + 1]) for i in range(len(ys) - 1))
    assert np.all(np.isfinite(r.trajectory["com"]))


def test_weight_shift_ends_over_the_stance_sole_at_rest():
    """Servos: after the 1.2 s double-support weight shift the CoM is above the first stance sole (the
    URDF box: x in [-0.07, 0.13] m, |y| <= 0.05 m about the ankle), nearly at rest."""
    sim = ComanSimulation(short(2.0, tracking=SERVO))
    st = sim.measured_state()
    rel = st.com[:2] - sim.support[:2]
    assert -0.07 < rel[0] < 0.13 and abs(rel[1]) < 0.05
    # nearly at rest: below 5 % of omega * w / 2 (0.33 m/s), the speed of a LIP released half a step
    # width from its support (measured 2026-12-16: 0.009 m/s)
    assert np.linalg.norm(st.com_vel[:2]) < 0.05 * sim.omega * 0.145 / 2
    assert sim.gait_time == pytest.approx(0.0) and sim.time == pytest.approx(1.2)


@pytest.mark.xfail(strict=True, reason="servo tracking error: the weight shift ends with the CoM 4.8 mm outside its "
                   "target, 0.7 mm beyond the ankle (measured 2026-12-16); the default tracker (the whole-body QP) "
                   "does not shift its weight but starts moving (test_start_moving_puts_the_dcm_on_the_gait_offset)")
def test_weight_shift_reaches_the_initial_dcm():
    """Servos: the weight shift's target is the periodic gait's initial DCM at rest: y = 0.0726 - w / (1 + e^{omega T})
    (3.6 mm inside the ankle); reached to 1 mm."""
    sim = ComanSimulation(short(2.0, tracking=SERVO))
    st = sim.measured_state()
    assert st.com[1] == pytest.approx(0.0726 - 0.145 / (1 + np.exp(sim.omega * 0.8)), abs=0.001)


@pytest.mark.slow
def test_large_push_is_a_clean_fall():
    """A 600 N push falls the robot: reported as a fall, no exception, no NaN in the outputs."""
    r = run_coman(short(4.0, (Push(time=2.4, duration=0.1, force=(600.0, 0.0, 0.0)),)))
    assert r.summary["fell"] and 2.4 < r.summary["fall_time"] < 4.0
    for key in ("com", "com_vel", "angles"):
        assert np.all(np.isfinite(r.trajectory[key]))


def test_shipped_coman_scenarios_load():
    """Every shipped COMAN scenario validates, including its tracking options."""
    for name in ("coman_step_in_place", "coman_walk", "coman_push_step_in_place", "coman_stairs",
                 "coman_passage_point_feet"):
        sc = load_scenario(name)
        assert sc.plant == "coman"
        sc.tracking_config()


def test_point_feet_torso_feedback_holds_the_flywheel():
    """Servo tracking on point feet: the passive ankle leaves the torso's world angle to the stance hip;
    without the world-frame loop it pitches far beyond the NMPC's +-10 deg, with it it stays within."""
    sc = load_scenario("coman_passage_point_feet")
    tilt = {}
    for k in (0.0, 1.0):
        servo = {"controller": "servo", "weight_shift_duration": 0.0, "lift": 0.04, "torso_feedback": k}
        gait = sc.gait.model_copy(update={"step_duration": 0.4})
        r = run_coman(sc.updated(**{"duration": 1.0, "tracking": servo, "gait": gait,
                                            "nmpc_overrides": {"cop": {"soft": False}}}))
        assert not r.summary["fell"]
        tilt[k] = float(np.degrees(np.abs(r.trajectory["angles"]).max()))
    assert tilt[0.0] > 15.0 and tilt[1.0] < 10.0


def _point_feet_stepping(duration, **tracking):
    sc = load_scenario("coman_passage_point_feet")
    gait = sc.gait.model_copy(update={"step_duration": 0.3, "step_length": 0.0, "terrain": ()})
    return sc.updated(duration=duration, scene="point_feet", passages=(), gait=gait,
                      tracking={**sc.tracking_options(), **tracking})


@pytest.mark.parametrize("feet", ["point", "finite"])
def test_start_moving_puts_the_dcm_on_the_gait_offset(feet):
    """The whole-body QP starts in motion (point feet must; the default on finite feet, as the IPF plants
    start): measured DCM c + v / omega equals the gait's initial DCM (to 3 mm)."""
    from nmpc.gait import periodic_initial_state

    sim = ComanSimulation(_point_feet_stepping(1.0) if feet == "point" else short(1.0), record=False)
    assert sim.tracking.controller == "wbc" and sim.gait_start == 0.0
    st = sim.measured_state()
    b0, _ = periodic_initial_state(sim.gait, sim.omega, sim.support, sim.controller.config.model.com_height)
    assert np.allclose(st.com[:2] + st.com_vel[:2] / sim.omega, b0[:2], atol=0.003)
    assert np.linalg.norm(st.com_vel[:2]) > 0.1  # it really moves


@pytest.mark.slow
def test_wbc_point_feet_steps_and_its_forces_match_mujoco():
    """The whole-body QP steps the point-foot robot in place; its contact force, from M, h and the
    contact Jacobian, matches the force MuJoCo's contact solver applies (independent computation)."""
    import mujoco

    sim = ComanSimulation(_point_feet_stepping(6.0), record=False)
    f6, errs = np.zeros(6), []
    while sim.time < 6.0 - 1e-9 and not sim.fell:
        sim.control_step()
        if 0.4 < sim.phase < 0.8:  # mid-stance: one contact
            d, g = sim.data, sim.wbc.sphere[sim.stance_side(sim.step_index)]
            F = np.zeros(3)
            for i in range(d.ncon):
                c = d.contact[i]
                if g in (c.geom1, c.geom2):
                    mujoco.mj_contactForce(sim.model, d, i, f6)
                    fw = c.frame.reshape(3, 3).T @ f6[:3]
                    F += fw if c.geom2 == g else -fw
            errs.append(sim.wbc.last_force - F)
    assert not sim.fell and sim.wbc.failures == 0
    rms = np.sqrt(np.mean(np.square(errs), axis=0)) / (sim.wbc.mass * 9.81)
    # the QP's contact model is rigid, MuJoCo's is soft (solref 0.02 s): the two agree to a few
    # per cent of the weight on every axis (measured 2026-12-16: 0.3 / 0.1 / 1.5 %)
    assert len(errs) > 20 and np.all(rms < 0.05)


@pytest.mark.slow
def test_point_feet_pass_the_passage_and_climb_the_stair():
    """The paper's Fig. 8 on the robot (shipped scenario, 14 s): the point-foot COMAN walks under the
    0.91 m ceiling without touching it, climbs the 2 cm stair at x = 2 m and walks on without falling."""
    sc = load_scenario("coman_passage_point_feet")
    r = run_coman(sc)
    s, tr = r.summary, r.trajectory
    assert not s["fell"] and s["ceiling_touches"] == 0 and s["wbc_failures"] == 0
    x, y = tr["com"][:, 0], tr["com"][:, 1]
    under = (x > 0.4) & (x < 1.6)
    assert under.sum() > 100 and np.all(np.abs(y[under]) < 0.45)  # the ceiling spans |y| <= 0.5 m
    assert np.abs(y).max() < 0.4  # lateral drift over the 14 s (measured 2026-12-16: 0.23 m with one QP per 4 ms)
    assert x[-1] > 3.0
    on_top = [st for st in r.steps if st["support"][0] > 2.1]
    assert len(on_top) > 10 and all(abs(st["support"][2] - 0.02) < 0.01 for st in on_top)


@pytest.mark.slow
@pytest.mark.parametrize("force", [(100.0, 0.0, 0.0), (0.0, 50.0, 0.0)])
def test_point_feet_recover_from_a_push(force):
    """Point feet keep stepping, hip and height strategies (paper Sec. IV-B): a 0.1 s push while stepping
    in place at T = 0.3 s (measured limits at this onset: 170 N forward, 80 N to the left) is recovered."""
    sc = _point_feet_stepping(5.0).model_copy(update={"pushes": (Push(time=2.0, duration=0.1, force=force),)})
    r = run_coman(sc)
    assert not r.summary["fell"] and r.summary["wbc_failures"] == 0
    # the push acted as an impulse: against the unpushed run, the CoM velocity along it has
    # changed by F dt / m at the end of the push (momentum balance; the controller's reaction
    # within the 0.1 s is the tolerance)
    axis = int(np.argmax(np.abs(force)))
    t0, v0 = _unpushed_point_feet_run()
    t, v = r.trajectory["t"], r.trajectory["com_vel"][:, axis]
    extra = (np.interp(2.1, t, v) - np.interp(2.0, t, v)) - (np.interp(2.1, t0, v0[:, axis]) - np.interp(2.0, t0, v0[:, axis]))
    assert extra == pytest.approx(force[axis] * 0.1 / 31.46, rel=0.3)


@functools.lru_cache(maxsize=1)
def _unpushed_point_feet_run():
    r = run_coman(_point_feet_stepping(2.2))
    return r.trajectory["t"], r.trajectory["com_vel"]


def test_wbc_period_and_the_joint_feedback_between_solves():
    """``tracking.wbc.period``: one QP at least every period, and one as soon as a foot touches down or
    lifts off; it must be a multiple of the physics step (the error names the field). The actuators
    apply exactly the QP's torques at a solve and, between solves, those torques plus the servo gains'
    PD about the motion the QP predicted (q0 + qd0 t + qdd t^2 / 2): MuJoCo's own actuator forces
    checked against that formula."""
    from nmpc.exceptions import ConfigError

    with pytest.raises(ConfigError, match="tracking.wbc.period"):
        ComanSimulation(_point_feet_stepping(0.2, wbc={"period": 0.003}))
    sim = ComanSimulation(_point_feet_stepping(0.6, wbc={"period": 0.008}), record=False)
    tracker, d = sim.tracking_controller, sim.data
    ad, aq = sim.wbc.act_dof, sim.wbc.act_qpos
    kp = sim.tracker._kp["L"][0]  # the model's leg servo gain (600) before it became the feedback
    solves, checked = [], 0
    state = {}
    solve = tracker.solve

    def recorded():
        solve()
        solves.append((sim.tick, tracker._feet_down))
        state.update(q0=d.qpos[aq].copy(), qd0=d.qvel[ad].copy(), qdd=sim.wbc.last_qdd[ad].copy(), tau=tracker._tau.copy())

    tracker.solve = recorded
    step2 = mujoco.mj_step2

    def check(model, data):
        nonlocal checked
        step2(model, data)
        t = (sim.tick - solves[-1][0]) * sim.h
        q_d = state["q0"] + state["qd0"] * t + 0.5 * state["qdd"] * t * t
        qd_d = state["qd0"] + state["qdd"] * t
        # actuator_force of this step was computed at the state before integration (q, qd of step1)
        expected = state["tau"] + tracker.kp * (q_d - q_prev[0]) + tracker.kd * (qd_d - q_prev[1])
        lim = model.actuator_forcerange
        np.testing.assert_allclose(data.actuator_force, np.clip(expected, lim[:, 0], lim[:, 1]), atol=1e-9)
        checked += 1

    q_prev = [None, None]
    step1 = mujoco.mj_step1

    def remember(model, data):
        step1(model, data)
        q_prev[0], q_prev[1] = data.qpos[aq].copy(), data.qvel[ad].copy()

    import ipf_env.coman.simulation as simulation_module
    wrapped = type("M", (), {"__getattr__": lambda self, n: getattr(mujoco, n), "mj_step1": staticmethod(remember),
                             "mj_step2": staticmethod(check)})()
    simulation_module.mujoco = wrapped
    try:
        while sim.time < 0.6 - 1e-9 and not sim.fell:
            sim.control_step()
    finally:
        simulation_module.mujoco = mujoco
    gain = sim.tracking.wbc.joint_feedback
    assert kp == pytest.approx(600.0) and np.allclose(tracker.kp[sim.ix.act_leg["L"]], gain * 600.0)
    ticks_ = [s[0] for s in solves]
    assert checked == sim.tick and not sim.fell
    assert max(np.diff(ticks_)) <= 4  # 8 ms
    events = [b for a, b in zip(solves, solves[1:]) if b[0] - a[0] < 4]
    assert events and all(e[1] != p[1] for p, e in zip(solves, solves[1:]) if e[0] - p[0] < 4)


def test_wbc_needs_no_weight_shift():
    from nmpc.exceptions import ConfigError

    with pytest.raises(ConfigError, match="weight_shift_duration"):
        ComanSimulation(_point_feet_stepping(1.0, weight_shift_duration=0.5))


@pytest.mark.slow
def test_wbc_finite_feet_steps_with_the_cop_on_the_sole_where_planned():
    """The whole-body QP on the box feet (4 corner forces per foot): stepping in place does not fall,
    and in single support the CoP that MuJoCo's contact forces realise (an independent computation)
    is on the sole and within a few cm of the plan's."""
    sc = short(4.0).updated(**{"tracking": {"controller": "wbc", "weight_shift_duration": 0.0,
                                                    "start_moving": True}})
    sim = ComanSimulation(sc, record=False)
    assert not sim.wbc.point_feet
    errs = []
    while sim.time < 4.0 - 1e-9 and not sim.fell:
        sim.control_step()
        stance = sim.stance_side(sim.step_index)
        if 0.3 < sim.phase < 0.9 and sim.in_contact(stance) and not sim.in_contact("L" if stance == "R" else "R"):
            k = sim.plan.interval(sim.time - sim.plan.time)
            cop = sim.measured_cop() - sim.support[:2]
            assert -0.075 < cop[0] < 0.135 and abs(cop[1]) < 0.055  # the sole: x in [-0.07, 0.13], |y| <= 0.05
            errs.append(sim.measured_cop() - sim.plan.cop[k, :2])
    assert not sim.fell and sim.wbc.failures == 0 and len(errs) > 10
    assert np.sqrt(np.mean(np.square(errs), axis=0)).max() < 0.03


def test_fall_rule():
    """Documented rule (coman_simulation): fallen when the pelvis is less than 0.25 m above the
    support, the trunk tilts more than 0.7 rad, the whole-body CoM is more than 0.45 m from the
    support horizontally, or the state is not finite. Checked on poses set by hand (MuJoCo's
    kinematics give the CoM and the tilt)."""
    import mujoco

    sim = ComanSimulation(short(2.0), record=False)
    m, d = sim.model, sim.data
    q0 = d.qpos.copy()
    support = np.asarray(sim._support, float)
    root = sim.ix.root_body

    def pose(dx=0.0, dy=0.0, pelvis_height=None, tilt=0.0):
        d.qpos[:] = q0
        d.qvel[:] = 0.0
        if tilt:
            mujoco.mju_axisAngle2Quat(d.qpos[3:7], np.array([1.0, 0.0, 0.0]), tilt)
        mujoco.mj_forward(m, d)
        off = d.subtree_com[root][:2] - support[:2]
        d.qpos[0] += dx - off[0]
        d.qpos[1] += dy - off[1]
        if pelvis_height is not None:
            d.qpos[2] += support[2] + pelvis_height - d.xpos[root, 2]
        mujoco.mj_forward(m, d)
        return sim._fallen()

    assert not pose() and not pose(0.44) and not pose(0.0, -0.44) and not pose(0.3, 0.3)  # 0.42 m
    assert pose(0.46) and pose(0.0, 0.46) and pose(0.33, -0.33)  # 0.467 m: the distance, not each axis
    assert not pose(pelvis_height=0.26) and pose(pelvis_height=0.24)
    assert not pose(tilt=0.69) and pose(tilt=0.71) and pose(tilt=-0.71)
    d.qvel[0] = np.nan
    assert sim._fallen()


def test_a_failed_whole_body_qp_keeps_the_torques_and_is_counted():
    """A QP the solver cannot solve (here: every solve of one 10 ms period fails, the way an infeasible
    contact set would) is counted, the actuators keep the previous torques with the feedback holding the
    current motion, nothing raises, and the next solve takes over again."""
    import ipf_env.coman.qp_problem as qp_problem

    sim = ComanSimulation(short(1.0), record=False)
    tracker = sim.tracking_controller
    sim.control_step()
    before = tracker._tau.copy()
    solve = qp_problem.daqp.solve
    qp_problem.daqp.solve = lambda *a, **k: (np.full(a[0].shape[0], np.nan), 0.0, -1, {})
    try:
        tracker.solve()
    finally:
        qp_problem.daqp.solve = solve
    assert sim.wbc.failures == 1
    np.testing.assert_array_equal(tracker._tau, before)
    # no predicted acceleration: the commands are the held torques plus the feedback about the current
    # motion, tau + K_p (q_0 + qd_0 t) + K_d qd_0 (MuJoCo subtracts K_p q + K_d qd)
    d, qp = sim.data, sim.wbc
    q0, qd0 = d.qpos[qp.act_qpos], d.qvel[qp.act_dof]
    t = np.arange(tracker.period_ticks)[:, None] * sim.h
    expected = before + tracker.kp * (q0 + qd0 * t) + tracker.kd * qd0
    np.testing.assert_allclose(tracker._ctrl, expected, rtol=1e-12, atol=1e-9)
    while sim.time < 1.0 - 1e-9:
        sim.control_step()
    assert not sim.fell and sim.wbc.failures == 1 and tracker.summary() == {"wbc_failures": 1}


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["wbc", "servo"])
def test_a_short_push_is_recovered_by_either_tracker(controller):
    """Stepping in place, 90 N forward for 0.1 s at mid-step (gait time 1.2 s) is recovered by both
    trackers (measured limits at this phase: QP 180 N, servos 135 N); 600 N is a clean fall for both."""
    tracking = {"controller": controller}
    for force, falls in ((90.0, False), (600.0, True)):
        sim = ComanSimulation(short(4.0, tracking=tracking), record=False)
        t0 = sim.gait_start + 1.2
        sim.reset((Push(time=t0, duration=0.1, force=(force, 0.0, 0.0)),))
        while sim.time < sim.gait_start + 3.5 - 1e-9 and not sim.fell:
            sim.control_step()
        assert sim.fell == falls, (controller, force)


def test_physics_timestep_option():
    """``tracking.physics_timestep``: 5 ms under the whole-body QP unless set, the model's 2 ms under the
    servos (the swing settling for 10 % / 20 % of the swing); MuJoCo integrates with it, every period is
    counted in it (the robot steps in place at 5 ms, a step every 0.8 s), and a step that a period is not
    a multiple of is refused."""
    from ipf_env.core.tracking_config import TrackingConfig
    from nmpc import ConfigError

    assert (TrackingConfig().physics_timestep, TrackingConfig().settle_fraction) == (0.005, 0.1)
    assert (TrackingConfig(**SERVO).physics_timestep, TrackingConfig(**SERVO).settle_fraction) == (0.002, 0.2)
    assert TrackingConfig(settle_fraction=0.2).settle_fraction == 0.2
    assert ComanSimulation(short(0.1, tracking=SERVO)).model.opt.timestep == 0.002  # the MJCF's
    assert ComanSimulation(short(0.1, tracking={"physics_timestep": 0.002})).model.opt.timestep == 0.002
    sim = ComanSimulation(short(1.7))
    assert sim.model.opt.timestep == 0.005
    assert (sim.replan_ticks, sim.ik_ticks, sim.step_ticks) == (10, 2, 160)
    while sim.time < 1.7 - 1e-9 and not sim.fell:
        sim.control_step()
    assert not sim.fell
    assert [round(s["t_end"], 6) for s in sim.steps] == [0.8, 1.6]
    assert sim.data.time == pytest.approx(sim.time, abs=1e-9)  # MuJoCo's own clock, in 5 ms steps
    with pytest.raises(ConfigError, match="multiple of the integration step 0.004"):
        ComanSimulation(short(1.0, tracking={"physics_timestep": 0.004}))  # 10 ms periods: 2.5 steps


def test_a_scenario_file_without_replan_period_replans_at_20_hz(tmp_path):
    """A new scenario file that leaves out ``replan_period`` gets the envs' 0.05 s: the robot
    stepping in place recovers a 60 N, 0.1 s push to the left at 3.05 s (at 0.1 s it falls)."""
    path = tmp_path / "push_left.yaml"
    path.write_text("nmpc: finite_feet\nplant: coman\nduration: 5.0\n"
                    "gait: {step_duration: 0.8, step_length: 0.0, step_width: 0.145}\n"
                    "pushes: [{time: 3.05, duration: 0.1, force: [0.0, 60.0, 0.0]}]\n")
    scenario = load_scenario(path)
    assert scenario.replan_period == 0.05
    assert not run_coman(scenario).summary["fell"]


def test_a_mistyped_tracking_key_in_a_file_names_the_file_the_path_and_the_allowed_names(tmp_path):
    path = tmp_path / "typo.yaml"
    path.write_text("nmpc: finite_feet\nplant: coman\nduration: 1.0\ntracking: {wbc: {w_coop: 3.0}}\n")
    with pytest.raises(ConfigError) as e:
        load_scenario(path)
    message = str(e.value)
    assert str(path) in message and "tracking.wbc.w_coop" in message and "w_cop" in message.split("allowed:")[1]


def _landing(duration, **tracking):
    return short(duration, tracking={"landing": "contact", **tracking})


def test_contact_landing_ends_a_step_at_an_early_touchdown():
    """``landing: contact``: a swing that reaches the ground 0.1 s before the planned end ends its
    step on that contact (the NMPC's clock follows: the next step starts there)."""
    r = run_coman(_landing(2.0, land_early=0.1))
    steps = r.steps
    assert not r.summary["fell"] and len(steps) >= 2
    for s in steps:
        assert s["touched_down"] and -0.12 < s["lateness_s"] < -0.03, s
    # the next step lasts T from the touchdown, not from n T
    early = steps[1]["lateness_s"]
    assert steps[1]["t_end"] - steps[0]["t_end"] == pytest.approx(0.8 + early, abs=0.011)


def test_contact_landing_waits_for_a_late_touchdown_up_to_the_bound():
    """The first foothold is planned 1 cm above the floor: the reference reaches it 20 ms early,
    keeps descending at 0.15 m/s and the step waits for the contact (bounded by max_lateness)."""
    slow = {"landing": "contact", "touchdown_velocity": 0.15}
    waits = run_coman(short(1.2, tracking={**slow, "max_lateness": 0.2}, step_heights=[0.0, 0.01, 0.0]))
    first = waits.steps[0]
    assert first["touched_down"] and 0.02 < first["lateness_s"] < 0.1, first
    bounded = run_coman(short(1.2, tracking={**slow, "max_lateness": 0.01}, step_heights=[0.0, 0.01, 0.0]))
    assert not bounded.steps[0]["touched_down"] and bounded.steps[0]["lateness_s"] == pytest.approx(0.01, abs=0.006)


def test_contact_landing_puts_the_support_where_a_foot_landed_off_target():
    """A swing tracked loosely (the swing gains 40 / 12 instead of 2500 / 100) lands 8 mm off its
    planned foothold; every NMPC solve on the landed foot gets that sole as measured (ankle xy, sole
    height; within the 2 mm it may move before the support follows) as its support."""
    sim = ComanSimulation(_landing(1.2, wbc={"kp_swing": 40.0, "kd_swing": 12.0}))
    solve, seen = sim.controller.solve, []

    def spy(state, gs, t):
        stance = sim.stance_side(sim.step_index)
        if sim.step_index >= 1 and sim.in_contact(stance):
            a = sim.data.site_xpos[sim.ix.ankle_site[stance]]
            sole = sim.data.site_xpos[sim.ix.sole_site[stance]]
            seen.append(np.abs(np.asarray(gs.support) - np.array([a[0], a[1], sole[2]])).max())
        return solve(state, gs, t)

    sim.controller.solve = spy
    while sim.time < 1.2 and not sim.fell:
        sim.control_step()
    assert not sim.fell and len(seen) >= 2
    assert max(seen) <= SUPPORT_DEADBAND
    assert sim.steps[0]["landing_error_m"] > 0.005  # it did land off target


def test_comanpush_v1_is_v0_with_contact_landing():
    """ComanPush-v1 with ``tracking={"landing": "clock"}`` is ComanPush-v0, bit for bit; its default
    lands by contact."""
    import gymnasium as gym

    def rollout(env_id, **kwargs):
        env = gym.make(env_id, **kwargs)
        obs, _ = env.reset(seed=4)
        out = [obs]
        rng = np.random.default_rng(4)
        for _ in range(30):
            obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            out.append(obs)
        return np.array(out), env.unwrapped.sim.tracking.landing

    v0, landing0 = rollout("ipf_env/ComanPush-v0")
    v1_clock, _ = rollout("ipf_env/ComanPush-v1", tracking={"landing": "clock"})
    v1, landing1 = rollout("ipf_env/ComanPush-v1")
    assert (landing0, landing1) == ("clock", "contact")
    assert np.array_equal(v0, v1_clock) and not np.array_equal(v0, v1)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["coman_step_in_place", "coman_walk", "coman_push_step_in_place", "coman_stairs",
                                  "coman_passage_point_feet"])
def test_every_shipped_coman_scenario_passes_with_contact_landing(name):
    """ComanPush-v1's landing (``tracking.landing: contact``) on every shipped robot scenario: no
    fall, every step ended by a touchdown; the point feet stay under the 1 m wide ceiling."""
    sc = load_scenario(name)
    r = run_coman(sc.updated(tracking={**sc.tracking_options(), "landing": "contact"}))
    assert not r.summary["fell"]
    assert all(s["touched_down"] for s in r.steps)
    if sc.passages:
        com = r.trajectory["com"]
        under = (com[:, 0] > 0.4) & (com[:, 0] < 1.6)
        assert under.any() and np.abs(com[under, 1]).max() < 0.4 and r.summary["ceiling_touches"] == 0
