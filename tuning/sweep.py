"""Push-recovery sweeps: force x direction x onset phase, one episode per cell.

Each episode runs the environment with a single fixed push (duration 0.1 s) and the
controller choosing the action at every step; success = no fall until the episode ends.
Per (direction, phase) the *max recoverable force* is the largest force of the grid such
that every force up to it was recovered; per direction it is averaged over the phases,
with a 95 % bootstrap confidence interval over phases.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

import ipf_env  # noqa: F401  (registers the environments)


@dataclass(frozen=True)
class SweepSpec:
    env_id: str
    forces: tuple[float, ...]
    directions: int
    phases: int
    seed: int
    base_onset: float = 2.0
    duration: float = 0.1
    env_kwargs: tuple = ()
    direction_offset_deg: float = 0.0

    def cells(self) -> list[tuple[int, int, int]]:
        return [(f, d, p) for d in range(self.directions) for p in range(self.phases) for f in range(len(self.forces))]

    def direction(self, d: int) -> float:
        return 2.0 * math.pi * d / self.directions + math.radians(self.direction_offset_deg)

    def onset(self, p: int, step_duration: float) -> float:
        """Onsets spread over one gait cycle (two steps)."""
        return self.base_onset + 2.0 * step_duration * p / self.phases


def parse_forces(text: str) -> tuple[float, ...]:
    """``LO:HI:STEP`` (inclusive) -> the force grid."""
    try:
        lo, hi, step = (float(x) for x in text.split(":"))
    except ValueError as e:
        raise ValueError(f"--forces {text!r}: expected LO:HI:STEP, e.g. 0:300:20") from e
    if step <= 0 or hi < lo or lo < 0:
        raise ValueError(f"--forces {text!r}: need 0 <= LO <= HI and STEP > 0")
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    return tuple(lo + k * step for k in range(n))


def run_episode(env, controller, push: dict, seed: int) -> tuple[bool, float]:
    obs, _ = env.reset(seed=seed, options={"pushes": [push]})
    while True:
        obs, _, term, trunc, info = env.step(controller.act(obs))
        if term or trunc:
            return not info["fallen"], float(info["time"])


def _worker(args) -> list[tuple[int, int, int, bool, float]]:
    spec, controller_spec, cells = args
    from .controllers import load_controller

    env = gym.make(spec.env_id, **dict(spec.env_kwargs))
    controller = load_controller(controller_spec, env.action_space.shape[0], spec.env_id)
    T = env.unwrapped.sim.gait.step_duration
    out = []
    for f, d, p in cells:
        angle = spec.direction(d)
        F = spec.forces[f]
        push = {"time": spec.onset(p, T), "duration": spec.duration,
                "force": [F * math.cos(angle), F * math.sin(angle), 0.0]}
        ok, t_end = run_episode(env, controller, push, spec.seed + 1000 * d + p)
        out.append((f, d, p, ok, t_end))
    env.close()
    return out


def run_sweep(spec: SweepSpec, controller_spec: str, workers: int = 2, progress: bool = True) -> np.ndarray:
    """Success array of shape (forces, directions, phases)."""
    cells = spec.cells()
    chunks = [cells[i::max(workers * 8, 1)] for i in range(max(workers * 8, 1))]
    chunks = [c for c in chunks if c]
    success = np.zeros((len(spec.forces), spec.directions, spec.phases), bool)
    with tqdm(total=len(cells), desc=f"sweep {controller_spec}", unit="episode", disable=not progress) as bar:
        if workers <= 1:
            results = (_worker((spec, controller_spec, c)) for c in chunks)
            for res in results:
                for f, d, p, ok, _ in res:
                    success[f, d, p] = ok
                bar.update(len(res))
        else:
            with ProcessPoolExecutor(workers) as pool:
                for res in pool.map(_worker, [(spec, controller_spec, c) for c in chunks]):
                    for f, d, p, ok, _ in res:
                        success[f, d, p] = ok
                    bar.update(len(res))
    return success


def max_recoverable(success: np.ndarray, forces: tuple[float, ...]) -> np.ndarray:
    """(directions, phases): largest force with every smaller grid force recovered (0 if none)."""
    F = np.asarray(forces)
    ok_prefix = np.cumprod(success, axis=0).astype(bool)  # recovered all forces up to index
    out = np.zeros(success.shape[1:])
    for d in range(success.shape[1]):
        for p in range(success.shape[2]):
            idx = np.nonzero(ok_prefix[:, d, p])[0]
            out[d, p] = F[idx[-1]] if len(idx) else 0.0
    return out


def bootstrap_ci(values: np.ndarray, rng: np.random.Generator, n: int = 2000) -> tuple[float, float]:
    values = np.asarray(values, float)
    if values.size <= 1:
        v = float(values.mean()) if values.size else float("nan")
        return v, v
    means = rng.choice(values, size=(n, values.size), replace=True).mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a success rate."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)
