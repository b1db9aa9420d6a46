"""Largest forward push COMAN recovers while stepping in place, per strategy set (paper Sec. IV-B.1).

    python -m benchmarks.coman_push_table --out DIR [--step 5] [--time 2.4]

For ``ablation_ankle`` (ankle only), ``ablation_ankle_hip`` (ankle + hip) and
``finite_feet`` (ankle + hip + stepping + height), the push of
``configs/scenarios/coman_push_step_in_place.yaml`` (forward, 0.1 s, at 2.4 s on the
simulation clock: mid-step) is bisected to ``--step`` N: the largest force after which the
robot does not fall within the 6 s run. Also run at a touchdown onset (``--touchdown``) to
show the phase dependence. Writes ``DIR/push_table.json`` and ``DIR/push_table.md``.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ipf_env.coman_simulation import ComanSimulation
from ipf_env.pushes import Push
from ipf_env.scenario_config import load_scenario

CONFIGS = {"ablation_ankle": "ankle", "ablation_ankle_hip": "ankle + hip", "finite_feet": "ankle + hip + stepping + height"}
PAPER_N = {"ablation_ankle": 100, "ablation_ankle_hip": 125, "finite_feet": 155}


def recovers(nmpc: str, force: float, onset: float) -> bool:
    sc = load_scenario("coman_push_step_in_place")
    sc = sc.model_copy(update={"nmpc": nmpc, "pushes": (Push(time=onset, duration=0.1, force=(force, 0.0, 0.0)),)})
    sim = ComanSimulation(sc, record=False)
    while sim.time < sc.duration - 1e-9 and not sim.fell:
        sim.control_step()
    return not sim.fell


def largest_force(nmpc: str, onset: float, step: float, hi: float = 500.0) -> dict:
    """Bisection on a grid of ``step`` N (assumes falling is monotonic in the force)."""
    start = time.perf_counter()
    lo_k, hi_k = 0, int(hi // step)
    if recovers(nmpc, hi_k * step, onset):
        return {"force_N": hi_k * step, "bracket": None, "seconds": time.perf_counter() - start}
    while hi_k - lo_k > 1:
        mid = (lo_k + hi_k) // 2
        if recovers(nmpc, mid * step, onset):
            lo_k = mid
        else:
            hi_k = mid
    return {"force_N": lo_k * step, "first_fall_N": hi_k * step, "seconds": time.perf_counter() - start}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--step", type=float, default=5.0)
    parser.add_argument("--time", type=float, default=2.4, help="push onset on the simulation clock, s")
    parser.add_argument("--touchdown", type=float, default=2.8, help="second onset, at a touchdown, s")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    jobs = [(name, onset) for onset in (args.time, args.touchdown) for name in CONFIGS]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(largest_force, [j[0] for j in jobs], [j[1] for j in jobs], [args.step] * len(jobs)))
    table = {f"{name}@{onset}": r for (name, onset), r in zip(jobs, results)}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "push_table.json").write_text(json.dumps(table, indent=2))
    lines = [f"| strategies (config) | paper | push at {args.time} s (mid-step) | push at {args.touchdown} s (touchdown) |",
             "|---|---|---|---|"]
    for name, label in CONFIGS.items():
        a, b = table[f"{name}@{args.time}"], table[f"{name}@{args.touchdown}"]
        lines.append(f"| {label} (`{name}`) | {PAPER_N[name]} N | {a['force_N']:.0f} N | {b['force_N']:.0f} N |")
    (out / "push_table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
