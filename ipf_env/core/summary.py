"""The summary of a simulated scenario (``summary.json``), the same for every plant."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ipf_env.core.pushes import Push
from ipf_env.core.results import solve_time_stats
from ipf_env.core.scenario import Scenario
from nmpc import NMPC

#: A realised end-of-step DCM offset further than this outside its bounds is a violation, m.
DCM_TOLERANCE = 1e-3
#: Recording period of the trajectory, s (100 Hz).
RECORD_PERIOD = 0.01


def summarize(scenario: Scenario, mode: str, traj: dict, plans: dict, steps: list, fell: bool,
              fall_time: float | None, ctl: NMPC, max_clamp: float, pushes: Sequence[Push]) -> dict:
    """The summary.json keys (docs/design.md, *Scenario files*) and diagnostics."""
    slack = np.abs(plans["plan_slack"]).max(axis=1)
    pt = plans["plan_t"]
    # recovery window of a push: from its onset to one step duration after it ends
    T = scenario.gait.step_duration
    in_push = np.zeros(len(pt), bool)
    for p in pushes:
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
        "pushes": [p.model_dump() for p in pushes],
    }
