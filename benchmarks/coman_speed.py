"""Real-time factor of the COMAN closed loop (NMPC + whole-body tracking + MuJoCo physics).

    python -m benchmarks.coman_speed [--scenario coman_walk] [--repeats 3] [--trackers wbc,servo]

Runs the scenario single-threaded without recording, once per tracker (``tracking.controller``),
and Gymnasium's ``Humanoid-v5`` in the same run for scale (this machine is shared: compare the
ratio, not the raw number). Reports simulated seconds per wall second, the best of ``--repeats``
plain runs in one process (the first builds the NMPC's problem structures, which the later ones
share); each plain run is followed at once by Humanoid-v5 for the same wall time, and
``ratio_to_humanoid_v5`` is the median over the runs of the two real-time factors' ratio
(``ratio_range`` their range: the machine's speed drifts between seconds, so the reference is
measured beside each run, not once). Then where the time goes, from one more run with timers:
NMPC solves (their own timers), MuJoCo physics (``mj_step1`` + ``mj_step2``, timed by wrapping them), the whole-body QP (its
solves, timed the same way), and the rest (references, IK, Python). The timers cost time of their
own, so the breakdown's wall time (``timed_wall_s``) exceeds the plain runs'.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco  # noqa: E402

import ipf_env.coman.simulation as coman_simulation  # noqa: E402
from benchmarks.env_speed import humanoid_v5  # noqa: E402
from ipf_env.core.scenario import load_scenario  # noqa: E402


class _TimedMujoco:
    """Stand-in for the ``mujoco`` module inside coman_simulation that times the physics step."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0

    def __getattr__(self, name):
        return getattr(mujoco, name)

    def mj_step1(self, m, d):
        t = time.perf_counter()
        mujoco.mj_step1(m, d)
        self.seconds += time.perf_counter() - t

    def mj_step2(self, m, d):
        t = time.perf_counter()
        mujoco.mj_step2(m, d)
        self.seconds += time.perf_counter() - t
        self.calls += 1


def _scenario(name: str, tracker: str, landing: str | None = None):
    sc = load_scenario(name)
    extra = {} if landing is None else {"landing": landing}
    return sc.updated(tracking={**sc.tracking_options(), "controller": tracker, **extra})


def plain_run(name: str, tracker: str, landing: str | None = None) -> dict:
    """One closed-loop run without timers: its wall time and real-time factor."""
    sc = _scenario(name, tracker, landing)
    start = time.perf_counter()
    sim = coman_simulation.ComanSimulation(sc, record=False)
    while sim.time < sc.duration - 1e-9 and not sim.fell:
        sim.control_step()
    wall = time.perf_counter() - start
    return {"simulated_s": sim.time, "wall_s": wall, "realtime_factor": sim.time / wall, "fell": sim.fell}


def measure(name: str, tracker: str, landing: str | None = None) -> dict:
    """One run with timers around the NMPC, the physics and the whole-body QP."""
    sc = _scenario(name, tracker, landing)
    timed = _TimedMujoco()
    coman_simulation.mujoco = timed
    try:
        start = time.perf_counter()
        sim = coman_simulation.ComanSimulation(sc, record=False)
        qp = {"s": 0.0, "n": 0}
        if sim.wbc is not None:
            torques = sim.wbc.torques

            def timed_torques(*a, **k):
                t = time.perf_counter()
                out = torques(*a, **k)
                qp["s"] += time.perf_counter() - t
                qp["n"] += 1
                return out

            sim.wbc.torques = timed_torques
        solve_ms = 0.0
        while sim.time < sc.duration - 1e-9 and not sim.fell:
            sim.control_step()
            solve_ms += sim.plan.solve_time_ms
        wall = time.perf_counter() - start
    finally:
        coman_simulation.mujoco = mujoco
    return {"scenario": name, "tracker": tracker, "simulated_s": sim.time, "timed_wall_s": wall,
            "fell": sim.fell, "nmpc_s": solve_ms / 1e3, "physics_s": timed.seconds,
            "mj_steps": timed.calls, "wbc_qp_s": qp["s"], "wbc_solves": qp["n"],
            "wbc_us_per_solve": 1e6 * qp["s"] / qp["n"] if qp["n"] else None,
            "rest_s": wall - solve_ms / 1e3 - timed.seconds - qp["s"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="coman_walk")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--trackers", default="wbc,servo", help="comma-separated tracking.controller values")
    parser.add_argument("--landing", choices=["clock", "contact"], help="tracking.landing (default: the scenario's)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats} must be >= 1")
    reference = humanoid_v5()
    rows, human = [], []
    for tracker in args.trackers.split(","):
        runs, ratios = [], []
        for _ in range(args.repeats):
            run = plain_run(args.scenario, tracker, args.landing)
            wall, simulated, _ = reference.run(seconds=run["wall_s"])
            human.append(simulated / wall)
            runs.append(run)
            ratios.append(run["realtime_factor"] / human[-1])
        best = max(runs, key=lambda r: r["realtime_factor"])
        rows.append({"scenario": args.scenario, "tracker": tracker, "landing": args.landing, **best,
                     "first_run_wall_s": runs[0]["wall_s"], **measure(args.scenario, tracker, args.landing),
                     "ratio_to_humanoid_v5": statistics.median(ratios), "ratio_range": [min(ratios), max(ratios)]})
    reference.close()
    print(json.dumps(rows + [{"env": "Humanoid-v5", "realtime_factor": max(human),
                              "realtime_factor_median": statistics.median(human)}], indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
