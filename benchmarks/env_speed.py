"""Environment throughput, single core: IPFPush-v0 and ComanPush-v0 next to Gymnasium's Humanoid-v5.

    python -m benchmarks.env_speed [--steps 3000]

Random actions (new cost weights every step, as a learned scheduler gives; ``ComanPush-v0`` also
with action 0, the configured NMPC), default settings, resets included, after ``--warmup`` untimed steps per env (the
first steps load the compiled kernels from Numba's cache, about 0.3 s once per process, reported
as ``warmup_s``). Reports env steps per second and
simulated seconds per wall second (``env.unwrapped.dt`` per step, plus the physics a reset
simulates: the servo tracker's 1.2 s weight shift), and each env's ratio to Humanoid-v5 measured in
the same run. ``ComanPush-v0`` runs twice: the default tracker (the whole-body QP) and the servos.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import ipf_env  # noqa: F401,E402


def measure(env_id: str, steps: int, seed: int = 0, warmup: int = 0, zero_action: bool = False, **kwargs) -> dict:
    """``zero_action``: every step action 0 (the configured NMPC, Table II: its QP builders are
    kept), instead of random actions (new weights every step, as a learned scheduler gives)."""
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    act = (lambda: zero) if zero_action else env.action_space.sample
    start = time.perf_counter()
    for _ in range(warmup):
        _, _, term, trunc, _ = env.step(act())
        if term or trunc:
            env.reset()
    warm = time.perf_counter() - start
    start = time.perf_counter()
    # simulated time on the env's own clock: the COMAN reset simulates a 1.2 s weight shift
    clock = getattr(getattr(env.unwrapped, "sim", None), "time", None)
    simulated = 0.0
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(act())
        simulated += env.unwrapped.dt
        if term or trunc:
            env.reset()
            if clock is not None:
                simulated += env.unwrapped.sim.time  # the reset's simulated seconds
    wall = time.perf_counter() - start
    env.close()
    return {"env": env_id, **({"kwargs": kwargs} if kwargs else {}), "actions": "zero" if zero_action else "random",
            "steps_per_s": steps / wall,
            "realtime_factor": simulated / wall, "dt": env.unwrapped.dt, "warmup_steps": warmup, "warmup_s": warm}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--warmup", type=int, default=100, help="untimed steps per env first")
    args = parser.parse_args(argv)
    n, w = args.steps, args.warmup
    rows = [measure("ipf_env/IPFPush-v0", n, warmup=w), measure("ipf_env/ComanPush-v0", n, warmup=w),
            measure("ipf_env/ComanPush-v0", n, warmup=w, zero_action=True),
            measure("ipf_env/ComanPush-v0", n, warmup=w, tracking={"controller": "servo"})]
    try:
        human = measure("Humanoid-v5", n, warmup=w)
        for r in rows:
            r["ratio_to_humanoid_v5"] = r["realtime_factor"] / human["realtime_factor"]
        rows.append(human)
    except Exception as e:  # noqa: BLE001 - report, do not hide
        rows.append({"env": "Humanoid-v5", "error": f"{type(e).__name__}: {e}"})
    print(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
