"""Touchdown benchmark: do the robot's steps land where and when the NMPC plans them?

    python -m benchmarks.touchdown --fixed runs/v1_fixed/summary.json --adaptive runs/v1_timing/summary.json \\
        --out runs/touchdown

Over the pushed episodes of a push-recovery sweep (``tuning.evaluate``'s ``summary.json``: its
grid, seed and env kwargs; every force of each (direction, onset) condition up to the largest it
recovered, the push on the gait clock as the sweep puts it; with ``--episodes-of SUMMARY`` every
mode runs that sweep's episodes instead, like with like), with Table II's weights, per step:

* **lateness**: the swing foot's first flat contact on an upward surface once it may land (the
  simulation's own rule: ``min_swing_fraction`` of its swing passed, with clock landing
  ``landing_phase``), seen at every physics tick while its step runs and after it, minus the step's
  planned end (the clock's end at the step's last tick), s; ``touch_lateness_s`` the same for its
  first contact of any kind (a heel or a toe, before it rolls flat);
* **landing error**: the landed ankle's xy 50 ms after that contact against the step's final
  planned foothold, m;
* **support error**: over the stance on the landed foot, while it lies flat, the distance between
  the NMPC's support and the stance sole (ankle xy, sole height), p95 of the physics ticks, m; the
  same at the NMPC's solves only (the first physics tick after each, the support the solve was
  given: between solves the support, like every NMPC input, is the last solve's); and the fraction
  of the stance's contact ticks with the foot not flat (rolling over an edge);
* **reference discontinuity**: from lift-off on, the largest change of the swing ankle's reference
  over one IK period beyond its previous velocity's extrapolation, m (the velocity the whole-body
  QP is given: the reference's own, or the previous period's move);
* **torque-limit fraction**: the fraction of the step's physics ticks with a leg actuator at its
  torque limit.

Each step also records ``ended_s``, when the simulation ended it (on its landing, or
``max_lateness`` after the planned end without one). A step is *re-timed* when its planned
duration differs from the nominal T by more than one physics tick. Writes ``touchdown.json`` (every step, and the aggregates per timing mode) and
``touchdown.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

SETTLE = 0.05  # s after the contact at which the landed ankle is measured


def trace_episode(env_id: str, env_kwargs: dict, push: dict, seed: int, horizon: float) -> list[dict]:
    """One episode with Table II's weights and one push; per finished step its touchdown figures."""
    import gymnasium as gym

    import ipf_env  # noqa: F401
    from ipf_env.coman.model import OTHER

    env = gym.make(env_id, **env_kwargs)
    env.reset(seed=seed, options={"pushes": [push]})
    sim = env.unwrapped.sim
    ix = sim.ix
    leg_act = np.concatenate([ix.act_leg["L"], ix.act_leg["R"]])
    limits = sim.model.actuator_forcerange[leg_act]
    ik_ticks = sim.ik_ticks
    steps: list[dict] = []
    support_errors: dict[int, list[float]] = {}  # per step index: the stance's support errors (foot flat)
    solve_errors: dict[int, list[float]] = {}  # the same at the first tick after each NMPC solve
    last_solve = None  # the time of the plan seen at the previous tick
    rolled: dict[int, int] = {}  # per step index: stance ticks in contact but not flat

    def step_state(index: int, pending: list) -> dict:
        """What is gathered over one running step (``pending``: the ended steps still settling)."""
        return {"index": index, "ticks": 0, "limit": 0, "refs": [], "end": None, "duration": None,
                "foothold": None, "contact_time": None, "touch_time": None, "pending": pending}

    state = step_state(sim.step_index, [])

    def swing_reference():
        if sim.contact_landing and sim.lifted:
            p, v, _ = sim.swing_gen.sample(sim.time)
            return p, v
        return sim.ankle_target[OTHER[sim.stance_side(sim.step_index)]].copy(), None

    def close_step(st):
        refs = st["refs"]
        disc = 0.0
        for k in range(1, len(refs) - 1):
            (p0, v0), (p1, _) = refs[k], refs[k + 1]
            if v0 is None:  # the QP's velocity: the previous period's move
                v0 = (refs[k][0] - refs[k - 1][0]) / (ik_ticks * sim.h)
            disc = max(disc, float(np.max(np.abs(p1 - (p0 + v0 * ik_ticks * sim.h)))))
        ended = next((r["t_end"] for r in reversed(sim.steps) if r["index"] == st["index"]), None)
        return {"index": st["index"], "planned_end": st["end"], "duration": st["duration"], "ended_s": ended,
                "foothold": st["foothold"], "landing_side": OTHER[sim.stance_side(st["index"])],
                "discontinuity_m": disc, "torque_limit_fraction": st["limit"] / max(st["ticks"], 1),
                "support_error_p95_m": None, "support_error_at_solves_p95_m": None,
                "contact_time": st["contact_time"], "touch_time": st["touch_time"], "landing_error_m": None}

    def watch_landing(rec, s, side):
        """Record the foot's first contact of any kind and its first flat contact, once each."""
        if rec["touch_time"] is None and s.stands_on(side):
            rec["touch_time"] = s.time
        if s.landed(side):
            rec["contact_time"] = s.time

    def on_tick(s):
        nonlocal state, last_solve
        if s.tick < 0 or s.plan is None:
            return
        if s.step_index != state["index"]:  # the step just ended
            record = close_step(state)
            steps.append(record)
            state["pending"].append(record)
            state = step_state(s.step_index, state["pending"])
        state["ticks"] += 1
        force = s.data.actuator_force[leg_act]
        if np.any((force <= limits[:, 0] * 0.999) | (force >= limits[:, 1] * 0.999)):
            state["limit"] += 1
        swinging = s.lifted if s.contact_landing else s.phase > s.tracking.hold_fraction
        if s.tick % ik_ticks == 0 and swinging:  # the swing's own reference, from lift-off on
            state["refs"].append(swing_reference())
        state["end"] = s.step_end if s.clock.ticked else \
            s.gait_start + (s.step_index + 1) * s.gait.step_duration
        state["duration"] = s.clock.duration
        state["foothold"] = s.plan.footholds[0, :2].copy()
        stance = s.stance_side(s.step_index)
        # the swing foot's first flat contact while its step still runs (the simulation checks for
        # the touchdown once per IK period, after this tick: the tick that ends a step on its
        # landing is seen here, before the step index moves on, and the landed foot may roll off
        # flat at the next tick)
        if state["contact_time"] is None and s.swing_may_land():
            watch_landing(state, s, OTHER[stance])
        a = s.data.site_xpos[ix.ankle_site[stance]]
        sole = s.data.site_xpos[ix.sole_site[stance]]
        real = np.array([a[0], a[1], sole[2]])
        solved = s.plan.time != last_solve
        last_solve = s.plan.time
        if s.landed(stance):  # the stance sole lies flat: its pose is the support's truth
            err = float(np.linalg.norm(s.support - real))
            support_errors.setdefault(s.step_index, []).append(err)
            if solved:
                solve_errors.setdefault(s.step_index, []).append(err)
        elif s.in_contact(stance):
            rolled[s.step_index] = rolled.get(s.step_index, 0) + 1
        for rec in list(state["pending"]):  # steps ended, their landing foot not yet down and settled
            side = rec["landing_side"]
            if rec["contact_time"] is None:
                watch_landing(rec, s, side)
            elif s.time >= rec["contact_time"] + SETTLE - 1e-9:
                p = s.data.site_xpos[ix.ankle_site[side]]
                rec["landing_error_m"] = float(np.hypot(p[0] - rec["foothold"][0], p[1] - rec["foothold"][1]))
                state["pending"].remove(rec)

    sim.frame_callback = on_tick
    terminated = truncated = False
    action = np.zeros(env.action_space.shape, np.float32)
    while not (terminated or truncated) and sim.time < horizon:
        _, _, terminated, truncated, _ = env.step(action)
    sim.frame_callback = None
    env.close()
    for rec in steps:  # step n landed the foot that stands in step n + 1
        e = support_errors.get(rec["index"] + 1)
        rec["support_error_p95_m"] = None if not e else float(np.percentile(e, 95))
        e_solve = solve_errors.get(rec["index"] + 1)
        rec["support_error_at_solves_p95_m"] = None if not e_solve else float(np.percentile(e_solve, 95))
        flat, tilted = len(e or ()), rolled.get(rec["index"] + 1, 0)
        rec["stance_not_flat_fraction"] = tilted / max(flat + tilted, 1)
    out = []
    for rec in steps:
        rec = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in rec.items() if not k.startswith("_")}
        rec["lateness_s"] = None if rec["contact_time"] is None else rec["contact_time"] - rec["planned_end"]
        rec["touch_lateness_s"] = None if rec["touch_time"] is None else rec["touch_time"] - rec["planned_end"]
        rec["push"] = push
        out.append(rec)
    return out


def _trace(args) -> list[dict]:
    return trace_episode(*args)


def episodes(summary: dict, grid: dict | None = None) -> list[tuple]:
    """The sweep's pushed episodes up to each condition's largest recovered push (its env, kwargs,
    grid and seeds as ``tuning.evaluate`` wrote them). ``grid``: another sweep's summary whose
    conditions, seeds and largest recovered pushes are used instead, run with ``summary``'s env and
    kwargs (two configurations on the same episodes)."""
    import gymnasium as gym

    import ipf_env  # noqa: F401
    from tuning.controllers import load_controller
    from tuning.sweep import SweepSpec, onset_times

    env_id, env_kwargs = summary["env"], dict(summary["env_kwargs"])
    g = summary if grid is None else grid
    directions = g["directions_deg"]
    spec = SweepSpec(env_id, tuple(g["forces_N"]), len(directions), g["phases"], g["seeds"]["base"],
                     base_onset=g["base_onset_s"], duration=g["push_duration_s"],
                     env_kwargs=tuple(sorted(env_kwargs.items())), direction_offset_deg=g["direction_offset_deg"],
                     onset_by=g.get("onset_by", "clock"))
    env = gym.make(env_id, **env_kwargs)
    onsets = onset_times(env, load_controller("hand-tuned", env.action_space.shape[0], env_id), spec)
    env.close()
    best = list(g["max_recoverable_force_N"]["per_direction"].values())  # in the directions' order
    out = []
    for d in range(len(directions)):
        per_phase = best[d]["per_phase"]
        for p in range(spec.phases):
            angle = spec.direction(d)
            for F in spec.forces:
                if F <= 0.0 or F > per_phase[p] + 1e-9:
                    continue
                push = {"time": onsets[p], "duration": spec.duration,
                        "force": [F * math.cos(angle), F * math.sin(angle), 0.0]}
                horizon = push["time"] + 1.5  # the steps of the recovery
                out.append((env_id, env_kwargs, push, spec.seed + 1000 * d + p, horizon))
    return out


def aggregate(steps: list[dict], nominal: float, h: float) -> dict:
    landed = [s for s in steps if s["lateness_s"] is not None]
    retimed = [s for s in landed if abs(s["duration"] - nominal) > 1.5 * h]

    def q(values, p):
        values = [v for v in values if v is not None]
        return None if not values else float(np.percentile(values, p))

    late = [s["lateness_s"] for s in retimed]
    return {
        "steps": len(steps), "landed": len(landed), "retimed": len(retimed),
        "retimed_contact_within_20ms": None if not late else float(np.mean(np.array(late) <= 0.020 + 1e-9)),
        "retimed_touch_within_20ms": None if not retimed else float(np.mean(
            [t is not None and t <= 0.020 + 1e-9 for t in (s.get("touch_lateness_s") for s in retimed)])),
        "contact_within_20ms": float(np.mean(np.array([s["lateness_s"] for s in landed]) <= 0.020 + 1e-9))
        if landed else None,
        "lateness_s": {"median": q([s["lateness_s"] for s in landed], 50), "p95": q([s["lateness_s"] for s in landed], 95)},
        "landing_error_m": {"median": q([s["landing_error_m"] for s in landed], 50),
                            "p95": q([s["landing_error_m"] for s in landed], 95)},
        "support_error_p95_m": q([s["support_error_p95_m"] for s in steps], 95),
        "support_error_median_m": q([s["support_error_p95_m"] for s in steps], 50),
        "support_error_at_solves_p95_m": q([s.get("support_error_at_solves_p95_m") for s in steps], 95),
        "discontinuity_max_m": q([s["discontinuity_m"] for s in steps], 100),
        "discontinuity_p95_m": q([s["discontinuity_m"] for s in steps], 95),
        "torque_limit_fraction_mean": float(np.mean([s["torque_limit_fraction"] for s in steps])) if steps else None,
        "stance_not_flat_fraction_mean": float(np.mean([s["stance_not_flat_fraction"] for s in steps])) if steps else None,
    }


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
    keys = (("lateness_s", 1000, "lateness, ms"), ("landing_error_m", 1000, "landing error, mm"),
            ("support_error_p95_m", 1000, "support error p95, mm"), ("discontinuity_m", 1000, "reference discontinuity, mm"))
    for ax, (key, scale, label) in zip(axes, keys):
        data, names = [], []
        for mode, res in results.items():
            vals = [s[key] * scale for s in res["steps"] if s.get(key) is not None]
            data.append(vals or [np.nan])
            names.append(mode)
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(names) + 1), names)
        ax.set_title(label)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fixed", required=True, help="summary.json of the fixed-timing sweep (Table II)")
    parser.add_argument("--adaptive", help="summary.json of the adaptive-timing sweep (e.g. nmpc finite_feet_timing)")
    parser.add_argument("--episodes-of", metavar="SUMMARY",
                        help="run every mode on this sweep's pushed episodes (its conditions, seeds and largest "
                             "recovered pushes), each with its own env kwargs: like with like (default: each "
                             "mode on its own sweep's)")
    parser.add_argument("--out", required=True)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    grid = json.loads(Path(args.episodes_of).read_text()) if args.episodes_of else None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = {"fixed": args.fixed}
    if args.adaptive:
        runs["adaptive"] = args.adaptive
    import gymnasium as gym

    import ipf_env  # noqa: F401

    results = {}
    env_ids = set()
    for mode, path in runs.items():
        summary = json.loads(Path(path).read_text())
        eps = episodes(summary, grid)
        env_ids.add(summary["env"])
        kwargs = dict(summary["env_kwargs"])
        with ProcessPoolExecutor(args.workers) as pool:
            traces = list(pool.map(_trace, eps, chunksize=2))
        steps = [s for tr in traces for s in tr]
        env = gym.make(summary["env"], **kwargs)
        nominal, h = env.unwrapped.sim.gait.step_duration, env.unwrapped.sim.h
        env.close()
        results[mode] = {"episodes": len(eps), "aggregate": aggregate(steps, nominal, h), "steps": steps}
        print(mode, json.dumps(results[mode]["aggregate"]), flush=True)
    (out / "touchdown.json").write_text(json.dumps({"env": sorted(env_ids), "episodes_of": args.episodes_of,
                                                    **results}, indent=1))
    plot(results, out / "touchdown.png")
    print(f"wrote {out}/touchdown.json, touchdown.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
