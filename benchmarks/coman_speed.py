"""Real-time factor of the COMAN closed loop (NMPC + whole-body tracking + MuJoCo physics).

    python -m benchmarks.coman_speed [--scenario coman_walk] [--repeats 3]

Runs the scenario single-threaded without recording and reports simulated seconds per
wall second, and where the time goes: NMPC solves (their own timers), MuJoCo ``mj_step``
(timed by wrapping it), and the rest (tracking: references, IK, feed-forward, Python).
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco  # noqa: E402

import ipf_env.coman.simulation as coman_simulation  # noqa: E402
from ipf_env.scenarios.config import load_scenario  # noqa: E402


class _TimedMujoco:
    """Stand-in for the ``mujoco`` module inside coman_simulation that times ``mj_step``."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0

    def __getattr__(self, name):
        return getattr(mujoco, name)

    def mj_step(self, m, d):
        t = time.perf_counter()
        mujoco.mj_step(m, d)
        self.seconds += time.perf_counter() - t
        self.calls += 1


def measure(name: str) -> dict:
    sc = load_scenario(name)
    timed = _TimedMujoco()
    coman_simulation.mujoco = timed
    try:
        start = time.perf_counter()
        sim = coman_simulation.ComanSimulation(sc, record=False)
        solve_ms = 0.0
        while sim.time < sc.duration - 1e-9 and not sim.fell:
            sim.control_step()
            solve_ms += sim.plan.solve_time_ms
        wall = time.perf_counter() - start
    finally:
        coman_simulation.mujoco = mujoco
    return {"scenario": name, "simulated_s": sim.time, "wall_s": wall, "realtime_factor": sim.time / wall,
            "fell": sim.fell, "nmpc_s": solve_ms / 1e3, "physics_s": timed.seconds, "mj_steps": timed.calls,
            "tracking_and_rest_s": wall - solve_ms / 1e3 - timed.seconds}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="coman_walk")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    runs = [measure(args.scenario) for _ in range(args.repeats)]
    best = max(runs, key=lambda r: r["realtime_factor"])
    print(json.dumps(best, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
