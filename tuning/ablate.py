"""Which drawn condition makes a fall: the same episodes again with one condition nominal.

    python -m tuning.ablate --episodes-from runs/versatile/heldout/best-constant --falls-only \\
        --max-impulse 8 --out DIR [--env-kwargs '{...}']

For each episode of an episode-mode run (``tuning.evaluate --episodes``: its controller, env
and kwargs are read from ``episodes.jsonl``), the episode is run again with its drawn
:class:`~ipf_env.core.randomization.Conditions` (``options["conditions"]``) as drawn (``full``)
and with one group of them set to the nominal robot's (:data:`VARIANTS`); the pushes are the
seed's, unchanged. A fall that a nominal group removes is that group's. Writes
``DIR/ablation.json`` (one row per episode and variant) and ``DIR/ablation.md`` (the fall rate
per variant); rows are kept as they finish (a rerun resumes).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from nmpc.exceptions import ConfigError

from .cells import ResultStore
from .episodes import env_and_controller, wilson
from .executor import add_executor_arguments, make_executor

#: each variant's nominal values, over the drawn conditions
VARIANTS: dict[str, dict] = {
    "full": {},
    "payload": {"payload": 0.0, "payload_offset": (0.0, 0.0)},
    "link_mass": {"link_mass": ()},
    "friction": {"friction": None},
    "torque_limit": {"torque_limit": 1.0},
    "damping": {"damping": 1.0},
    "floor_tilt": {"floor_tilt": (0.0, 0.0)},
    "noise": {"imu_angle_noise": 0.0, "imu_rate_noise": 0.0, "encoder_noise": 0.0, "joint_velocity_noise": 0.0},
    "latency": {"latency": 0.0},
}

def run_chunk(env_id: str, env_kwargs: dict, controller_spec: str, seeds: list[int]) -> list[dict]:
    """Every variant of each seed's episode: ``{seed, variant, fell, time}``."""
    env, controller = env_and_controller(env_id, env_kwargs, controller_spec)
    rows = []
    for seed in seeds:
        _, info = env.reset(seed=int(seed))
        drawn = info["conditions"]
        for name, nominal in VARIANTS.items():
            obs, info = env.reset(seed=int(seed), options={"conditions": {**drawn, **nominal}})
            while True:
                obs, _, term, trunc, info = env.step(controller.act(obs))
                if term or trunc:
                    break
            rows.append({"seed": int(seed), "variant": name, "fell": bool(info["fallen"]),
                         "time": float(info["time"])})
    return rows


def select(rows: list[dict], falls_only: bool, max_impulse: float | None) -> list[int]:
    """The seeds of an episode run's rows to ablate."""
    return [r["seed"] for r in rows if (r["fell"] or not falls_only)
            and (max_impulse is None or r["push_impulse_Ns"] < max_impulse)]


def table(rows: list[dict]) -> list[dict]:
    """The fall rate per variant (Wilson interval) and the falls it removes from ``full``."""
    full = {r["seed"]: r["fell"] for r in rows if r["variant"] == "full"}
    out = []
    for name in VARIANTS:
        sel = [r for r in rows if r["variant"] == name]
        k = sum(r["fell"] for r in sel)
        removed = sum(full[r["seed"]] and not r["fell"] for r in sel)
        out.append({"variant": name, "episodes": len(sel), "falls": k, "fall_rate": k / len(sel) if sel else None,
                    "ci95": list(wilson(k, len(sel))) if sel else None, "falls_removed": removed})
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tuning.ablate", description=__doc__.splitlines()[0])
    parser.add_argument("--episodes-from", required=True, help="a controller's folder of an episode-mode run")
    parser.add_argument("--falls-only", action="store_true", help="only the episodes that fell")
    parser.add_argument("--max-impulse", type=float, default=None, help="only episodes whose largest push is under this, N s")
    parser.add_argument("--env-kwargs", default=None, help="JSON dict over the run's env kwargs")
    parser.add_argument("--controller", default=None,
                        help="the controller to rerun (default the run's; a shipped name reads today's file)")
    parser.add_argument("--out", required=True)
    add_executor_arguments(parser)
    args = parser.parse_args(argv)
    src = Path(args.episodes_from) / "episodes.jsonl"
    try:
        if not src.exists():
            raise ConfigError(f"--episodes-from {args.episodes_from!r}: no episodes.jsonl there "
                              "(a folder of tuning.evaluate --episodes)")
        lines = [json.loads(s) for s in src.read_text().splitlines() if s.strip()]
        job = lines[0]["job"]
        env_kwargs = {**job["env_kwargs"], **(json.loads(args.env_kwargs) if args.env_kwargs else {})}
        seeds = select([entry["value"] for entry in lines[1:]], args.falls_only, args.max_impulse)
        if not seeds:
            raise ConfigError(f"--episodes-from {args.episodes_from!r}: no episode matches the selection")
        controller = args.controller or job["controller"]
        executor = make_executor(args.executor, args.workers, args.address)
    except (ConfigError, ValueError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    store = ResultStore(out / "rows.jsonl", {"kind": "ablation", "source": str(src), "env": job["env"],
                                             "env_kwargs": env_kwargs, "controller": controller})
    todo = [s for s in seeds if str(s) not in store.results]
    chunks = [(job["env"], env_kwargs, controller, todo[i:i + 4]) for i in range(0, len(todo), 4)]
    from tqdm.auto import tqdm

    try:
        with tqdm(total=len(seeds), initial=len(seeds) - len(todo), desc="ablation", unit="ep") as bar:
            for _, rows in executor.run(run_chunk, chunks):
                for s in sorted({r["seed"] for r in rows}):
                    store.add(str(s), [r for r in rows if r["seed"] == s])
                    bar.update(1)
    finally:
        executor.close()
    rows = [r for s in seeds for r in store.results[str(s)]]
    result = {"source": str(src), "controller": controller, "env": job["env"], "env_kwargs": env_kwargs,
              "episodes": len(seeds), "falls_only": args.falls_only, "max_impulse": args.max_impulse,
              "variants": table(rows), "rows": rows}
    (out / "ablation.json").write_text(json.dumps(result, indent=1))
    lines_md = [f"{controller} on {job['env']}: {len(seeds)} episodes of {src}"
                f"{' (falls only)' if args.falls_only else ''}"
                f"{f', largest push under {args.max_impulse:g} N s' if args.max_impulse is not None else ''}.", "",
                "| nominal | fall rate (95 % Wilson) | falls removed |", "|---|---|---|"]
    for v in result["variants"]:
        lo, hi = v["ci95"]
        lines_md.append(f"| {v['variant'] if v['variant'] != 'full' else '(none: as drawn)'} | "
                        f"{v['fall_rate']:.3f} ({lo:.3f}-{hi:.3f}), {v['falls']}/{v['episodes']} | {v['falls_removed']} |")
    (out / "ablation.md").write_text("\n".join(lines_md) + "\n")
    print("\n".join(lines_md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
