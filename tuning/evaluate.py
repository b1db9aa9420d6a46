"""Push-recovery sweep of one controller.

    python -m tuning.evaluate --controller hand-tuned|best-constant|learned|RUN/policy.zip|C.json
        --env ipf_env/IPFPush-v0 --forces 0:300:20 --directions 8 --phases 4 --seed 0 --out DIR

A controller runs with the env kwargs it was trained with (the NMPC, ``adjust_timing``, ...:
``tuning.controllers.CONTROLLER_ENV_KWARGS``); ``NAME@KEY=VALUE,...`` adds some, e.g.
``hand-tuned@nmpc=finite_feet_timing`` (Table II with adaptive step timing).

Writes ``DIR/summary.json`` (max recoverable force per direction and overall with 95 %
CIs, success rate per cell, the seeds), ``DIR/results.csv`` (one row per episode) and the
plots ``success_vs_force.png`` and ``max_force_polar.png``.

``--episodes N`` evaluates the fall rate instead, over N episodes drawn from the env's own
distribution (``env.reset(seed=S + i)``, ``--seed S`` default 1000000, held out from training):
``fall_rate`` with its Wilson interval and breakdowns in ``DIR/summary.json``
(:mod:`tuning.episodes`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import gymnasium as gym

from nmpc.exceptions import ConfigError

from .cells import CellStore
from .controllers import load_controller, merge_controller_kwargs
from .episodes import HELD_OUT_SEED, evaluate_episodes
from .executor import add_executor_arguments, make_executor
from .report import plot_polar, plot_success_vs_force, save_summary, summarize, write_csv
from .sweep import ONSET_MODES, SweepSpec, onset_times, parse_forces, sweep_cells


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--env", default="ipf_env/IPFPush-v0", help="registered environment id")
    parser.add_argument("--env-kwargs", default="{}", help="JSON dict of environment kwargs")
    parser.add_argument("--forces", default="0:300:20", help="LO:HI:STEP in N")
    parser.add_argument("--directions", type=int, default=8)
    parser.add_argument("--phases", type=int, default=4, help="onsets spread over one gait cycle")
    parser.add_argument("--seed", type=int, default=None,
                        help="sweep: the base seed (default 0); --episodes: the first episode's (default 1000000)")
    parser.add_argument("--episodes", type=int, default=0,
                        help="episode mode: the fall rate over this many episodes of the env's distribution")
    parser.add_argument("--onset-base", type=float, default=2.0, help="first push onset on the gait clock (s after the gait starts), then spread over a gait cycle")
    parser.add_argument("--onset-by", choices=ONSET_MODES, default="clock",
                        help="clock: the onsets are times on the gait clock; step: the same fraction of the same "
                             "step as on the nominal clock, in the env's own unpushed schedule (envs whose steps "
                             "end at other times pushed at the same phase)")
    parser.add_argument("--direction-offset", type=float, default=0.0, help="rotate the directions by this, deg")
    parser.add_argument("--full-grid", action="store_true",
                        help="simulate every cell (for the success-vs-force curves); default: each (direction, onset) "
                             "column stops at its first fall, all the largest recovered push needs")
    parser.add_argument("--quiet", action="store_true")
    add_executor_arguments(parser)


def spec_from_args(args) -> SweepSpec:
    if args.directions < 1 or args.phases < 1:
        raise ConfigError(f"--directions {args.directions} and --phases {args.phases} must be >= 1")
    try:
        kwargs = json.loads(args.env_kwargs)
    except json.JSONDecodeError as e:
        raise ConfigError(f"--env-kwargs {args.env_kwargs!r} is not JSON: {e}") from e
    seed = 0 if args.seed is None else args.seed
    return SweepSpec(args.env, parse_forces(args.forces), args.directions, args.phases, seed,
                     base_onset=args.onset_base, env_kwargs=tuple(sorted(kwargs.items())),
                     direction_offset_deg=args.direction_offset, onset_by=args.onset_by)


def with_controller_kwargs(spec: SweepSpec, controller: str) -> SweepSpec:
    """The sweep with the env kwargs the controller needs added (:func:`merge_controller_kwargs`)."""
    kwargs = merge_controller_kwargs(dict(spec.env_kwargs), controller, spec.env_id)
    return dataclasses.replace(spec, env_kwargs=tuple(sorted(kwargs.items())))


def evaluate(controller: str, spec: SweepSpec, out: Path, workers: int = 2, progress: bool = True,
             executor=None, full_grid: bool = False) -> dict:
    """Run (or resume, from ``out/cells.jsonl``) the sweep and write its summary, CSV and plots."""
    start = time.perf_counter()
    spec = with_controller_kwargs(spec, controller)
    store = CellStore(out, spec, controller)
    if store.reused and progress:
        print(f"{out}: reusing {store.reused} finished episodes of this sweep", file=sys.stderr)
    outcome = sweep_cells(spec, controller, executor, full_grid, store, progress, workers)
    summary = summarize(spec, outcome.success, controller, time.perf_counter() - start, outcome.simulated, full_grid)
    summary["episodes_reused"] = outcome.reused
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make(spec.env_id, **dict(spec.env_kwargs))
    start_s = env.unwrapped.sim.gait_start
    onsets = [t - start_s for t in onset_times(env, load_controller(controller, env.action_space.shape[0], spec.env_id),
                                               spec)]
    summary["onsets_s"] = onsets  # on the gait clock, each phase's
    save_summary(summary, out / "summary.json")
    write_csv(spec, outcome.success, out / "results.csv", onsets, outcome.simulated)
    env.close()
    plot_success_vs_force([summary], out / "success_vs_force.png")
    plot_polar([summary], out / "max_force_polar.png")
    return summary


def episode_spec(args, controller: str) -> tuple[str, dict, int, int]:
    """Episode mode's (env id, env kwargs with the controller's, episodes, first seed)."""
    if args.episodes < 1:
        raise ConfigError(f"--episodes {args.episodes} must be >= 1")
    try:
        kwargs = json.loads(args.env_kwargs)
    except json.JSONDecodeError as e:
        raise ConfigError(f"--env-kwargs {args.env_kwargs!r} is not JSON: {e}") from e
    kwargs = merge_controller_kwargs(kwargs, controller, args.env)
    seed = HELD_OUT_SEED if args.seed is None else args.seed
    return args.env, kwargs, args.episodes, seed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tuning.evaluate", description=__doc__.splitlines()[0])
    parser.add_argument("--controller", required=True)
    parser.add_argument("--out", required=True)
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    if args.episodes:
        try:
            env_id, kwargs, n, seed = episode_spec(args, args.controller)
            executor = make_executor(args.executor, args.workers, args.address)
            try:
                summary, _ = evaluate_episodes(args.controller, env_id, kwargs, n, seed, Path(args.out), executor,
                                               not args.quiet)
            finally:
                executor.close()
        except (ConfigError, ValueError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        f = summary["fall_rate"]
        print(f"{args.controller}: fall rate {f['rate']:.3f} (95% CI {f['ci95'][0]:.3f}-{f['ci95'][1]:.3f}), "
              f"{f['falls']} of {summary['episodes']} episodes in {summary['wall_time_s']:.0f} s")
        return 0
    try:
        spec = spec_from_args(args)
        executor = make_executor(args.executor, args.workers, args.address)
        try:
            summary = evaluate(args.controller, spec, Path(args.out), args.workers, not args.quiet, executor, args.full_grid)
        finally:
            executor.close()
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    m = summary["max_recoverable_force_N"]["overall"]
    print(f"{args.controller}: max recoverable force {m['mean']:.1f} N (95% CI {m['ci95'][0]:.1f}-{m['ci95'][1]:.1f}), "
          f"success {summary['success_rate']['overall']:.3f}, {summary['episodes']} episodes ({summary['episodes_reused']} reused) "
          f"in {summary['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
