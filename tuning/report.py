"""Summaries, CSV and plots of push sweeps."""

from __future__ import annotations

import csv
import json
import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .sweep import SweepSpec, bootstrap_ci, max_recoverable, wilson  # noqa: E402


def summarize(spec: SweepSpec, success: np.ndarray, controller: str, seconds: float,
              simulated: np.ndarray | None = None, full_grid: bool = True) -> dict:
    mrf = max_recoverable(success, spec.forces)  # (directions, phases)
    rng = np.random.default_rng(spec.seed)
    per_dir = {}
    for d in range(spec.directions):
        lo, hi = bootstrap_ci(mrf[d], rng)
        per_dir[f"{math.degrees(spec.direction(d)):.0f}"] = {"mean": float(mrf[d].mean()), "ci95": [lo, hi],
                                                              "per_phase": mrf[d].tolist()}
    lo, hi = bootstrap_ci(mrf.reshape(-1), rng)
    rates = {}
    for f, F in enumerate(spec.forces):
        k = int(success[f].sum())
        n = success[f].size
        rates[f"{F:g}"] = {"success_rate": k / n, "ci95": list(wilson(k, n)),
                           "per_direction": success[f].mean(axis=1).tolist()}
    return {
        "controller": controller,
        "env": spec.env_id,
        "env_kwargs": dict(spec.env_kwargs),
        "forces_N": list(spec.forces),
        "directions_deg": [math.degrees(spec.direction(d)) for d in range(spec.directions)],
        "phases": spec.phases,
        "push_duration_s": spec.duration,
        "direction_offset_deg": spec.direction_offset_deg,
        "base_onset_s": spec.base_onset,
        "onset_by": spec.onset_by,
        "max_recoverable_force_N": {"overall": {"mean": float(mrf.mean()), "ci95": [lo, hi]}, "per_direction": per_dir},
        "success_rate": {"overall": float(success.mean()), "per_force": rates},
        "seeds": {"base": spec.seed, "episode_seed": "base + 1000 * direction_index + phase_index"},
        "episodes": int(success.size if simulated is None else simulated.sum()),
        "mode": "full-grid" if full_grid else "search (each column stops at its first fall; the forces above it "
                                              "count as failures in success_rate)",
        "wall_time_s": seconds,
    }


def write_csv(spec: SweepSpec, success: np.ndarray, path: Path, onsets: list[float],
              simulated: np.ndarray | None = None) -> None:
    """One row per simulated episode; ``onsets``: each phase's onset on the gait clock, s."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["force_N", "direction_deg", "phase_index", "onset_s", "seed", "success"])
        for fi, F in enumerate(spec.forces):
            for d in range(spec.directions):
                for p in range(spec.phases):
                    if simulated is not None and not simulated[fi, d, p]:
                        continue
                    w.writerow([F, round(math.degrees(spec.direction(d)), 3), p, round(onsets[p], 4),
                                spec.seed + 1000 * d + p, int(success[fi, d, p])])


def plot_success_vs_force(summaries: list[dict], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for s in summaries:
        F = [float(k) for k in s["success_rate"]["per_force"]]
        r = [v["success_rate"] for v in s["success_rate"]["per_force"].values()]
        lo = [v["ci95"][0] for v in s["success_rate"]["per_force"].values()]
        hi = [v["ci95"][1] for v in s["success_rate"]["per_force"].values()]
        ax.plot(F, r, marker="o", ms=3, label=_label(s, 45))
        ax.fill_between(F, lo, hi, alpha=0.15)
    ax.set_xlabel("push force [N] (0.1 s, all directions and onsets)")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _label(s: dict, width: int = 60) -> str:
    """A run's legend label, wrapped (labels carry the env kwargs when the runs differ in them)."""
    return textwrap.fill(s.get("label", s["controller"]), width, subsequent_indent="  ")


def plot_polar(summaries: list[dict], path: Path) -> None:
    labels = [_label(s) for s in summaries]
    legend_in = 0.2 * sum(lab.count("\n") + 1 for lab in labels) + 0.1  # legend height, inches
    height = 5.5 + legend_in
    fig = plt.figure(figsize=(6.0, height))
    ax = fig.add_subplot(projection="polar")
    for s, lab in zip(summaries, labels):
        per = s["max_recoverable_force_N"]["per_direction"]
        ang = np.radians([float(k) for k in per])
        val = np.array([v["mean"] for v in per.values()])
        ax.plot(np.append(ang, ang[0]), np.append(val, val[0]), marker="o", ms=3, label=lab)
    fig.suptitle("max recoverable force [N] by push direction (0 deg = forward)", fontsize=9)
    fig.legend(loc="lower center", fontsize=8, frameon=False)
    fig.tight_layout(rect=(0.0, legend_in / height, 1.0, 0.97))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def save_summary(summary: dict, path: Path) -> None:
    path.write_text(json.dumps(summary, indent=2))
