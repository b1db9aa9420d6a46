"""Reproduce the paper's Table I: achieved termination value and time per NMPC solve vs N_s.

    python -m benchmarks.table1 --out DIR [--backends daqp quadprog quadprog:unscaled ...] [--passes 3]

The NMPC states come from one closed-loop run of ``fig3_finite_feet`` on the physical IPF
plant (walking up the stairs and recovering the push; 120 solves). For every installed
qpsolvers backend and N_s = 1..6 a fresh controller replays that sequence (warm-started
from its own previous plan, as in a control loop) with ``tolerance = 0`` so that exactly
N_s SQP iterations run (``NAME:unscaled`` runs a backend on the unpreconditioned QP, ``NAME:timing``
the NMPC with adaptive step timing, ``timing`` of ``finite_feet_timing``, and ``NAME:timing_next`` that
of ``finite_feet_timing_next``: its time includes the candidate solves of the replans that trigger them), and we record eq. 12's value (min rule) after the last iteration
and the wall time of each solve (problem build + SQP). Writes ``DIR/table1.json``
(``{backend: {N_s: {termination, median_ms, p90_ms, failures}}}``) and ``DIR/table1.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import qpsolvers
from tqdm.auto import tqdm

from ipf_env.core.scenario import load_scenario
from ipf_env.ipf.simulation import run_ipf
from nmpc import NMPC

PAPER_EPS = {1: 1e-2, 2: 2e-6, 3: 1e-8, 4: 4e-9, 5: 8e-10, 6: 2e-10}
PAPER_MS = {1: 1.31, 2: 2.36, 3: 3.39, 4: 4.21, 5: 4.90, 6: 5.52}


class RecordingNMPC(NMPC):
    """An NMPC that keeps the inputs of every solve."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.log: list[tuple] = []

    def solve(self, state, gs, t=0.0):
        self.log.append((state, gs, t))
        return super().solve(state, gs, t)


def reference_sequence(scenario_name: str = "fig3_finite_feet"):
    sc = load_scenario(scenario_name)
    cfg = sc.nmpc_config()
    ctl = RecordingNMPC(cfg, sc.gait_with_passages(), sc.replan_period)
    run_ipf(sc, "ipf", controller=ctl)
    return sc, cfg, ctl.log


def cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--backends", nargs="*", default=None, help="default: every installed qpsolvers backend")
    parser.add_argument("--passes", type=int, default=3, help="replays of the sequence per cell")
    parser.add_argument("--max-ns", type=int, default=6)
    args = parser.parse_args(argv)
    backends = args.backends or list(qpsolvers.available_solvers) + [
        b + ":unscaled" for b in ("quadprog", "daqp") if b in qpsolvers.available_solvers] + ["daqp:timing"]
    sc, cfg, log = reference_sequence()
    table: dict = {}
    cells = [(b, n) for b in backends for n in range(1, args.max_ns + 1)]
    for backend, ns in tqdm(cells, desc="Table I cells"):
        name, _, variant = backend.partition(":")
        c = cfg.with_sqp(backend=name, max_iterations=ns, tolerance=0.0, scale=variant != "unscaled")
        if variant in ("timing", "timing_next"):
            from nmpc import load_nmpc_config

            c = c.model_copy(update={"timing": load_nmpc_config("finite_feet_" + variant).timing})
        ctl = NMPC(c, sc.gait_with_passages(), sc.replan_period)
        times, terms, failures = [], [], 0
        for _ in range(args.passes):
            ctl.reset()
            for state, gs, t in log:
                plan = ctl.solve(state, gs, t)
                times.append(plan.solve_time_ms)
                if np.isfinite(plan.termination):
                    terms.append(plan.termination)
                failures += plan.qp_failures
        table.setdefault(backend, {})[ns] = {
            "termination": float(np.median(terms)) if terms else float("nan"),
            "median_ms": float(np.median(times)),
            "p90_ms": float(np.percentile(times, 90)),
            "failures": int(failures),
            "solves": len(times),
            "candidate_solves_per_pass": int(ctl.candidate_solves),
        }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {"cpu": cpu_name(), "python": platform.python_version(), "numpy": np.__version__,
            "qpsolvers": qpsolvers.__version__, "scenario": "fig3_finite_feet on ipf", "solves_per_cell": len(log) * args.passes,
            "date": time.strftime("%Y-%m-%d")}
    (out / "table1.json").write_text(json.dumps({**{b: {str(k): v for k, v in d.items()} for b, d in table.items()},
                                                 "_meta": meta}, indent=2))
    ns_cols = list(range(1, args.max_ns + 1))
    lines = [f"Machine: {meta['cpu']}, Python {meta['python']}; {meta['solves_per_cell']} solves per cell "
             f"(states of {meta['scenario']}).", "",
             "| | " + " | ".join(f"N_s={n}" for n in ns_cols) + " |", "|---|" + "---|" * len(ns_cols),
             "| paper: eps | " + " | ".join(f"{PAPER_EPS[n]:.0e}" for n in ns_cols) + " |",
             "| paper: t [ms] (C++, QuadProg++) | " + " | ".join(f"{PAPER_MS[n]:.2f}" for n in ns_cols) + " |"]
    for b in backends:
        d = table[b]
        lines.append(f"| {b}: termination (median) | " + " | ".join(f"{d[n]['termination']:.0e}" for n in ns_cols) + " |")
        lines.append(f"| {b}: median / p90 [ms] | " + " | ".join(f"{d[n]['median_ms']:.2f} / {d[n]['p90_ms']:.2f}" for n in ns_cols) + " |")
        lines.append(f"| {b}: failed QPs | " + " | ".join(str(d[n]["failures"]) for n in ns_cols) + " |")
    (out / "table1.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
