"""Environment throughput, single core: IPFPush-v0 and ComanPush-v0 next to Gymnasium's Humanoid-v5.

    python -m benchmarks.env_speed [--steps 3000] [--rounds 5]

Random actions (new cost weights every step, as a learned scheduler gives; ``ComanPush-v0`` also
with action 0, the configured NMPC), default settings, resets included, after ``--warmup`` untimed
steps per env (the first steps load the compiled kernels from Numba's cache, once per process;
their time is reported as ``warmup_s``). ``ComanPush-v0`` runs twice more: the default tracker (the
whole-body QP) with action 0, and the servos.

This machine is shared and its speed drifts from one second to the next, so the reference is
measured *interleaved*: the steps of each env are split into ``--rounds`` rounds, and each round
of an env is followed at once by a round of Humanoid-v5 of about the same wall time; the ratio of
that round is the env's real-time factor over Humanoid-v5's in it. Reported per env: steps per
second and simulated seconds per wall second over all its rounds, and ``ratio_to_humanoid_v5``,
the median of its rounds' ratios, with their range (``ratio_range``). Simulated time is
``env.unwrapped.dt`` per step plus the physics a reset simulates (the servo tracker's 1.2 s
weight shift).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import ipf_env  # noqa: F401,E402


class Runner:
    """One env, seeded, stepped in chunks; ``zero_action``: every step action 0 (the configured
    NMPC, Table II: its QP builders are kept) instead of random actions (new weights every step)."""

    def __init__(self, env_id: str, seed: int = 0, zero_action: bool = False, **kwargs) -> None:
        self.env_id, self.kwargs, self.zero_action = env_id, kwargs, zero_action
        self.env = env = gym.make(env_id, **kwargs)
        env.action_space.seed(seed)
        env.reset(seed=seed)
        zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
        self._act = (lambda: zero) if zero_action else env.action_space.sample
        # simulated time on the env's own clock: the COMAN reset simulates a 1.2 s weight shift
        self._clock = getattr(env.unwrapped, "sim", None) is not None and hasattr(env.unwrapped.sim, "time")

    def run(self, steps: int | None = None, seconds: float | None = None) -> tuple[float, float, int]:
        """``steps`` steps, or as many as fit in ``seconds`` of wall time (resets included):
        (wall seconds, simulated seconds, steps)."""
        if (steps is None) == (seconds is None):
            raise ValueError(f"give steps or seconds, not both or neither (steps={steps}, seconds={seconds})")
        env, act = self.env, self._act
        dt = env.unwrapped.dt
        simulated, n = 0.0, 0
        clock = time.perf_counter
        start = clock()
        end = start + seconds if seconds is not None else None
        while (n < steps) if end is None else (clock() < end):
            _, _, term, trunc, _ = env.step(act())
            simulated += dt
            n += 1
            if term or trunc:
                env.reset()
                if self._clock:
                    simulated += env.unwrapped.sim.time  # the reset's simulated seconds
        return clock() - start, simulated, n

    def close(self) -> None:
        self.env.close()


def humanoid_v5(warmup: int = 100) -> Runner:
    """Gymnasium's Humanoid-v5 with random actions, the reference (same process, same core), warmed up."""
    reference = Runner("Humanoid-v5")
    reference.run(warmup)
    return reference


def measure(runner: Runner, reference: Runner | None, steps: int, rounds: int, warmup: int) -> dict:
    """``steps`` timed steps of ``runner`` in ``rounds`` rounds, each followed by a round of
    ``reference`` of the same wall time."""
    warm, _, _ = runner.run(warmup)
    walls, sims, ratios = [], [], []
    per_round = max(steps // rounds, 1)
    for _ in range(rounds):
        wall, sim, _ = runner.run(per_round)
        walls.append(wall)
        sims.append(sim)
        if reference is not None:
            ref_wall, ref_sim, _ = reference.run(seconds=wall)
            ratios.append((sim / wall) / (ref_sim / ref_wall))
    out = {"env": runner.env_id, **({"kwargs": runner.kwargs} if runner.kwargs else {}),
           "actions": "zero" if runner.zero_action else "random",
           "steps_per_s": per_round * rounds / sum(walls), "realtime_factor": sum(sims) / sum(walls),
           "dt": runner.env.unwrapped.dt, "rounds": rounds, "warmup_steps": warmup, "warmup_s": warm}
    if ratios:
        out["ratio_to_humanoid_v5"] = statistics.median(ratios)
        out["ratio_range"] = [min(ratios), max(ratios)]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="timed steps per env")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds per env")
    parser.add_argument("--warmup", type=int, default=100, help="untimed steps per env first")
    parser.add_argument("--coman", nargs="+", default=["ipf_env/ComanPush-v0"],
                        help="robot env ids measured with random and zero actions (e.g. ipf_env/ComanPush-v1)")
    parser.add_argument("--no-servo", action="store_true", help="skip the servo-tracker ComanPush-v0 row")
    parser.add_argument("--no-ipf", action="store_true", help="skip the IPFPush-v0 row")
    args = parser.parse_args(argv)
    if args.steps < 1 or args.rounds < 1 or args.warmup < 0:
        parser.error(f"--steps {args.steps} and --rounds {args.rounds} must be >= 1, --warmup {args.warmup} >= 0")
    try:
        reference = humanoid_v5(args.warmup)
    except Exception as e:  # noqa: BLE001 - report, do not hide
        reference, error = None, {"env": "Humanoid-v5", "error": f"{type(e).__name__}: {e}"}
    subjects = [] if args.no_ipf else [("ipf_env/IPFPush-v0", {})]
    for env_id in args.coman:
        subjects += [(env_id, {}), (env_id, {"zero_action": True})]
    if not args.no_servo:
        subjects.append(("ipf_env/ComanPush-v0", {"tracking": {"controller": "servo"}}))
    rows = []
    for env_id, kw in subjects:
        runner = Runner(env_id, **kw)
        rows.append(measure(runner, reference, args.steps, args.rounds, args.warmup))
        runner.close()
    if reference is None:
        rows.append(error)
    else:
        # Humanoid-v5 alone, for its own numbers (its rounds above are spread over the other envs)
        rows.append(measure(reference, None, args.steps, args.rounds, 0))
        reference.close()
    print(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
