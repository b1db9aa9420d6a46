"""Push-recovery sweeps: force x direction x onset phase, one episode per cell.

Each episode runs the environment with a single fixed push (duration 0.1 s) and the
controller choosing the action at every step; success = no fall until the episode ends.
Per (direction, phase) the *max recoverable force* is the largest force of the grid such
that every force up to it was recovered; per direction it is averaged over the phases,
with a 95 % bootstrap confidence interval over phases.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

import ipf_env  # noqa: F401  (registers the environments)
from nmpc.exceptions import ConfigError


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
    #: clock: the onsets are times on the gait clock; step: the same step and fraction of it as on
    #: the nominal clock, in the env's own unpushed schedule (:func:`onset_times`)
    onset_by: str = "clock"

    def cells(self) -> list[tuple[int, int, int]]:
        return [(f, d, p) for d in range(self.directions) for p in range(self.phases) for f in range(len(self.forces))]

    def direction(self, d: int) -> float:
        return 2.0 * math.pi * d / self.directions + math.radians(self.direction_offset_deg)

    def onset(self, p: int, step_duration: float) -> float:
        """Onsets on the gait clock (s after the gait starts), spread over one gait cycle (two steps)."""
        return self.base_onset + 2.0 * step_duration * p / self.phases


#: The onset modes (``--onset-by``).
ONSET_MODES = ("clock", "step")


def onset_times(env, controller, spec: SweepSpec) -> list[float]:
    """Each phase's push onset, s of simulation time.

    ``onset_by = "clock"``: the gait start plus :meth:`SweepSpec.onset`. ``"step"``: the nominal
    onset ``t`` on the gait clock is step ``k = floor(t / T)`` at fraction ``(t - k T) / T``; the push
    comes at that fraction of step ``k`` as the env steps unpushed (the controller acting), from the
    step's start (the previous step's end, or the gait start) to its end. Two envs whose steps end
    at different times (a swing that lands earlier, a gait that runs faster) are then pushed at the
    same phase of the same step, not at the same time."""
    sim = env.unwrapped.sim
    T = sim.gait.step_duration
    nominal = [spec.onset(p, T) for p in range(spec.phases)]
    if spec.onset_by == "clock":
        return [sim.gait_start + t for t in nominal]
    if spec.onset_by != "step":
        raise ConfigError(f"onset_by {spec.onset_by!r}: expected one of {ONSET_MODES}")
    steps = [int(math.floor(t / T + 1e-9)) for t in nominal]
    obs, _ = env.reset(seed=spec.seed, options={"pushes": []})
    while len(sim.steps) <= max(steps):
        obs, _, term, trunc, info = env.step(controller.act(obs))
        if term or trunc:
            raise ConfigError(f"onset_by step: the unpushed episode ended at {info['time']:.2f} s after "
                              f"{len(sim.steps)} steps, before step {max(steps)} that the onsets need")
    ends = [float(st["t_end"]) for st in sim.steps]
    starts = [sim.gait_start] + ends[:-1]
    return [starts[k] + (t / T - k) * (ends[k] - starts[k]) for t, k in zip(nominal, steps)]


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


#: Per worker process: (env, controller) per (env id, kwargs, controller), built once.
_EPISODE_CACHE: dict = {}
#: Per worker process: the onsets of each (env, kwargs, controller, onset mode, base, phases, seed).
_ONSET_CACHE: dict = {}


def run_cell(spec: SweepSpec, controller_spec: str, f: int, d: int, p: int) -> tuple[bool, float]:
    """One episode of the sweep: force ``f``, direction ``d``, onset phase ``p`` (its own seed)."""
    from .controllers import load_controller

    # nested kwargs (e.g. tracking={...}) are dicts: the key is their canonical JSON
    key = (spec.env_id, json.dumps(dict(spec.env_kwargs), sort_keys=True, default=str), controller_spec)
    if key not in _EPISODE_CACHE:
        env = gym.make(spec.env_id, **dict(spec.env_kwargs))
        _EPISODE_CACHE[key] = (env, load_controller(controller_spec, env.action_space.shape[0], spec.env_id))
    env, controller = _EPISODE_CACHE[key]
    onset_key = (key, spec.onset_by, spec.base_onset, spec.phases, spec.seed)
    if onset_key not in _ONSET_CACHE:  # on the gait clock (COMAN's servos start with a weight shift, the QP
        # and the IPF plants at once), or at the same phase of the same step (onset_by step)
        _ONSET_CACHE[onset_key] = onset_times(env, controller, spec)
    onsets = _ONSET_CACHE[onset_key]
    angle = spec.direction(d)
    F = spec.forces[f]
    push = {"time": onsets[p], "duration": spec.duration, "force": [F * math.cos(angle), F * math.sin(angle), 0.0]}
    return run_episode(env, controller, push, spec.seed + 1000 * d + p)


@dataclass
class SweepOutcome:
    """Success per cell (forces, directions, phases); ``simulated`` marks the cells run (the
    search mode skips the forces above a column's first fall: they count as failures)."""

    success: np.ndarray
    simulated: np.ndarray
    reused: int = 0
    ran: int = 0


def sweep_cells(spec: SweepSpec, controller_spec: str, executor=None, full_grid: bool = False, store=None,
                progress: bool = True, workers: int = 2) -> SweepOutcome:
    """Run the sweep's cells on ``executor`` (default: a local pool of ``workers``).

    ``full_grid``: every cell; otherwise each (direction, phase) column runs its forces upwards
    and stops at its first fall, which is all the largest recovered push needs. ``store``
    (a :class:`~tuning.cells.CellStore`) provides the cells already done and receives each new
    one as it finishes.
    """
    from .executor import LocalExecutor

    shape = (len(spec.forces), spec.directions, spec.phases)
    success = np.zeros(shape, bool)
    simulated = np.zeros(shape, bool)
    known = dict(store.cells) if store is not None else {}
    for (f, d, p), (ok, _) in known.items():
        success[f, d, p], simulated[f, d, p] = ok, True
    n_forces = len(spec.forces)

    def next_in_column(f: int, d: int, p: int) -> list[tuple]:
        """The first force of a column from ``f`` up that is not known yet (none after a fall)."""
        while f < n_forces:
            if (f, d, p) not in known:
                return [(spec, controller_spec, f, d, p)]
            if not known[(f, d, p)][0]:
                return []
            f += 1
        return []

    if full_grid:
        todo = [(spec, controller_spec, f, d, p) for f, d, p in spec.cells() if (f, d, p) not in known]
        more = None
    else:
        todo = [a for d in range(spec.directions) for p in range(spec.phases) for a in next_in_column(0, d, p)]

        def more(args, result):
            _, _, f, d, p = args
            return next_in_column(f + 1, d, p) if result[0] else []

    own = executor is None
    executor = executor or LocalExecutor(workers)
    ran = 0
    try:
        with tqdm(total=len(todo) if full_grid else None, desc=f"sweep {controller_spec}", unit="episode",
                  disable=not progress) as bar:
            for (_, _, f, d, p), (ok, t_end) in executor.run(run_cell, todo, more=more):
                success[f, d, p], simulated[f, d, p] = ok, True
                known[(f, d, p)] = (ok, t_end)
                if store is not None:
                    store.add((f, d, p), ok, t_end)
                ran += 1
                bar.update(1)
    finally:
        if own:
            executor.close()
    return SweepOutcome(success, simulated, reused=len(known) - ran, ran=ran)


def run_sweep(spec: SweepSpec, controller_spec: str, workers: int = 2, progress: bool = True,
              full_grid: bool = True, executor=None) -> np.ndarray:
    """Success array of shape (forces, directions, phases) (every cell by default)."""
    return sweep_cells(spec, controller_spec, executor, full_grid, None, progress, workers).success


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
