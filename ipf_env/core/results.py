"""Result of a scenario run and its files: summary.json and trajectory.npz (the plot, plot.png, is
drawn by the front end, :mod:`ipf_env.scenarios.plotting`)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class Recorder:
    """Accumulates time series (lists of rows) and turns them into arrays."""

    rows: dict[str, list] = field(default_factory=dict)

    def add(self, **values: Any) -> None:
        for key, value in values.items():
            self.rows.setdefault(key, []).append(np.array(value, dtype=float, copy=True))

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.rows.items()}

    def add_plan(self, t: float, plan) -> None:
        """The per-solve series of a :class:`~nmpc.plan.Plan` (``plan_*`` keys of trajectory.npz)."""
        self.add(plan_t=t, solve_time_ms=plan.solve_time_ms, sqp_iterations=plan.sqp_iterations,
                 termination=plan.termination, qp_failed=plan.qp_status == "failed", fallback=plan.fallback,
                 plan_slack=plan.slacks, plan_cop=plan.cop[0], plan_dcm_offset=plan.dcm_offset,
                 plan_dcm_bounds=plan.dcm_bounds, plan_footholds=plan.footholds[0])


@dataclass
class SimulationResult:
    """Everything a scenario run produces.

    ``trajectory`` holds the 100 Hz time series (``t``, ``com``, ``com_vel``, ``cop``,
    ``support``, ``footholds``, ``slack``, ``angles``, ``dcm_offset`` and more); ``plans`` the
    per-solve series (``plan_t``, ``solve_time_ms``, ...); ``steps`` one record per finished
    step (its final DCM offset and bounds); ``summary`` the JSON keys of docs/design.md, *Scenario files*.
    """

    scenario: Any
    plant: str
    trajectory: dict[str, np.ndarray]
    plans: dict[str, np.ndarray]
    steps: list[dict[str, Any]]
    summary: dict[str, Any]

    def save(self, out: str | Path) -> Path:
        """Write ``out/summary.json`` and ``out/trajectory.npz``; returns ``out``."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "summary.json", "w") as f:
            json.dump(self.summary, f, indent=2)
        np.savez_compressed(out / "trajectory.npz", **self.trajectory, **self.plans)
        return out


def solve_time_stats(times_ms: np.ndarray) -> dict[str, float]:
    if len(times_ms) == 0:
        return {"median": float("nan"), "p90": float("nan"), "max": float("nan")}
    return {
        "median": float(np.median(times_ms)),
        "p90": float(np.percentile(times_ms, 90)),
        "max": float(np.max(times_ms)),
    }
