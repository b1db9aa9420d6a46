"""Plots of a scenario run in the style of the paper's Fig. 3."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from ipf_env.core.scenario import COMAN_SOLE_X, COMAN_SOLE_Y  # noqa: E402


def _shade_pushes(ax, pushes) -> None:
    for p in pushes:
        ax.axvspan(p.time, p.end, color="0.85", zorder=0)


def plot_result(result, path: str | Path) -> Path:
    """Six panels: top view (CoP, footholds, final DCM per step), x(t), y(t), height and step durations,
    angles, slacks."""
    tr, pl = result.trajectory, result.plans
    sc = result.scenario
    t = tr["t"]
    fig, axes = plt.subplots(2, 3, figsize=(16, 8.5))
    title = f"{sc.name} on {result.plant}: " + (f"FELL at {result.summary['fall_time']:.2f} s" if result.summary["fell"] else "no fall")
    fig.suptitle(title)

    ax = axes[0, 0]
    cop = result.scenario.nmpc_config().cop
    point = cop.x.low == cop.x.high and cop.y.low == cop.y.high
    supports = np.unique(np.round(tr["support"], 5), axis=0)
    for s in supports:
        if point:
            ax.plot(s[0], s[1], "s", color="tab:pink", ms=6)
        else:
            ax.add_patch(Rectangle((s[0] + COMAN_SOLE_X[0], s[1] + COMAN_SOLE_Y[0]), COMAN_SOLE_X[1] - COMAN_SOLE_X[0],
                                   COMAN_SOLE_Y[1] - COMAN_SOLE_Y[0], color="tab:pink", alpha=0.35))
    ax.plot(tr["cop"][:, 0], tr["cop"][:, 1], color="tab:red", lw=1, label="CoP (realised)")
    ax.plot(tr["com"][:, 0], tr["com"][:, 1], color="tab:blue", lw=1, label="CoM")
    if result.steps:
        dcm_end = np.array([np.array(s["landing"][:2]) + np.array(s["dcm_offset"]) for s in result.steps])
        ax.plot(dcm_end[:, 0], dcm_end[:, 1], "k*", ms=7, label="final DCM of each step")
    for p in sc.pushes:
        k = int(np.searchsorted(t, p.time))
        if k < len(t):
            c = tr["com"][k]
            f = np.array(p.force[:2])
            ax.annotate("", xy=(c[0] + f[0] / 1500, c[1] + f[1] / 1500), xytext=(c[0], c[1]),
                        arrowprops=dict(arrowstyle="->", lw=2, color="k"))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7, loc="best")
    ax.set_title("(a) CoP, footholds and final DCM")

    for ax, i, name in ((axes[0, 1], 0, "x"), (axes[0, 2], 1, "y")):
        ax.plot(t, tr["com"][:, i], label=f"CoM {name}")
        ax.plot(t, tr["cop"][:, i], label=f"CoP {name}", lw=0.8)
        ax.plot(t, tr["support"][:, i], "--", label="support", lw=0.8)
        ax.plot(t, tr["com_ref"][:, i], ":", label="CoM ref (next sample)", lw=0.8)
        _shade_pushes(ax, sc.pushes)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{name} [m]")
        ax.legend(fontsize=7)
    axes[0, 1].set_title("(b) sagittal")
    axes[0, 2].set_title("(c) lateral")

    ax = axes[1, 0]
    ax.plot(t, tr["com"][:, 2], label="c_z")
    ax.plot(t, tr["com_ref"][:, 2], ":", label="c_z ref (next sample)")
    ax.plot(t, tr["support"][:, 2], "--", label="support height")
    _shade_pushes(ax, sc.pushes)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("height [m]")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("(d) CoM height and step durations")
    ends = [s["t_end"] for s in result.steps]
    if len(ends) > 1:  # each step's duration at its end (adaptive timing shortens some)
        ax2 = ax.twinx()
        ax2.plot(ends[1:], np.diff(ends), "o-", color="tab:purple", ms=3, lw=0.8, label="step duration")
        ax2.set_ylabel("step duration [s]", color="tab:purple")
        ax2.set_ylim(0.0, max(1.1, 1.1 * max(np.diff(ends))))
        ax2.legend(fontsize=7, loc="upper right")

    ax = axes[1, 1]
    ax.plot(t, np.degrees(tr["angles"][:, 0]), label="roll")
    ax.plot(t, np.degrees(tr["angles"][:, 1]), label="pitch")
    _shade_pushes(ax, sc.pushes)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("body angle [deg]")
    ax.legend(fontsize=7)
    ax.set_title("(e) upper-body rotation")

    ax = axes[1, 2]
    names = ("xi_xl", "xi_xu", "xi_yl", "xi_yu")
    for i, n in enumerate(names):
        ax.plot(pl["plan_t"], 1e3 * pl["plan_slack"][:, i], label=n, lw=0.9)
    _shade_pushes(ax, sc.pushes)
    ax.set_yscale("symlog", linthresh=1e-2)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("slack [mm]")
    ax.legend(fontsize=7)
    ax.set_title("(f) CoP slacks")

    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
