"""Largest fraction of the Fig. 3 push that a plant recovers, per NMPC / replanning variant.

    python -m benchmarks.fig3_push_fraction --out runs/fig3_fraction [--plant ipf]

For each variant (SQP iterations and termination rule, replan period, adaptive step timing) the
push of ``fig3_finite_feet`` (180 N forward + 100 N left for 0.1 s at 2 s) is scaled by a
factor found by bisection (to 1 %): the largest factor with no fall over the 6 s run.
Writes ``fraction.json`` and ``fraction.md``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from tqdm.auto import tqdm

from ipf_env.core.pushes import Push
from ipf_env.core.scenario import load_scenario
from ipf_env.ipf.simulation import run_ipf
from tuning.cells import ResultStore
from tuning.executor import add_executor_arguments, make_executor

VARIANTS = {
    "paper (N_s=3, min rule, replan 0.1 s)": ({"max_iterations": 3, "termination": "min"}, 0.1),
    "converged (N_s=20, max rule, replan 0.1 s)": ({"max_iterations": 20, "termination": "max"}, 0.1),
    "paper SQP, replan 0.05 s": ({"max_iterations": 3, "termination": "min"}, 0.05),
    "converged, replan 0.05 s": ({"max_iterations": 20, "termination": "max"}, 0.05),
    "converged, replan 0.02 s": ({"max_iterations": 20, "termination": "max"}, 0.02),
    # the same NMPC with adaptive step timing (nmpc: finite_feet_timing)
    "paper SQP, replan 0.05 s, adaptive timing": ({"max_iterations": 3, "termination": "min"}, 0.05, "finite_feet_timing"),
    "converged, replan 0.05 s, adaptive timing": ({"max_iterations": 20, "termination": "max"}, 0.05, "finite_feet_timing"),
}


def recovers(scenario, factor: float, plant: str) -> bool:
    base = scenario.pushes[0]
    push = Push(time=base.time, duration=base.duration, force=tuple(factor * f for f in base.force))
    return not run_ipf(scenario.model_copy(update={"pushes": (push,)}), plant).summary["fell"]


def largest_fraction(scenario, plant: str, hi: float = 2.0, tol: float = 0.01) -> float:
    if not recovers(scenario, 0.0, plant):
        return 0.0
    lo = 0.0
    if recovers(scenario, hi, plant):
        return hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if recovers(scenario, mid, plant) else (lo, mid)
    return lo


def variant_fraction(scenario_name: str, name: str, plant: str) -> dict:
    """One variant's bisection (a task of the executor)."""
    sqp, replan, *nmpc = VARIANTS[name]
    base = load_scenario(scenario_name)
    sc = base.model_copy(update={"replan_period": replan, "nmpc_overrides": {**base.nmpc_overrides, "sqp": sqp},
                                 **({"nmpc": nmpc[0]} if nmpc else {})})
    start = time.perf_counter()
    frac = largest_fraction(sc, plant)
    return {"fraction": frac, "force_N": [frac * f for f in base.pushes[0].force], "search_s": time.perf_counter() - start}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--plant", default="ipf", choices=["ipf", "ipf_ideal"])
    parser.add_argument("--scenario", default="fig3_finite_feet")
    add_executor_arguments(parser)
    args = parser.parse_args(argv)
    out = Path(args.out)
    # resumable: each finished variant is appended to variants.jsonl
    store = ResultStore(out / "variants.jsonl", {"scenario": args.scenario, "plant": args.plant})
    todo = [(args.scenario, name, args.plant) for name in VARIANTS if name not in store.results]
    executor = make_executor(args.executor, args.workers, args.address)
    try:
        with tqdm(total=len(todo), desc="variants") as bar:
            for (_, name, _), row in executor.run(variant_fraction, todo):
                store.add(name, row)
                bar.update(1)
    finally:
        executor.close()
    rows = {name: store.results[name] for name in VARIANTS}
    (out / "fraction.json").write_text(json.dumps({"plant": args.plant, "variants": rows}, indent=2))
    lines = [f"| variant ({args.plant}) | largest fraction of the Fig. 3 push | force [N] |", "|---|---|---|"]
    for name, r in rows.items():
        lines.append(f"| {name} | {r['fraction']:.2f} | {r['force_N'][0]:.0f} fwd + {r['force_N'][1]:.0f} left |")
    (out / "fraction.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
