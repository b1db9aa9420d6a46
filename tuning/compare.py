"""Compare controllers on one push sweep: a table and the plots of every controller together.

    python -m tuning.compare --controllers hand-tuned best-constant learned [--env ...] [--forces ...]
        [--directions K] [--phases P] [--seed S] --out DIR

Runs ``tuning.evaluate`` for each controller into ``DIR/<controller>/`` (or reuses
``--summaries`` of earlier runs) and writes ``DIR/comparison.json``, ``DIR/comparison.md``,
``DIR/success_vs_force.png`` and ``DIR/max_force_polar.png``.

``--episodes N [--seed S]``: the fall rates over the same N episodes of the env's distribution
(:mod:`tuning.episodes`), each controller paired against the first and against the first
constant (``DIR/comparison.md``, ``DIR/fall_rate.png``).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

from nmpc.exceptions import ConfigError

from .episodes import evaluate_episodes, paired, plot_breakdowns
from .evaluate import add_sweep_arguments, episode_spec, evaluate, spec_from_args
from .executor import make_executor
from .report import plot_polar, plot_success_vs_force
from .sweep import bootstrap_ci


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(name).stem if name.endswith((".zip", ".json")) else name)


def per_condition(summary: dict) -> np.ndarray:
    """Max recoverable force per (direction, phase), flattened."""
    return np.concatenate([v["per_phase"] for v in summary["max_recoverable_force_N"]["per_direction"].values()])


def paired_difference(a: dict, b: dict, seed: int = 0) -> tuple[float, float, float]:
    """Mean of ``a - b`` over the same (direction, phase) conditions, with a 95 % bootstrap CI."""
    d = per_condition(a) - per_condition(b)
    lo, hi = bootstrap_ci(d, np.random.default_rng(seed))
    return float(d.mean()), lo, hi


def _read_summary(path: Path) -> dict:
    """A sweep's summary.json, given as the file or the sweep's folder."""
    file = path / "summary.json" if path.is_dir() else path
    if not file.is_file():
        raise ConfigError(f"--summaries {path}: no summary.json there (a tuning.evaluate --out folder or its "
                          "summary.json)")
    return json.loads(file.read_text())


def label_runs(summaries: list[dict]) -> None:
    """Name each run in the table and plots: the controller, and the env and its kwargs where the runs
    differ in them (the same sweep on two plants, or with two NMPC configs: ``--summaries``)."""
    ids = {s["env"] for s in summaries}
    kwargs = {json.dumps(s["env_kwargs"], sort_keys=True) for s in summaries}
    modes = {s.get("onset_by", "clock") for s in summaries}  # (summaries before the field: clock)
    for s in summaries:
        label = s["controller"]
        if len(ids) > 1:
            label += f" on {s['env'].split('/')[-1]}"
        if len(kwargs) > 1 and s["env_kwargs"]:
            label += " (" + ", ".join(f"{k}={v}" for k, v in sorted(s["env_kwargs"].items())) + ")"
        if len(modes) > 1:  # pushed at other times: paired by step phase or by clock, not both
            label += f" [onsets by {s.get('onset_by', 'clock')}]"
        s["label"] = label


def table(summaries: list[dict]) -> str:
    dirs = list(summaries[0]["max_recoverable_force_N"]["per_direction"])
    head = "| controller | mean max recoverable force [N] (95% CI) | vs hand-tuned | success rate | " + \
           " | ".join(f"{d} deg" for d in dirs) + " |"
    lines = [head, "|---|---|---|---|" + "---|" * len(dirs)]
    # "vs hand-tuned": against the first hand-tuned run (with two plants: the first summary given)
    base = next((s for s in summaries if s["controller"] == "hand-tuned"), None)  # the first one
    const = next((s for s in summaries if "constant" in s["controller"]), None)
    for s in summaries:
        m = s["max_recoverable_force_N"]["overall"]
        b = base["max_recoverable_force_N"]["overall"]["mean"] if base else 0.0
        rel = f"{100 * (m['mean'] / b - 1):+.1f} %" if b > 0 else (f"+{m['mean'] - b:.0f} N" if base else "-")
        per = [f"{v['mean']:.0f}" for v in s["max_recoverable_force_N"]["per_direction"].values()]
        lines.append(f"| {s.get('label', s['controller'])} | {m['mean']:.1f} ({m['ci95'][0]:.1f}-{m['ci95'][1]:.1f}) | {rel} | "
                     f"{s['success_rate']['overall']:.3f} | " + " | ".join(per) + " |")
    lines += ["", "Paired differences (same directions and onsets), mean and 95 % bootstrap CI, N:", "",
              "| controller | vs hand-tuned | vs best-constant |", "|---|---|---|"]
    for s in summaries:
        cells = []
        for ref in (base, const):
            if ref is None or ref is s:
                cells.append("-")
            else:
                d, lo, hi = paired_difference(s, ref)
                cells.append(f"{d:+.1f} ({lo:+.1f} to {hi:+.1f})")
        lines.append(f"| {s.get('label', s['controller'])} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines) + "\n"


def episode_table(summaries: list[dict], rows: list[list[dict]]) -> tuple[str, list[dict]]:
    """The fall rates, and each controller against the first one and the first constant (paired)."""
    base = 0
    const = next((i for i, s in enumerate(summaries) if "constant" in s["controller"]), None)
    lines = ["| controller | fall rate (95% Wilson) | vs " + summaries[base]["label"] + " (paired 95% CI; ratio; "
             "McNemar p) | vs " + (summaries[const]["label"] if const is not None else "constant") + " |",
             "|---|---|---|---|"]
    pairs = []
    for i, s in enumerate(summaries):
        f = s["fall_rate"]
        cells = []
        for j in (base, const):
            if j is None or j == i:
                cells.append("-")
                continue
            p = paired(rows[i], rows[j])
            pairs.append({"controller": s["label"], "against": summaries[j]["label"], **p})
            ratio = f"{p['ratio']:.2f}x" if p["ratio"] is not None else "-"
            cells.append(f"{p['difference']:+.3f} ({p['ci95'][0]:+.3f} to {p['ci95'][1]:+.3f}); {ratio}; "
                         f"p = {p['mcnemar_p']:.3g}")
        lines.append(f"| {s['label']} | {f['rate']:.3f} ({f['ci95'][0]:.3f}-{f['ci95'][1]:.3f}) | {cells[0]} | "
                     f"{cells[1]} |")
    return "\n".join(lines) + "\n", pairs


def compare_episodes(args, out: Path) -> int:
    """``--episodes``: every controller over the same episodes, then the paired table."""
    start = time.perf_counter()
    summaries, rows = [], []
    executor = make_executor(args.executor, args.workers, args.address)
    try:
        for c in args.controllers:
            env_id, kwargs, n, seed = episode_spec(args, c)
            s, r = evaluate_episodes(c, env_id, kwargs, n, seed, out / _slug(c), executor, not args.quiet)
            summaries.append(s)
            rows.append(r)
    finally:
        executor.close()
    for s in summaries:
        s["label"] = s["controller"]
    md, pairs = episode_table(summaries, rows)
    s0 = summaries[0]
    header = (f"Episodes: {s0['env']}, seeds {s0['seeds']['first']}-{s0['seeds']['last']} ({s0['episodes']}), the "
              f"same for every controller; wall time {time.perf_counter() - start:.0f} s.\n\n")
    (out / "comparison.md").write_text(header + md)
    (out / "comparison.json").write_text(json.dumps({"summaries": summaries, "paired": pairs}, indent=2))
    plot_breakdowns(summaries, out / "fall_rate.png")
    print(header + md)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tuning.compare", description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", nargs="+", default=["hand-tuned", "best-constant", "learned"])
    parser.add_argument("--summaries", nargs="*", default=[], help="reuse summary.json files (or the sweep folders holding them) instead of running")
    parser.add_argument("--out", required=True)
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    out = Path(args.out)
    start = time.perf_counter()
    if args.episodes:
        try:
            return compare_episodes(args, out)
        except (ConfigError, ValueError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    try:
        summaries = [_read_summary(Path(p)) for p in args.summaries]
        if not args.summaries:
            spec = spec_from_args(args)
            executor = make_executor(args.executor, args.workers, args.address)
            try:
                for c in args.controllers:
                    summaries.append(evaluate(c, spec, out / _slug(c), args.workers, not args.quiet, executor,
                                              args.full_grid))
            finally:
                executor.close()
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    label_runs(summaries)
    md = table(summaries)
    s0 = summaries[0]
    header = (f"Sweep: {s0['env']} {s0['env_kwargs']}, forces {s0['forces_N'][0]:g}-{s0['forces_N'][-1]:g} N, "
              f"{len(s0['directions_deg'])} directions, {s0['phases']} onsets per gait cycle, pushes of "
              f"{s0['push_duration_s']} s, seed {s0['seeds']['base']}; wall time {time.perf_counter() - start:.0f} s.\n\n")
    (out / "comparison.md").write_text(header + md)
    (out / "comparison.json").write_text(json.dumps(summaries, indent=2))
    plot_success_vs_force(summaries, out / "success_vs_force.png")
    plot_polar(summaries, out / "max_force_polar.png")
    print(header + md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
