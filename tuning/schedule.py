"""How a scheduler's actions change with the situation, from an episode evaluation.

    python -m tuning.schedule --episodes DIR [--names com height hip stepping ankle timing] --out DIR

Reads ``DIR/episodes.jsonl`` (``tuning.evaluate --episodes``) and, for every action, plots its
mean over the half second after each push (``push_action``; the whole episode's mean where an
episode has no push) against the episode's payload, friction, floor tilt and largest push
impulse: binned means with their standard errors, and the least-squares slope of each. Writes
``DIR/schedule.png`` and ``DIR/schedule.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .cells import ResultStore
from .episodes import BREAKDOWNS

#: The situations the actions are plotted against (keys of an episode row).
SITUATIONS = ("payload", "friction", "floor_tilt_rad", "push_impulse_Ns")


def read_rows(folder: Path) -> list[dict]:
    path = folder / "episodes.jsonl"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no episode evaluation there (python -m tuning.evaluate --episodes ...)")
    header = json.loads(path.read_text().splitlines()[0])["job"]
    return list(ResultStore(path, header).results.values())


def dependence(rows: list[dict], names: list[str]) -> dict:
    """Per situation and action: binned means, standard errors and the least-squares slope."""
    actions = np.array([r["push_action"] or r["mean_action"] for r in rows], float)
    out = {}
    for key in SITUATIONS:
        x = np.array([r.get(key) if r.get(key) is not None else np.nan for r in rows], float)
        ok = np.isfinite(x)
        edges = BREAKDOWNS[key]
        per = {}
        for j, name in enumerate(names):
            y = actions[ok, j]
            bins = []
            for i in range(len(edges) - 1):
                sel = (x[ok] >= edges[i]) & (x[ok] <= edges[i + 1])
                if sel.sum():
                    bins.append({"bin": [edges[i], edges[i + 1]], "mean": float(y[sel].mean()),
                                 "sem": float(y[sel].std(ddof=1) / np.sqrt(sel.sum())) if sel.sum() > 1 else 0.0,
                                 "episodes": int(sel.sum())})
            slope = float(np.polyfit(x[ok], y, 1)[0]) if ok.sum() > 2 and np.ptp(x[ok]) > 0 else 0.0
            per[name] = {"bins": bins, "slope_per_unit": slope}
        out[key] = per
    return out


def plot(dep: dict, names: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SITUATIONS), figsize=(3.4 * len(SITUATIONS), 3.3), sharey=True)
    for ax, key in zip(axes, SITUATIONS, strict=True):
        for name in names:
            bins = dep[key][name]["bins"]
            x = [0.5 * sum(b["bin"]) for b in bins]
            ax.errorbar(x, [b["mean"] for b in bins], yerr=[b["sem"] for b in bins], marker="o", capsize=2,
                        label=name)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel(key)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("action after a push (0 = Table II)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tuning.schedule", description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", required=True, help="a tuning.evaluate --episodes output folder")
    parser.add_argument("--names", nargs="*", help="the actions' names (default: a0, a1, ...)")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    try:
        rows = read_rows(Path(args.episodes))
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    dim = len(rows[0]["mean_action"])
    names = args.names or [f"a{i}" for i in range(dim)]
    if len(names) != dim:
        print(f"error: --names has {len(names)} names, the actions are {dim}", file=sys.stderr)
        return 2
    dep = dependence(rows, names)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "schedule.json").write_text(json.dumps(dep, indent=2))
    plot(dep, names, out / "schedule.png")
    for key in SITUATIONS:
        print(key, {n: round(dep[key][n]["slope_per_unit"], 3) for n in names})
    return 0


if __name__ == "__main__":
    sys.exit(main())
