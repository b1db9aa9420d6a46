"""Where a scheduler could win within an episode: a recovery action timed by the pushes (an oracle).

    python -m tuning.push_headroom --env ipf_env/ComanVersatile-v0 --controller best-constant \\
        --window 1.0 --trials 24 --episodes 96 --eval-episodes 1000 --out DIR

:mod:`tuning.headroom` asks what a constant that knows its context (a bin of payload, friction)
reaches; this asks what a two-mode schedule reaches: ``--controller`` (the robust constant) except
for ``--window`` s after each push's onset, where a second action, the recovery one, acts. The
recovery action is tuned by CMA-ES from the robust constant (the training seeds 0..episodes-1,
as the robust constant was), then the schedule and the robust constant run the same held-out
episodes (:mod:`tuning.episodes`, seeds from 1000000), compared paired. The schedule reads the
onsets from the env's ``info`` (:class:`~tuning.controllers.PushWindowController`), which no
robot senses: it bounds a scheduler that detected each push at once. Writes
``DIR/push_window.json`` (the schedule, loadable with ``--controller``), ``DIR/push_headroom.json``
and ``.md``; every CMA-ES trial and episode is kept (a rerun resumes; with more ``--trials`` it
continues the search, and a new best action gets episodes of its own).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from nmpc.exceptions import ConfigError

from .best_constant import cma_search
from .cells import ResultStore
from .controllers import PushWindowController, merge_controller_kwargs
from .episodes import env_and_controller, episode_rows, evaluate_episodes, paired
from .executor import make_executor
from .headroom import add_headroom_arguments, robust_constant


def episode_score(row: dict, duration: float) -> float:
    """:mod:`tuning.best_constant`'s objective for one episode: 1 if it stood, else half the
    fraction of the episode it stood."""
    return 1.0 if not row["fell"] else 0.5 * row["time"] / duration


def _score_chunk(env_id: str, env_kwargs: dict, base, recovery, window: float, seeds) -> list[float]:
    env, _ = env_and_controller(env_id, env_kwargs, "hand-tuned")  # the worker's env, made once
    config = env.unwrapped.config
    oracle = PushWindowController(np.asarray(base, np.float32), np.asarray(recovery, np.float32), window,
                                  config.replan_period)
    return [episode_score(r, config.episode_duration) for r in episode_rows(env, oracle, seeds)]


def score(env_id: str, env_kwargs: dict, base, recovery, window: float, seeds, executor, chunks: int = 2) -> float:
    """Mean episode score of the schedule over ``seeds``, in ``chunks`` tasks of the executor."""
    parts = [(env_id, env_kwargs, base, recovery, window, c.tolist())
             for c in np.array_split(np.asarray(seeds), chunks) if len(c)]
    results = {a[5][0]: r for a, r in executor.run(_score_chunk, parts)}
    return float(np.mean([v for a in parts for v in results[a[5][0]]]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tuning.push_headroom", description=__doc__.splitlines()[0])
    add_headroom_arguments(parser, trials=24, episodes=96, eval_episodes=1000)
    parser.add_argument("--window", type=float, default=1.0, help="recovery time after each onset, s")
    parser.add_argument("--by-direction", action="store_true",
                        help="one recovery action for sagittal pushes, one for lateral ones")
    args = parser.parse_args(argv)
    out = Path(args.out)
    try:
        if not args.window > 0.0:
            raise ConfigError(f"--window {args.window}: must be > 0 s")
        kwargs = merge_controller_kwargs(json.loads(args.env_kwargs), args.controller, args.env)
        names, period, base = robust_constant(args.env, kwargs, args.controller)
        executor = make_executor(args.executor, args.workers, args.address)
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    identity = {"env": args.env, "env_kwargs": kwargs, "base": base.tolist(), "window": args.window,
                "episodes": args.episodes, "seed": 0}
    rows = 2 if args.by_direction else 1
    if args.by_direction:
        identity["by_direction"] = True
    store = ResultStore(out / "trials.jsonl", identity)
    seeds = np.arange(args.episodes)
    search_names = names if rows == 1 else [f"{n}_{k}" for k in ("sagittal", "lateral") for n in names]
    shape = (len(names),) if rows == 1 else (2, len(names))
    try:
        best, study, baseline = cma_search(
            search_names, np.tile(base, rows), args.sigma,
            lambda a: score(args.env, kwargs, base.tolist(), a.reshape(shape).tolist(), args.window, seeds,
                            executor),
            args.trials, 0, store)
        best = best.reshape(shape)
        oracle = PushWindowController(base, best, args.window, period, "push-window oracle")
        path = oracle.save(out / "push_window.json", env=args.env, env_kwargs=kwargs, groups=names,
                           score=study.best_value, base_score=baseline, trials=args.trials,
                           training_seeds=f"0..{args.episodes - 1}", tuning_time_s=time.perf_counter() - start)
        # the episodes of this recovery action (a rerun with more trials may find another)
        tag = hashlib.sha1(json.dumps(best.tolist()).encode()).hexdigest()[:8]
        s_or, r_or = evaluate_episodes(str(path), args.env, kwargs, args.eval_episodes, args.seed,
                                       out / f"push_window_{tag}", executor)
        s_rob, r_rob = evaluate_episodes(args.controller, args.env, kwargs, args.eval_episodes, args.seed,
                                         out / "robust", executor)
    finally:
        executor.close()
    diff = paired(r_or, r_rob)
    report = {"env": args.env, "controller": args.controller, "window_s": args.window, "names": names,
              "base": base.tolist(), "recovery": best.tolist(), "training_score": study.best_value,
              "base_training_score": baseline, "push_window": s_or["fall_rate"], "robust": s_rob["fall_rate"],
              "paired": diff, "eval_episodes": args.eval_episodes, "seed": args.seed}
    (out / "push_headroom.json").write_text(json.dumps(report, indent=2))
    ratio = s_or["fall_rate"]["rate"] / max(s_rob["fall_rate"]["rate"], 1e-12)
    lines = ["| action | " + " | ".join(names) + " |", "|---|" + "---|" * len(names),
             "| robust constant | " + " | ".join(f"{v:+.2f}" for v in base) + " |",
             *(f"| recovery{label} ({args.window:g} s after each onset) | " + " | ".join(f"{v:+.2f}" for v in r) + " |"
               for label, r in zip([""] if rows == 1 else [", sagittal", ", lateral"], best.reshape(rows, -1),
                                   strict=True)),
             "", "| schedule | fall rate (95% Wilson) |", "|---|---|"]
    for label, s in (("robust constant", s_rob), ("push-timed recovery (oracle)", s_or)):
        f = s["fall_rate"]
        lines.append(f"| {label} | {f['rate']:.3f} ({f['ci95'][0]:.3f}-{f['ci95'][1]:.3f}) |")
    lines += ["", f"oracle - robust: {diff['difference']:+.3f} ({diff['ci95'][0]:+.3f} to {diff['ci95'][1]:+.3f}), "
              f"{ratio:.2f}x, McNemar p = {diff['mcnemar_p']:.3g}"]
    (out / "push_headroom.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
