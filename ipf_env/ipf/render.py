"""Headless rendering of the reduced IPF (top and side views) for ``render_mode="rgb_array"``."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ipf_env.core.pushes import force_at  # noqa: E402


def render_ipf(sim, width: int, height: int) -> np.ndarray:
    """An RGB frame: the pendulum (CoM, leg to the CoP, flywheel angle), the feet and any push."""
    st = sim.plant_state()
    sup = sim.support
    fig = Figure(figsize=(width / 100, height / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax_side, ax_top = fig.subplots(1, 2)
    force = force_at(sim.pushes, sim.time)
    for ax, (i, j), name in ((ax_side, (0, 2), "side (x-z)"), (ax_top, (0, 1), "top (x-y)")):
        c = st.com[[i, j]]
        ax.plot([sup[i], c[0]], [sup[j], c[1]], "k-", lw=2)
        ax.plot(*c, "o", color="tab:blue", ms=12)
        ax.plot(sup[i], sup[j], "s", color="tab:pink", ms=10)
        if sim.plan is not None:
            d1 = sim.plan.footholds[0]
            ax.plot(d1[i], d1[j], "s", mfc="none", color="tab:pink", ms=10)
        if np.any(force[[i, j]]):
            ax.annotate("", xy=c, xytext=c - force[[i, j]] / 800.0, arrowprops=dict(arrowstyle="->", color="r", lw=2))
        ax.set_xlim(c[0] - 0.5, c[0] + 0.5)
        ax.set_ylim((-0.05, 0.75) if j == 2 else (c[1] - 0.4, c[1] + 0.4))
        ax.set_aspect("equal")
        ax.set_title(f"{name}  t = {sim.time:.2f} s", fontsize=8)
        ax.tick_params(labelsize=6)
    pitch = st.angles[1]
    ax_side.plot([st.com[0], st.com[0] + 0.15 * np.sin(pitch)], [st.com[2], st.com[2] + 0.15 * np.cos(pitch)],
                 color="tab:orange", lw=3)
    fig.tight_layout()
    canvas.draw()
    frame = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    return frame
