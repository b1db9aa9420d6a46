"""Digest of every shipped scenario's result, to show that a refactor changed no number.

    python -m benchmarks.scenario_digest --out runs/digest_before.json
    ... refactor ...
    python -m benchmarks.scenario_digest --out runs/digest_after.json --compare runs/digest_before.json

Each shipped scenario runs on its own plant (the IPF ones on ``ipf`` and ``ipf_ideal``); the
digest keeps its summary without the wall-clock fields (solve times) and a SHA-256 of every
trajectory array, so "identical" means bit for bit. ``--compare`` lists what differs and exits 1.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

WALL_CLOCK = {"solve_time_ms"}


def digest(name: str, plant: str) -> dict:
    from ipf_env.scenarios.config import load_scenario
    from ipf_env.scenarios.runner import run_scenario

    result = run_scenario(load_scenario(name), plant)
    summary = {k: v for k, v in result.summary.items() if k not in WALL_CLOCK}
    arrays = {k: hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()[:16]
              for k, v in sorted(result.trajectory.items())}
    return {"summary": summary, "trajectory_sha256": arrays}


def shipped() -> list[tuple[str, str]]:
    from ipf_env.scenarios.config import SCENARIO_DIR, load_scenario

    runs = []
    for path in sorted(SCENARIO_DIR.glob("*.yaml")):
        plant = load_scenario(path.stem).plant
        runs += [(path.stem, p) for p in (("ipf", "ipf_ideal") if plant != "coman" else ("coman",))]
    return runs


def differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    out = []
    for key in sorted(set(a) | set(b)):
        where = f"{prefix}{key}"
        if key not in a or key not in b:
            out.append(f"{where}: only in {'after' if key not in a else 'before'}")
        elif isinstance(a[key], dict) and isinstance(b[key], dict):
            out += differences(a[key], b[key], where + ".")
        elif a[key] != b[key]:
            out.append(f"{where}: {a[key]!r} -> {b[key]!r}")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True, help="JSON file to write")
    parser.add_argument("--compare", help="a digest written before: list the differences, exit 1 if any")
    args = parser.parse_args(argv)
    out = {}
    for name, plant in shipped():
        start = time.perf_counter()
        out[f"{name}@{plant}"] = digest(name, plant)
        print(f"{name} on {plant}: {time.perf_counter() - start:.1f} s", flush=True)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1, sort_keys=True))
    if args.compare:
        diff = differences(json.loads(Path(args.compare).read_text()), json.loads(Path(args.out).read_text()))
        print("\n".join(diff) if diff else f"identical to {args.compare}: {len(out)} runs")
        return 1 if diff else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
