"""Closed-loop run of the NMPC on the reduced IPF plant (``plant: ipf | ipf_ideal``)."""

from __future__ import annotations

import math

import numpy as np
from tqdm.auto import tqdm

from nmpc import NMPC, IPFState
from nmpc.exceptions import ConfigError
from nmpc.gait import periodic_initial_state

from .plant import COMAN_SOLE_X, COMAN_SOLE_Y, IPFPlant
from .pushes import force_at
from .results import Recorder, SimulationResult, solve_time_stats
from .scenario_config import Scenario

#: A realised end-of-step DCM offset further than this outside its bounds is a violation, m.
DCM_TOLERANCE = 1e-3
#: Recording period of the trajectory, s (100 Hz).
RECORD_PERIOD = 0.01


def _ticks(value: float, h: float, name: str) -> int:
    n = int(round(value / h))
    if n < 1 or abs(n * h - value) > 1e-9:
        raise ConfigError(f"{name} = {value} s must be a positive multiple of the integration step {h} s")
    return n


def sole_for(scenario: Scenario, cop_x: tuple[float, float], cop_y: tuple[float, float]) -> tuple[tuple, tuple]:
    """Real support of the plant: options, else COMAN's sole, or a point if the NMPC's CoP box is a point."""
    opts = scenario.plant_options
    point = cop_x[0] == cop_x[1] and cop_y[0] == cop_y[1]
    sx = opts.sole_x.as_tuple() if opts.sole_x else ((0.0, 0.0) if point else COMAN_SOLE_X)
    sy = opts.sole_y.as_tuple() if opts.sole_y else ((0.0, 0.0) if point else COMAN_SOLE_Y)
    return sx, sy


def run_ipf(scenario: Scenario, plant_mode: str | None = None, progress: bool = False,
            controller: NMPC | None = None) -> SimulationResult:
    """Run ``scenario`` on the reduced plant; ``plant_mode`` overrides the file's plant."""
    mode = plant_mode or scenario.plant
    if mode not in ("ipf", "ipf_ideal"):
        raise ConfigError(f"plant = {mode!r}: run_ipf runs 'ipf' or 'ipf_ideal'")
    cfg = scenario.nmpc_config()
    gait = scenario.gait_with_passages()
    ctl = controller or NMPC(cfg, gait, scenario.replan_period)
    cfg = ctl.config
    h = scenario.plant_options.integration_dt
    replan_ticks = _ticks(scenario.replan_period, h, "replan_period")
    step_ticks = _ticks(gait.step_duration, h, "gait.step_duration")
    record_ticks = _ticks(RECORD_PERIOD, h, "record period")
    total_ticks = int(round(scenario.duration / h))
    sx, sy = sole_for(scenario, cfg.cop.x.as_tuple(), cfg.cop.y.as_tuple())
    plant = IPFPlant(cfg.model, scenario.plant_options, mode, sx, sy)

    side0 = gait.side(0)
    support = np.array([scenario.start_x, side0 * gait.step_width / 2.0, gait.height(0)])
    com0, vel0 = periodic_initial_state(gait, cfg.model.omega, support, cfg.model.com_height)
    plant.reset(com0, vel0, support)
    omega = cfg.model.omega

    push_ticks = sorted({int(round(p.time / h)) for p in scenario.pushes} | {int(round(p.end / h)) for p in scenario.pushes})
    traj = Recorder()
    plans = Recorder()
    steps: list[dict] = []
    n_step = 0
    plan = None
    fell = False
    fall_time = None
    cop = support[:2].copy()
    cop_support = support.copy()
    max_clamp = 0.0
    bar = tqdm(total=round(scenario.duration, 3), unit="sim s", disable=not progress, leave=False,
               desc=f"{scenario.name} [{mode}]", bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
    tick = 0

    def record(t: float) -> None:
        st = plant.state
        traj.add(t=t, com=st.com, com_vel=st.com_vel, cop=cop, cop_support=cop_support, support=plant.support,
                 footholds=plan.footholds[0], slack=plan.slacks, angles=st.angles, angle_rates=st.angle_rates,
                 dcm_offset=plan.dcm_offset, com_ref=plan.com_ref[0], dcm=st.com[:2] + st.com_vel[:2] / omega)

    while tick < total_ticks:
        t = tick * h
        if tick % replan_ticks == 0:
            state = IPFState(plant.state.com.copy(), plant.state.com_vel.copy(), plant.state.angles.copy(),
                             plant.state.angle_rates.copy())
            gs = ctl.gait_state(t, plant.support, n_step)
            plan = ctl.solve(state, gs, t)
            plant.set_plan(plan, replan_ticks + step_ticks)
            plans.add(plan_t=t, solve_time_ms=plan.solve_time_ms, sqp_iterations=plan.sqp_iterations,
                      termination=plan.termination, qp_failed=plan.qp_status == "failed", fallback=plan.fallback,
                      plan_slack=plan.slacks, plan_cop=plan.cop[0], plan_dcm_offset=plan.dcm_offset,
                      plan_dcm_bounds=plan.dcm_bounds, plan_footholds=plan.footholds[0])
        if tick % record_ticks == 0:
            record(t)
        # integrate up to the next event
        nxt = min((tick // replan_ticks + 1) * replan_ticks, (tick // step_ticks + 1) * step_ticks,
                  (tick // record_ticks + 1) * record_ticks, total_ticks)
        for pt in push_ticks:
            if tick < pt < nxt:
                nxt = pt
        force = force_at(scenario.pushes, t)
        desired = plant._commands.cop[min(plant._k, plant._commands.n_steps - 1)]
        cop = plant.step(force, nxt - tick)
        cop_support = plant.support.copy()
        max_clamp = max(max_clamp, float(np.max(np.abs(desired - cop))))
        tick = nxt
        bar.update(round((nxt * h) - bar.n, 6))
        if plant.fallen():
            fell = True
            fall_time = tick * h
            record(tick * h)
            break
        if tick % step_ticks == 0:
            st = plant.state
            landing = plan.footholds[0].copy()
            dcm_end = st.com[:2] + st.com_vel[:2] / omega - landing[:2]
            bounds = plan.dcm_bounds
            out = np.maximum(bounds[:, 0] - dcm_end, dcm_end - bounds[:, 1])
            steps.append({
                "index": n_step, "t_end": tick * h, "support": plant.support.tolist(), "landing": landing.tolist(),
                "dcm_offset": dcm_end.tolist(), "dcm_bounds": bounds.tolist(),
                "violation_m": float(max(out.max(), 0.0)),
            })
            plant.switch_support(landing)
            n_step += 1
    bar.close()
    if not fell and tick >= total_ticks:
        record(total_ticks * h)

    trajectory = traj.arrays()
    plan_arrays = plans.arrays()
    summary = summarize(scenario, mode, trajectory, plan_arrays, steps, fell, fall_time, ctl, max_clamp)
    return SimulationResult(scenario, mode, trajectory, plan_arrays, steps, summary)


def summarize(scenario: Scenario, mode: str, traj: dict, plans: dict, steps: list, fell: bool,
              fall_time: float | None, ctl: NMPC, max_clamp: float) -> dict:
    """The summary.json keys (DESIGN.md section 4) and diagnostics."""
    slack = np.abs(plans["plan_slack"]).max(axis=1)
    pt = plans["plan_t"]
    # recovery window of a push: from its onset to one step duration after it ends
    T = scenario.gait.step_duration
    in_push = np.zeros(len(pt), bool)
    for p in scenario.pushes:
        in_push |= (pt >= p.time) & (pt < p.end + T)
    angles = traj["angles"]
    com = traj["com"]
    height_dev = com[:, 2] - traj["support"][:, 2] - ctl.config.model.com_height
    return {
        "scenario": scenario.name,
        "plant": mode,
        "nmpc": ctl.config.name,
        "fell": bool(fell),
        "fall_time": fall_time,
        "duration": float(traj["t"][-1]),
        "max_abs_slack_m": float(slack.max()),
        "max_abs_slack_in_push_window_m": float(slack[in_push].max()) if in_push.any() else 0.0,
        "max_abs_slack_outside_push_window_m": float(slack[~in_push].max()) if (~in_push).any() else 0.0,
        "dcm_violations": int(sum(s["violation_m"] > DCM_TOLERANCE for s in steps)),
        "max_dcm_violation_m": float(max([s["violation_m"] for s in steps], default=0.0)),
        "steps": len(steps),
        "qp_failures": int(ctl.qp_failures),
        "fallbacks": int(ctl.fallbacks),
        "solves": int(ctl.n_solves),
        "solve_time_ms": solve_time_stats(plans["solve_time_ms"]),
        "sqp_iterations_mean": float(np.mean(plans["sqp_iterations"])),
        "max_abs_roll_rad": float(np.max(np.abs(angles[:, 0]))),
        "max_abs_pitch_rad": float(np.max(np.abs(angles[:, 1]))),
        "height_variation_m": [float(height_dev.min()), float(height_dev.max())],
        "max_cop_clamp_m": float(max_clamp),
        "replan_period": scenario.replan_period,
        "pushes": [p.model_dump() for p in scenario.pushes],
    }
