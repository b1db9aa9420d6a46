"""Digest of every shipped scenario's result, to show that a refactor changed no number.

    python -m benchmarks.scenario_digest --out runs/digest_before.json
    ... refactor ...
    python -m benchmarks.scenario_digest --out runs/digest_after.json --compare runs/digest_before.json

Each shipped scenario runs on its own plant (the IPF ones on ``ipf`` and ``ipf_ideal``); the
digest keeps its summary without the wall-clock fields (solve times) and a SHA-256 of every
trajectory array, so "identical" means bit for bit. ``--envs`` adds seeded rollouts of the
registered environments (random actions from a seeded generator; a SHA-256 of the observations,
rewards and numeric info of every step). ``--compare`` lists what differs and exits 1.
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
    from ipf_env.core.scenario import load_scenario
    from ipf_env.scenarios.runner import run_scenario

    result = run_scenario(load_scenario(name), plant)
    summary = {k: v for k, v in result.summary.items() if k not in WALL_CLOCK}
    arrays = {k: hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()[:16]
              for k, v in sorted(result.trajectory.items())}
    return {"summary": summary, "trajectory_sha256": arrays}


def shipped() -> list[tuple[str, str]]:
    from ipf_env.core.scenario import SCENARIO_DIR, load_scenario

    runs = []
    for path in sorted(SCENARIO_DIR.glob("*.yaml")):
        plant = load_scenario(path.stem).plant
        runs += [(path.stem, p) for p in (("ipf", "ipf_ideal") if plant != "coman" else ("coman",))]
    return runs


#: Seeded env rollouts: (name, env id, kwargs, steps). ``feet="point"`` and the servos cover the
#: robot's other settings; ``adjust_timing`` the timing action.
ROLLOUTS = (
    ("IPFPush-v0", "ipf_env/IPFPush-v0", {}, 120),
    ("IPFPushPointFeet-v0", "ipf_env/IPFPushPointFeet-v0", {}, 120),
    ("IPFPush-v0+timing", "ipf_env/IPFPush-v0", {"nmpc": "finite_feet_timing", "adjust_timing": True}, 120),
    ("ComanPush-v0", "ipf_env/ComanPush-v0", {}, 120),
    ("ComanPush-v0+timing", "ipf_env/ComanPush-v0", {"nmpc": "finite_feet_timing", "adjust_timing": True}, 120),
    ("ComanPush-v0+point", "ipf_env/ComanPush-v0", {"feet": "point"}, 60),
    ("ComanPush-v0+servo", "ipf_env/ComanPush-v0", {"tracking": {"controller": "servo"}}, 60),
    ("ComanPush-v1", "ipf_env/ComanPush-v1", {}, 120),
    ("ComanPush-v1+timing", "ipf_env/ComanPush-v1", {"nmpc": "finite_feet_timing", "adjust_timing": True}, 120),
    ("ComanVersatile-v0", "ipf_env/ComanVersatile-v0", {}, 120),
)


def rollout(env_id: str, kwargs: dict, steps: int, seed: int = 3) -> dict:
    """Hashes of one seeded random-action episode (reset again after a fall)."""
    import gymnasium as gym

    import ipf_env  # noqa: F401 (registers the ids)

    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    h_obs, h_rew, h_info = hashlib.sha256(obs.tobytes()), hashlib.sha256(), hashlib.sha256()
    falls = 0
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        h_obs.update(obs.tobytes())
        h_rew.update(np.float64(reward).tobytes())
        numbers = [float(v) for k, v in sorted(info.items()) if isinstance(v, (int, float, bool, np.number))]
        h_info.update(np.asarray(numbers, np.float64).tobytes())
        if terminated or truncated:
            falls += int(terminated)
            obs, info = env.reset(seed=seed + 1000 + falls)
    env.close()
    return {"obs": h_obs.hexdigest()[:16], "reward": h_rew.hexdigest()[:16], "info": h_info.hexdigest()[:16],
            "falls": falls}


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
    parser.add_argument("--envs", action="store_true", help="also seeded rollouts of the registered environments")
    parser.add_argument("--only-envs", action="store_true", help="only the env rollouts")
    args = parser.parse_args(argv)
    out = {}
    for name, env_id, kwargs, steps in ROLLOUTS if (args.envs or args.only_envs) else ():
        start = time.perf_counter()
        out[f"env:{name}"] = rollout(env_id, kwargs, steps)
        print(f"{name}: {time.perf_counter() - start:.1f} s", flush=True)
    for name, plant in () if args.only_envs else shipped():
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
