"""Closed-loop simulation of the NMPC on the MuJoCo COMAN (``plant: coman``).

The NMPC runs on the *measured* state: whole-body CoM (``subtree_com`` of the pelvis) and
its velocity, torso roll/pitch and rates, the stance foot's ankle position. Between two
solves a tracker (:mod:`ipf_env.coman.trackers`: the torque-level whole-body QP, the default,
or position servos on the IK solution of :mod:`ipf_env.coman.tracking`) realises the plan.
Pushes are ``xfrc_applied`` on the pelvis.

Timeline: the simulation clock starts at 0 with the robot in the ``home`` keyframe (both
feet flat, knees bent). With the QP the gait starts at once, with the CoM velocity that puts
the DCM on the gait's initial offset (``tracking.start_moving``); the servos first shift the
weight in double support onto the first stance foot, reaching that offset at rest, and the gait
starts at ``tracking.weight_shift_duration`` (1.2 s; ``gait_start``). Pushes and outputs use the
simulation clock. With adaptive step timing a step ends when the plan says or at touchdown
(:class:`~ipf_env.core.step_clock.StepClock`).
:class:`ComanSimulation` advances one control period per :meth:`control_step`, like
:class:`~ipf_env.ipf.simulation.IPFSimulation`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import mujoco
import numpy as np
from tqdm.auto import tqdm

from ipf_env.coman.estimation import estimated_state
from ipf_env.coman.leg_momentum import LegMomentum
from ipf_env.coman.model import OTHER, ComanIndex, index_model, scene_path
from ipf_env.coman.perturbation import Perturbation
from ipf_env.coman.references import joint_targets
from ipf_env.coman.sensing import Sensing
from ipf_env.coman.startup import start_moving, weight_shift
from ipf_env.coman.swing import SwingGenerator, SwingParameters
from ipf_env.coman.trackers import Tracker, make_tracker
from ipf_env.coman.tracking import SwingFoot, WholeBodyTracker, roll_pitch
from ipf_env.core.protocol import ticks
from ipf_env.core.pushes import Push, force_at
from ipf_env.core.randomization import Conditions
from ipf_env.core.results import Recorder, SimulationResult
from ipf_env.core.scenario import Scenario
from ipf_env.core.step_clock import StepClock
from ipf_env.core.summary import RECORD_PERIOD, summarize
from ipf_env.core.tracking_config import TrackingConfig
from nmpc import NMPC, IPFState
from nmpc.exceptions import ConfigError

#: Fall criteria: pelvis height above the support, torso tilt, CoM distance from the support.
FALL_PELVIS_HEIGHT = 0.25  # m
FALL_TILT = 0.7  # rad
FALL_DISTANCE = 0.45  # m
#: landing: contact: the largest tilt (sine) of a box foot that counts as landed flat
LANDED_TILT = 0.03
#: landing: contact: how far the flat stance sole moves (any axis) before the support follows it, m
SUPPORT_DEADBAND = 0.002


def default_scene(scenario: Scenario, point_feet: bool) -> str:
    if scenario.scene:
        return scenario.scene
    if point_feet:
        return "passage" if scenario.passages else "point_feet"
    if any(h != 0.0 for h in scenario.gait.step_heights) or any(h != 0.0 for _, h in scenario.gait.terrain):
        return "stairs"
    return "flat"


class ComanSimulation:
    """The NMPC in closed loop with the MuJoCo COMAN (see module docstring)."""

    def __init__(self, scenario: Scenario, controller: NMPC | None = None, record: bool = True,
                 tracking: TrackingConfig | None = None, randomized: bool = False) -> None:
        """``randomized``: each :meth:`reset` may take :class:`~ipf_env.core.randomization.Conditions`
        for the simulated robot, the controller keeping a nominal model and reading a noisy, delayed
        measurement (:mod:`ipf_env.coman.sensing`); otherwise the controller reads the simulation."""
        self.scenario = scenario
        self.mode = "coman"
        cfg = scenario.nmpc_config()
        point = cfg.cop.x.low == cfg.cop.x.high and cfg.cop.y.low == cfg.cop.y.high
        self.scene = default_scene(scenario, point)
        self.model = mujoco.MjModel.from_xml_path(str(scene_path(self.scene)))
        self.data = mujoco.MjData(self.model)
        self._fall_views = None  # (data, views of its buffers) for _fallen
        self.ix: ComanIndex = index_model(self.model)
        self._side_geoms = {s: frozenset(int(g) for g in self.ix.foot_geoms[s]) for s in ("L", "R")}
        self._foot_body = {s: int(self.model.site_bodyid[self.ix.sole_site[s]]) for s in ("L", "R")}
        self._foot_geom_set = self._side_geoms["L"] | self._side_geoms["R"]
        self._ceiling = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "ceiling")  # -1: no ceiling
        self._ceiling_geoms = frozenset((self._ceiling,)) if self._ceiling >= 0 else frozenset()
        key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key < 0:
            raise ConfigError(f"scene {self.scene!r} has no 'home' keyframe")
        self.key = key
        self.home_qpos = self.model.key_qpos[key].copy()
        self.home_ctrl = self.model.key_ctrl[key].copy()
        # The NMPC's pendulum height is the whole-body CoM height of the home posture.
        kin = mujoco.MjData(self.model)
        kin.qpos[:] = self.home_qpos
        mujoco.mj_kinematics(self.model, kin)
        mujoco.mj_comPos(self.model, kin)
        self.home_com_height = float(kin.subtree_com[self.ix.root_body][2] - kin.site_xpos[self.ix.sole_site["L"]][2])
        self.gait = scenario.gait_with_passages()
        self.tracking = tracking or scenario.tracking_config()
        if controller is None:
            h = self.home_com_height + self.tracking.com_height_offset
            cfg = cfg.model_copy(update={"model": cfg.model.model_copy(update={"com_height": h})})
            if cfg.timing.adaptive and cfg.timing.min_duration < self.tracking.min_step_duration:
                # the robot's swing needs this long: adaptive timing shortens steps no further
                low = self.tracking.min_step_duration
                high = max(cfg.timing.max_duration, low)
                cfg = cfg.with_timing(min_duration=low, max_duration=high,
                                      next_durations=cfg.timing.next_within(low, high))
            if cfg.timing.adaptive and cfg.timing.swing_speed is None and self.tracking.swing_speed is not None:
                # and lands no further than its swing foot can reach in the remaining time
                cfg = cfg.with_timing(swing_speed=self.tracking.swing_speed)
            controller = NMPC(cfg, self.gait, scenario.replan_period)
        self.controller = controller
        self.omega = controller.config.model.omega
        self.model.opt.timestep = self.tracking.physics_timestep
        self.tracker = WholeBodyTracker(self.model, self.ix, self.tracking, self.home_qpos)
        h = self.model.opt.timestep
        self.h = h
        #: randomized: the controller's nominal model and its measurement, else None
        self.sensing = Sensing(self.model, h) if randomized else None
        #: the model the controller computes with (the nominal copy when randomized)
        self.control_model = self.sensing.model if randomized else self.model
        #: servo set points or whole-body QP torques (``tracking.controller``)
        self.tracking_controller: Tracker = make_tracker(self)
        #: the whole-body QP when it is the tracker, else None
        self.wbc = getattr(self.tracking_controller, "qp", None)
        self.perturbation = Perturbation(self.model, self.ix) if randomized else None
        self.conditions = Conditions()
        self.replan_ticks = ticks(scenario.replan_period, self.h, "replan_period")
        self.step_ticks = ticks(self.gait.step_duration, self.h, "gait.step_duration")
        self.ik_ticks = ticks(self.tracking.ik_period, self.h, "tracking.ik_period")
        self.record_ticks = ticks(RECORD_PERIOD, self.h, "record period")
        self.recording = record
        shift = self.tracking.weight_shift_duration
        self.shift_ticks = ticks(shift, self.h, "tracking.weight_shift_duration") if shift > 0.0 else 0
        tc = self.tracking
        #: tracking.landing = contact: the re-planned swing, touchdown by contact, the support measured
        self.contact_landing = tc.landing == "contact"
        if tc.descent_max_acceleration is not None and not self.contact_landing:
            raise ConfigError(f"tracking.descent_max_acceleration = {tc.descent_max_acceleration} acts on the "
                              f"re-planned swing of tracking.landing = 'contact', got landing = {tc.landing!r}")
        self.swing_gen = SwingGenerator(SwingParameters(
            lift=tc.lift, settle_fraction=tc.settle_fraction, freeze_fraction=tc.freeze_fraction,
            land_early=tc.land_early, touchdown_velocity=tc.touchdown_velocity, max_depth=tc.max_depth,
            max_acceleration=tc.swing_max_acceleration,
            descent_max_acceleration=tc.descent_max_acceleration))
        self.lateness_ticks = int(round(tc.max_lateness / self.h))
        #: tracking.leg_momentum: the swing leg's predicted reaction, the NMPC's CoP offset, else None
        self.leg_momentum = self._leg_momentum() if tc.leg_momentum else None
        self.frame_callback = None
        self.reset()

    def _leg_momentum(self) -> LegMomentum:
        """The NMPC's CoP offset of the swing leg (``tracking.leg_momentum``), on its horizon."""
        if not self.contact_landing:
            raise ConfigError("tracking.leg_momentum = True needs tracking.landing = 'contact' (its swing reference "
                              f"predicts the leg's motion), got landing = {self.tracking.landing!r}")
        c = self.controller.config
        return LegMomentum(c.model.mass, c.model.gravity, c.horizon.n_samples, c.horizon.dt,
                           self.replan_ticks * self.h).for_coman(self.control_model, self.ix)

    def _cop_offset(self, swing_side: str) -> np.ndarray:
        """tracking.leg_momentum: the NMPC's CoP offset of the swing leg's reaction over its horizon (zero
        before lift-off and after the landing)."""
        if not self.lifted:
            return np.zeros((self.leg_momentum.n_h, 2))
        sg = self.swing_gen
        t_stop = sg.landing_time if sg.landing_time is not None else self.step_end - self.tracking.land_early
        d = self.data if self.sensing is None else self.sensing.data  # measured this tick (estimated_state)
        return self.leg_momentum.offset(sg, self.time, t_stop, d, swing_side)

    # ------------------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        return self.replan_ticks * self.h

    @property
    def time(self) -> float:
        """Simulation clock, s: 0 when the robot stands in ``home``; pushes use this clock."""
        return (self.tick + self.shift_ticks) * self.h

    @property
    def gait_start(self) -> float:
        """Simulation time at which the gait starts (after the weight shift, if any), s."""
        return self.shift_ticks * self.h

    @property
    def gait_time(self) -> float:
        """Time since the gait started, s (negative during the initial weight shift)."""
        return self.tick * self.h

    @property
    def support(self) -> np.ndarray:
        return self._support

    @property
    def phase(self) -> float:
        """Fraction of the current step elapsed (0 during the weight shift)."""
        return max(self.clock.phase(self.gait_time, self.step_index), 0.0)

    @property
    def step_end(self) -> float:
        """Simulation time at which the current step is planned to end (the clock's end), s."""
        return (self.clock.end + self.shift_ticks) * self.h

    @property
    def step_time_remaining(self) -> float:
        """Time left in the current step, s (the latest plan's with adaptive timing)."""
        return self.clock.remaining(self.tick)

    def stance_side(self, step_index: int) -> str:
        return "L" if self.gait.side(step_index) > 0 else "R"

    def reset(self, pushes: Sequence[Push] | None = None, conditions: Conditions | None = None) -> None:
        """A new episode from the ``home`` keyframe, with ``pushes`` (default the scenario's) and,
        ``randomized``, the simulated robot under ``conditions`` (default nominal)."""
        m, d = self.model, self.data
        if conditions is not None and self.perturbation is None:
            raise ConfigError("conditions need a simulation built with randomized=True")
        if self.perturbation is not None:
            self.conditions = conditions or Conditions()
            self.perturbation.apply(self.conditions, d)
        mujoco.mj_resetDataKeyframe(m, d, self.key)
        mujoco.mj_forward(m, d)
        if self.sensing is not None:
            self.sensing.reset(self.conditions, d)
        self.pushes = tuple(self.scenario.pushes if pushes is None else pushes)
        self.controller.reset()
        self.tracker.q_target[:] = self.home_qpos
        self.tracker.com_offset = self.tracker.com_minus_pelvis(self.home_qpos)
        self.tracking_controller.reset()  # torques / servo set points
        self.ankle_target = {s: d.site_xpos[self.ix.ankle_site[s]].copy() for s in ("L", "R")}
        self.step_index = 0
        self.clock = StepClock(self.step_ticks, self.h, self.controller.config.timing.adaptive, self.gait.step_duration,
                               follows_touchdown=self.contact_landing, grid=self.replan_ticks)
        self.lifted = False  # landing: contact: the swing foot has left the ground this step
        side = self.stance_side(0)
        self._support = self._foot_support(side)
        self.swing = SwingFoot(pos=self.ankle_target[OTHER[side]][:2].copy())
        self.swing.start = self.ankle_target[OTHER[side]].copy()
        self.plan = None
        self.fell = False
        self.fall_time = None
        self.steps: list[dict] = []
        self.traj = Recorder()
        self.plans = Recorder()
        self.max_cop_clamp = 0.0
        self.ceiling_touches = 0  # control ticks (IK periods) with the robot touching the ceiling
        self.tick = -self.shift_ticks
        weight_shift(self, self.shift_ticks)
        if self.tracking.start_moving:
            start_moving(self)
        if self.sensing is not None:  # the measurement's history holds the start-up's state, velocity included
            self.sensing.refill(d)

    def sole_point(self, side: str) -> np.ndarray:
        """The point on the sole under the ankle's IK target."""
        p = self.ankle_target[side].copy()
        p[2] -= self.ix.ankle_to_sole
        return p

    def _foot_support(self, side: str) -> np.ndarray:
        d = self.data
        a = d.site_xpos[self.ix.ankle_site[side]]
        s = d.site_xpos[self.ix.sole_site[side]]
        return np.array([a[0], a[1], s[2]])

    def sensed(self) -> mujoco.MjData:
        """The controller's view of the robot: the simulation's data, or when randomized the mirror of
        its noisy, delayed measurement on the nominal model (:class:`~ipf_env.coman.sensing.Sensing`)."""
        if self.sensing is None:
            return self.data
        return self.sensing.measure(self.data)

    def measured_state(self) -> IPFState:
        m, d = self.control_model, self.sensed()
        root = self.ix.root_body
        mujoco.mj_subtreeVel(m, d)
        R = d.xmat[self.ix.torso_body].reshape(3, 3)
        roll, pitch = roll_pitch(R)
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, self.ix.torso_body, vel, 0)
        return IPFState(d.subtree_com[root].copy(), d.subtree_linvel[root].copy(), np.array([roll, pitch]),
                        vel[:2].copy())

    def plant_state(self) -> IPFState:
        return self.measured_state()

    def estimated_state(self) -> IPFState:
        """The state the NMPC starts from (:func:`ipf_env.coman.estimation.estimated_state`)."""
        return estimated_state(self.measured_state(), self.plan, self.time, self.omega, self.tracking)

    # ------------------------------------------------------------------------------------
    def integrate(self, q_prev: np.ndarray, q_next: np.ndarray, n: int, force: np.ndarray) -> None:
        """``n`` physics steps with the servo set points ramped linearly to ``q_next``."""
        m, d = self.model, self.data
        tracker = self.tracking_controller
        tracker.begin(q_prev, q_next, n)
        root = self.ix.root_body
        pushed = any(force.tolist())  # (NumPy's any() costs more on 3 numbers)
        if pushed:
            d.xfrc_applied[root, :3] = force
        record = self.recording and self.plan is not None
        hooks = record or self.frame_callback is not None
        step1, step2, before_step = mujoco.mj_step1, mujoco.mj_step2, tracker.before_step
        sense = self.sensing.record if self.sensing is not None and self.sensing.delayed else None
        for _ in range(n):
            # mj_step split around the actuator commands: the tracker sees this state's kinematics
            # and dynamics without a second forward pass (the same step for implicitfast)
            step1(m, d)
            before_step()
            step2(m, d)
            if sense is not None:
                sense(d)
            self.tick += 1
            if hooks:
                if record and self.tick % self.record_ticks == 0 and self.tick >= 0:
                    self._record()
                if self.frame_callback is not None:
                    self.frame_callback(self)
        if pushed:
            d.xfrc_applied[root, :3] = 0.0

    def _fallen(self) -> bool:
        d = self.data
        if self._fall_views is None or self._fall_views[0] is not d:  # views of d's buffers, bound once
            root = self.ix.root_body
            self._fall_views = (d, d.subtree_com[root], d.qvel, d.xmat[root], d.xpos[root])
        _, com, qvel, xmat, xpos = self._fall_views
        cx, cy = float(com[0]), float(com[1])
        if not math.isfinite(float(np.add.reduce(qvel)) + cx + cy):
            return True
        tilt = math.acos(max(-1.0, min(1.0, float(xmat[8]))))
        far = math.hypot(cx - self._support[0], cy - self._support[1])
        return float(xpos[2]) - self._support[2] < FALL_PELVIS_HEIGHT or tilt > FALL_TILT or far > FALL_DISTANCE

    def in_contact(self, side: str) -> bool:
        return self._touches(self._side_geoms[side])

    def landed(self, side: str) -> bool:
        """Whether a swing foot has touched down: it stands on an upward surface and, a box foot,
        lies flat on it (tilt below ``LANDED_TILT``: a foot that lands on its toe or heel rolls flat
        first, the whole-body QP holding a contact foot still as it is)."""
        if not self.stands_on(side):
            return False
        if self.wbc is not None and self.wbc.point_feet:
            return True
        z = self.data.xmat[self._foot_body[side]][6:9]  # the foot's x, y, z axes' world z components
        return abs(float(z[0])) < LANDED_TILT and abs(float(z[1])) < LANDED_TILT

    def stands_on(self, side: str) -> bool:
        """Whether a foot touches a surface that faces up (a contact normal within 45 deg of the
        vertical: a tread, not a stair's riser or edge)."""
        geoms = self._side_geoms[side]
        d = self.data
        for i, (a, b) in enumerate(d.contact.geom.tolist()):
            if (a in geoms or b in geoms) and abs(float(d.contact.frame[i, 2])) > 0.7071:
                return True
        return False

    def _touches(self, geoms: frozenset[int]) -> bool:
        """Whether any contact involves one of ``geoms``."""
        return any(a in geoms or b in geoms for a, b in self.data.contact.geom.tolist())

    def measured_cop(self) -> np.ndarray:
        """CoP of the foot-ground contact forces (xy), or the support if no contact."""
        m, d = self.model, self.data
        feet = self._foot_geom_set
        f6 = np.zeros(6)
        total, moment = 0.0, np.zeros(2)
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 in feet or c.geom2 in feet:
                mujoco.mj_contactForce(m, d, i, f6)
                fz = (c.frame.reshape(3, 3).T @ f6[:3])[2]
                fz = abs(fz)
                total += fz
                moment += fz * c.pos[:2]
        return moment / total if total > 1e-6 else self._support[:2].copy()

    def _record(self) -> None:
        st = self.measured_state()
        plan = self.plan
        ref, _, _ = plan.sample(self.time - plan.time)
        self.traj.add(t=self.time, com=st.com, com_vel=st.com_vel, cop=self.measured_cop(), cop_support=self._support,
                      support=self._support, footholds=plan.footholds[0], slack=plan.slacks, angles=st.angles,
                      angle_rates=st.angle_rates, dcm_offset=plan.dcm_offset, com_ref=ref[:3],
                      dcm=st.com[:2] + st.com_vel[:2] / self.omega, pelvis=self.data.xpos[self.ix.root_body].copy(),
                      swing_target=np.append(self.swing.pos, 0.0), qpos=self.data.qpos.copy())

    # ------------------------------------------------------------------------------------
    def control_step(self) -> None:
        """One NMPC solve on the measured state, then track it until the next solve."""
        if self.fell:
            return
        ctl = self.controller
        t = self.time
        side = self.stance_side(self.step_index)
        if self.plan is not None and self.in_contact(side):
            # point feet under the QP: the support is where the stance sphere touches (it lands off
            # the ankle's xy)
            p = self.tracking_controller.contact_point(side)
            if p is not None:
                self._support = np.array([p[0], p[1], self._support[2]])
            elif self.contact_landing and self.landed(side):
                # box feet: the stance sole where it lies flat (a foot rolling over an edge keeps the
                # support where it lay: its ankle moves, the ground under it does not), once it has
                # moved more than SUPPORT_DEADBAND (a support that changes by tenths of a millimetre
                # at every solve costs the SQP iterations and the NMPC new structures)
                sole = self._foot_support(side)
                if float(np.max(np.abs(sole - self._support))) > SUPPORT_DEADBAND:
                    self._support = sole
                    self.ankle_target[side] = self.data.site_xpos[self.ix.ankle_site[side]].copy()
        swing_side = OTHER[side]
        if self.contact_landing and not self.lifted and self.landed(swing_side):
            # the swing foot before lift-off: its target is where it stands (the swing starts there)
            self.ankle_target[swing_side] = self.data.site_xpos[self.ix.ankle_site[swing_side]].copy()
        state = self.estimated_state()
        gs = self.clock.gait_state(ctl, max(self.gait_time, 0.0), self._support, self.step_index, self.tick)
        if self.clock.adaptive and ctl.config.timing.swing_speed is not None:
            swing = self.data.site_xpos[self.ix.ankle_site[OTHER[side]]]
            gs = dataclasses.replace(gs, swing_foot=swing[:2].copy())
        if self.contact_landing:
            if self.lifted and self.swing_gen.frozen:
                gs = dataclasses.replace(gs, landing=self.swing_gen.target[:2].copy())
            if self.clock.adaptive:  # the NMPC plans no step end sooner than the swing can land
                gs = dataclasses.replace(gs, min_time_remaining=self._earliest_end() - t)
            if self.leg_momentum is not None:
                gs = dataclasses.replace(gs, cop_offset=self._cop_offset(swing_side))
        plan = ctl.solve(state, gs, t)
        self.plan = plan
        self.clock.follow(plan, self.tick)  # adaptive timing: the swing is re-timed to the plan's step end
        if self.contact_landing and self.lifted and self.clock.adaptive:
            # never sooner than the swing can land from where its reference is; once its descent is
            # planned, when it lands
            earliest = math.ceil((self.swing_gen.earliest_end(self.time) - self.gait_start) / self.h - 1e-9)
            if self.swing_gen.landing_time is not None:
                self.clock.end = earliest
            else:
                self.clock.end = max(self.clock.end, earliest)
        if self.recording:
            self.plans.add_plan(t, plan)
        end = (self.tick // self.replan_ticks + 1) * self.replan_ticks
        q_prev = self.tracker.q_target.copy()
        while self.tick < end:
            n = min(self.ik_ticks, end - self.tick)
            t_next = (self.tick + n) * self.h
            q_next = joint_targets(self, t_next, n * self.h).copy()
            force = force_at(self.pushes, self.time)
            # split the interval at push boundaries so that forces start and stop on time
            self.integrate(q_prev, q_next, n, force)
            q_prev = q_next
            if self._ceiling_geoms and self._touches(self._ceiling_geoms):
                self.ceiling_touches += 1
            if self._fallen():
                self.fell = True
                self.fall_time = self.time
                if self.recording:
                    self._record()
                return
            if self._step_over():
                self._finish_step()

    def _earliest_end(self) -> float:
        """landing: contact: the soonest the current step can end (simulation clock), s: the swing's
        :meth:`~ipf_env.coman.swing.SwingGenerator.earliest_end`, or before lift-off the lift-off
        plus a whole swing."""
        if self.lifted:
            return self.swing_gen.earliest_end(self.time)
        lift_off = (self.clock.start + self.shift_ticks) * self.h + self.tracking.hold_fraction * self.clock.duration
        return max(lift_off, self.time) + self.swing_gen.least_swing_time()

    def swing_fraction(self) -> float:
        """landing: contact: the fraction of the swing elapsed (0 before lift-off)."""
        if not self.lifted:
            return 0.0
        return self.swing_gen.fraction(self.time, self.step_end)

    def swing_may_land(self) -> bool:
        """Whether a contact of the swing foot now counts as its touchdown."""
        if self.contact_landing:
            return self.lifted and self.swing_fraction() >= self.tracking.min_swing_fraction
        return self.phase >= self.tracking.landing_phase

    def _step_over(self) -> bool:
        """Whether the current step ends now: landing: clock: when the clock says (or, with adaptive
        timing, at a touchdown once the foot should be landing); landing: contact: at the swing
        foot's contact once ``min_swing_fraction`` of the swing passed, or ``max_lateness`` after
        the planned end without one."""
        if not self.contact_landing:
            return self.clock.due(self.tick) or self._touched_down()
        if not self.lifted:
            return self.clock.due(self.tick)
        if self.swing_may_land() and self.landed(OTHER[self.stance_side(self.step_index)]):
            return True
        return self.tick >= self.clock.end + self.lateness_ticks

    def _touched_down(self) -> bool:
        """Adaptive timing: the swing foot on the ground once it should be landing ends the step."""
        if not self.clock.adaptive:
            return False
        return self.phase >= self.tracking.landing_phase and self.in_contact(OTHER[self.stance_side(self.step_index)])

    def _finish_step(self) -> None:
        """End of a step: the swing foot becomes the support; record the final DCM offset."""
        st = self.measured_state()
        plan = self.plan
        stance = self.stance_side(self.step_index)
        landed = OTHER[stance]
        new_support = self._foot_support(landed)
        dcm_end = st.com[:2] + st.com_vel[:2] / self.omega - plan.footholds[0, :2]
        bounds = plan.dcm_bounds
        out = np.maximum(bounds[:, 0] - dcm_end, dcm_end - bounds[:, 1])
        record = {
            "index": self.step_index, "t_end": self.time, "support": self._support.tolist(),
            "landing": plan.footholds[0].tolist(), "landed": new_support.tolist(), "dcm_offset": dcm_end.tolist(),
            "dcm_bounds": bounds.tolist(), "violation_m": float(max(out.max(), 0.0)),
        }
        if self.contact_landing:
            record["lateness_s"] = (self.tick - self.clock.end) * self.h
            record["touched_down"] = self.in_contact(landed)
            record["landing_error_m"] = float(np.hypot(*(new_support[:2] - plan.footholds[0, :2])))
        self.steps.append(record)
        self.lifted = False
        d = self.data
        self.ankle_target[landed] = d.site_xpos[self.ix.ankle_site[landed]].copy()
        self._support = new_support
        self.step_index += 1
        self.clock.next_step(self.tick)
        # the former stance foot becomes the swing foot, lifting from where it stands
        self.swing = SwingFoot(pos=self.ankle_target[stance][:2].copy())
        self.swing.start = self.ankle_target[stance].copy()

    def result(self) -> SimulationResult:
        if not self.fell and self.recording and self.plan is not None:
            self._record()
        trajectory = self.traj.arrays()
        plans = self.plans.arrays()
        summary = summarize(self.scenario, "coman", trajectory, plans, self.steps, self.fell, self.fall_time,
                            self.controller, 0.0, self.pushes)
        summary["scene"] = self.scene
        summary["controller"] = self.tracking.controller
        if self._ceiling >= 0:
            summary["ceiling_touches"] = self.ceiling_touches
        summary.update(self.tracking_controller.summary())
        summary["nmpc_com_height"] = self.home_com_height
        return SimulationResult(self.scenario, "coman", trajectory, plans, self.steps, summary)


def run_coman(scenario: Scenario, progress: bool = False, video: str | None = None,
              controller: NMPC | None = None) -> SimulationResult:
    """Run ``scenario`` on the MuJoCo COMAN; ``video`` renders an MP4 of it."""
    sim = ComanSimulation(scenario, controller)
    writer = None
    if video:
        from ipf_env.coman.video import VideoWriter

        writer = VideoWriter(sim, video)
        sim.frame_callback = writer.maybe_capture
    try:
        with tqdm(total=round(scenario.duration, 3), unit="sim s", disable=not progress, leave=False,
                  desc=f"{scenario.name} [coman]",
                  bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]") as bar:
            bar.update(round(sim.time, 6))
            while sim.time < scenario.duration - 1e-9 and not sim.fell:
                sim.control_step()
                bar.update(round(min(sim.time, scenario.duration) - bar.n, 6))
    finally:
        if writer is not None:
            writer.close()
    return sim.result()
