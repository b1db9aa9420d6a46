"""Closed-loop simulation of the NMPC on the reduced IPF plant (``plant: ipf | ipf_ideal``).

:class:`IPFSimulation` advances one control period at a time (one NMPC solve, then the
plant integrated at 1 ms until the next solve), so a scenario run and a Gymnasium step are
the same code. :func:`run_ipf` runs a whole scenario.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from tqdm.auto import tqdm

from ipf_env.core.protocol import ticks
from ipf_env.core.pushes import Push, force_at
from ipf_env.core.results import Recorder, SimulationResult
from ipf_env.core.scenario import COMAN_SOLE_X, COMAN_SOLE_Y, Scenario
from ipf_env.core.step_clock import StepClock
from ipf_env.core.summary import RECORD_PERIOD, summarize
from ipf_env.ipf.plant import IPFPlant, swing_reach
from nmpc import NMPC, IPFState
from nmpc.exceptions import ConfigError
from nmpc.gait import periodic_initial_state


def sole_for(scenario: Scenario, cop_x: tuple[float, float], cop_y: tuple[float, float]) -> tuple[tuple, tuple]:
    """Real support of the plant: options, else COMAN's sole, or a point if the NMPC's CoP box is a point."""
    opts = scenario.plant_options
    point = cop_x[0] == cop_x[1] and cop_y[0] == cop_y[1]
    sx = opts.sole_x.as_tuple() if opts.sole_x else ((0.0, 0.0) if point else COMAN_SOLE_X)
    sy = opts.sole_y.as_tuple() if opts.sole_y else ((0.0, 0.0) if point else COMAN_SOLE_Y)
    return sx, sy


class IPFSimulation:
    """The NMPC in closed loop with the reduced IPF plant.

    Args:
        scenario: gait, plant options, replan period, NMPC config (its ``pushes`` are the
            default pushes; :meth:`reset` may replace them).
        plant_mode: ``ipf`` or ``ipf_ideal`` (default: the scenario's plant).
        controller: an NMPC to use (default: one built from the scenario).
        record: keep 100 Hz time series (scenario runs) or not (fast RL steps).
    """

    def __init__(self, scenario: Scenario, plant_mode: str | None = None, controller: NMPC | None = None,
                 record: bool = True) -> None:
        mode = plant_mode or scenario.plant
        if mode not in ("ipf", "ipf_ideal"):
            raise ConfigError(f"plant = {mode!r}: IPFSimulation runs 'ipf' or 'ipf_ideal'")
        self.scenario = scenario
        self.mode = mode
        cfg = scenario.nmpc_config()
        self.gait = scenario.gait_with_passages()
        self.controller = controller or NMPC(cfg, self.gait, scenario.replan_period)
        cfg = self.controller.config
        self.omega = cfg.model.omega
        self.h = scenario.plant_options.integration_dt
        self.replan_ticks = ticks(scenario.replan_period, self.h, "replan_period")
        self.step_ticks = ticks(self.gait.step_duration, self.h, "gait.step_duration")
        self.record_ticks = ticks(RECORD_PERIOD, self.h, "record period")
        sx, sy = sole_for(scenario, cfg.cop.x.as_tuple(), cfg.cop.y.as_tuple())
        self.sole = (sx, sy)
        self.plant = IPFPlant(cfg.model, scenario.plant_options, mode, sx, sy)
        self.swing_speed = scenario.plant_options.swing_speed  # None: the support switches to the plan's foothold
        self.recording = record
        self.reset()

    @property
    def dt(self) -> float:
        """Simulated time of one control step, s."""
        return self.replan_ticks * self.h

    @property
    def time(self) -> float:
        return self.tick * self.h

    @property
    def gait_start(self) -> float:
        """The gait starts with the simulation."""
        return 0.0

    def reset(self, pushes: Sequence[Push] | None = None) -> None:
        """Back to the initial stance (periodic-gait DCM at rest) with the given pushes."""
        sc = self.scenario
        gait = self.gait
        cfg = self.controller.config
        self.pushes = tuple(sc.pushes if pushes is None else pushes)
        self.controller.reset()
        support = np.array([sc.start_x, gait.side(0) * gait.step_width / 2.0,
                            gait.height_at(sc.start_x) if gait.terrain else gait.height(0)])
        com0, vel0 = periodic_initial_state(gait, cfg.model.omega, support, cfg.model.com_height)
        self.plant.reset(com0, vel0, support)
        # the other foot, where the first swing lifts (used with plant_options.swing_speed)
        self.swing_foot = np.array([sc.start_x - gait.step_length, -support[1]])
        self._push_ticks = sorted({int(round(p.time / self.h)) for p in self.pushes}
                                  | {int(round(p.end / self.h)) for p in self.pushes})
        self.tick = 0
        self.step_index = 0
        self.clock = StepClock(self.step_ticks, self.h, self.controller.config.timing.adaptive, gait.step_duration)
        self.plan = None
        self.fell = False
        self.fall_time = None
        self.cop = support[:2].copy()
        self.cop_support = support.copy()
        self.max_cop_clamp = 0.0
        self.steps: list[dict] = []
        self.traj = Recorder()
        self.plans = Recorder()

    @property
    def support(self) -> np.ndarray:
        """Position of the current stance foot (ankle), m."""
        return self.plant.support

    @property
    def phase(self) -> float:
        """Fraction of the current step elapsed, in [0, 1)."""
        return self.clock.phase(self.time, self.step_index)

    @property
    def step_time_remaining(self) -> float:
        """Time left in the current step, s (the latest plan's with adaptive timing)."""
        return self.clock.remaining(self.tick)

    def plant_state(self):
        """The plant's true state (CoM, velocity, body angles and rates); read-only use."""
        return self.plant.state

    def measured_state(self) -> IPFState:
        st = self.plant.state
        return IPFState(st.com.copy(), st.com_vel.copy(), st.angles.copy(), st.angle_rates.copy())

    def _record(self) -> None:
        if not self.recording:
            return
        st = self.plant.state
        plan = self.plan
        self.traj.add(t=self.time, com=st.com, com_vel=st.com_vel, cop=self.cop, cop_support=self.cop_support,
                      support=self.plant.support, footholds=plan.footholds[0], slack=plan.slacks, angles=st.angles,
                      angle_rates=st.angle_rates, dcm_offset=plan.dcm_offset, com_ref=plan.com_ref[0],
                      dcm=st.com[:2] + st.com_vel[:2] / self.omega)

    def control_step(self) -> None:
        """One NMPC solve, then integrate until the next solve (or a fall)."""
        if self.fell:
            return
        ctl = self.controller
        plant = self.plant
        t = self.time
        gs = self.clock.gait_state(ctl, t, plant.support, self.step_index, self.tick)
        swing_speed = self.swing_speed
        solved_in = self.step_index
        if swing_speed is not None and self.clock.adaptive and ctl.config.timing.swing_speed is not None:
            gs = dataclasses.replace(gs, swing_foot=self.swing_foot.copy())
        plan = ctl.solve(self.measured_state(), gs, t)
        self.plan = plan
        self.clock.follow(plan, self.tick)  # adaptive timing: the support switches when the plan's step ends
        plant.set_plan(plan, self.replan_ticks + self.step_ticks)
        if self.recording:
            self.plans.add_plan(t, plan)
        end = (self.tick // self.replan_ticks + 1) * self.replan_ticks
        while self.tick < end:
            tick = self.tick
            if tick % self.record_ticks == 0:
                self._record()
            nxt = min(end, self.clock.end)
            if self.recording:
                nxt = min(nxt, (tick // self.record_ticks + 1) * self.record_ticks)
            for pt in self._push_ticks:
                if tick < pt < nxt:
                    nxt = pt
            force = force_at(self.pushes, tick * self.h)
            desired = plant.desired_cop
            self.cop = plant.step(force, nxt - tick)
            if swing_speed is not None:  # towards the plan's foothold of the step now running
                j = min(self.step_index - solved_in, plan.footholds.shape[0] - 1)
                self.swing_foot = swing_reach(self.swing_foot, plan.footholds[j, :2], swing_speed, (nxt - tick) * self.h)
            self.cop_support = plant.support.copy()
            self.max_cop_clamp = max(self.max_cop_clamp, float(np.max(np.abs(desired - self.cop))))
            self.tick = nxt
            if plant.fallen():
                self.fell = True
                self.fall_time = self.time
                self._record()
                return
            if self.clock.due(self.tick):
                self._finish_step()

    def _finish_step(self) -> None:
        st = self.plant.state
        plan = self.plan
        landing = plan.footholds[0].copy()
        planned = landing.copy()
        if self.swing_speed is not None:
            landing[:2] = self.swing_foot  # where the swing got to
            self.swing_foot = self.plant.support[:2].copy()  # the stance foot lifts next
        dcm_end = st.com[:2] + st.com_vel[:2] / self.omega - landing[:2]
        bounds = plan.dcm_bounds
        out = np.maximum(bounds[:, 0] - dcm_end, dcm_end - bounds[:, 1])
        step = {
            "index": self.step_index, "t_end": self.time, "support": self.plant.support.tolist(),
            "landing": planned.tolist(), "dcm_offset": dcm_end.tolist(), "dcm_bounds": bounds.tolist(),
            "violation_m": float(max(out.max(), 0.0)),
        }
        if self.swing_speed is not None:
            step["landed"] = landing.tolist()
        self.steps.append(step)
        self.plant.switch_support(landing)
        self.step_index += 1
        self.clock.next_step(self.tick)

    def result(self) -> SimulationResult:
        if not self.fell:
            self._record()
        trajectory = self.traj.arrays()
        plans = self.plans.arrays()
        summary = summarize(self.scenario, self.mode, trajectory, plans, self.steps, self.fell, self.fall_time,
                            self.controller, self.max_cop_clamp, self.pushes)
        return SimulationResult(self.scenario, self.mode, trajectory, plans, self.steps, summary)


def run_ipf(scenario: Scenario, plant_mode: str | None = None, progress: bool = False,
            controller: NMPC | None = None) -> SimulationResult:
    """Run ``scenario`` on the reduced plant; ``plant_mode`` overrides the file's plant."""
    sim = IPFSimulation(scenario, plant_mode, controller)
    total = int(round(scenario.duration / sim.h))
    with tqdm(total=round(scenario.duration, 3), unit="sim s", disable=not progress, leave=False,
              desc=f"{scenario.name} [{sim.mode}]",
              bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]") as bar:
        while sim.tick < total and not sim.fell:
            sim.control_step()
            bar.update(round(min(sim.time, scenario.duration) - bar.n, 6))
    return sim.result()
