"""Where a scheduler can win: a constant tuned per context against the robust constant.

    python -m tuning.headroom --env ipf_env/ComanVersatile-v0 --env-kwargs '{...}' \\
        --context payload --bins=-0.1:0.05,0.05:0.2 --controller best-constant \\
        --trials 16 --episodes 48 --eval-episodes 300 --out DIR

For each bin of one randomised quantity (``--context``, a field of
:class:`~ipf_env.core.randomization.RandomizeConfig` with a range), the CMA-ES of
:mod:`tuning.best_constant` tunes a constant on the env restricted to that bin (seeds
0..episodes-1; from Table II, or with ``--start robust`` from the robust constant), then the
bin's constant and ``--controller`` (the robust constant, tuned over the whole distribution)
run the same held-out episodes of the bin (:mod:`tuning.episodes`, seeds from 1000000). A
constant that knows its context is what a scheduler that infers the context could reach at most
among constants; the bins' fall rates, weighted by the bins' widths, give
the per-context constant's fall rate over the whole distribution. Writes ``DIR/headroom.json``
and ``DIR/headroom.md``; every CMA-ES trial and episode is kept (a rerun resumes).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from nmpc.exceptions import ConfigError

from .best_constant import SIGMA0, cma_search, score
from .cells import ResultStore
from .controllers import ConstantController, load_controller, merge_controller_kwargs
from .episodes import HELD_OUT_SEED, evaluate_episodes, paired
from .executor import add_executor_arguments, make_executor


def parse_bins(text: str) -> list[tuple[float, float]]:
    try:
        bins = [tuple(float(v) for v in b.split(":")) for b in text.split(",")]
    except ValueError as e:
        raise ConfigError(f"--bins {text!r}: expected LO:HI,LO:HI,...") from e
    if any(len(b) != 2 or b[0] >= b[1] for b in bins):
        raise ConfigError(f"--bins {text!r}: each bin LO:HI with LO < HI")
    return bins


def add_headroom_arguments(parser: argparse.ArgumentParser, trials: int, episodes: int, eval_episodes: int) -> None:
    """The options :mod:`tuning.headroom` and :mod:`tuning.push_headroom` share."""
    parser.add_argument("--env", default="ipf_env/ComanVersatile-v0")
    parser.add_argument("--env-kwargs", default="{}")
    parser.add_argument("--controller", default="best-constant", help="the robust constant to compare with")
    parser.add_argument("--trials", type=int, default=trials)
    parser.add_argument("--episodes", type=int, default=episodes, help="CMA-ES episodes per trial (seeds 0..)")
    parser.add_argument("--sigma", type=float, default=0.3, help="CMA-ES initial step from the robust constant")
    parser.add_argument("--eval-episodes", type=int, default=eval_episodes)
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED, help="the first held-out seed")
    parser.add_argument("--out", required=True)
    add_executor_arguments(parser)


def robust_constant(env_id: str, env_kwargs: dict, spec: str, need_constant: bool = True):
    """(the env's action names, its replan period, the action of the constant ``spec``; None for
    another kind of controller when not ``need_constant``)."""
    import gymnasium as gym

    import ipf_env  # noqa: F401  (registers the ids)

    env = gym.make(env_id, **env_kwargs)
    names, period = list(env.unwrapped.config.action_names), env.unwrapped.config.replan_period
    controller = load_controller(spec, env.action_space.shape[0], env_id)
    env.close()
    if not isinstance(controller, ConstantController):
        if need_constant:
            raise ConfigError(f"--controller {spec!r}: a constant is needed here (a constant.json or best-constant)")
        return names, period, None
    return names, period, np.asarray(controller.action, np.float32)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tuning.headroom", description=__doc__.splitlines()[0])
    add_headroom_arguments(parser, trials=16, episodes=48, eval_episodes=300)
    parser.add_argument("--context", default="payload")
    parser.add_argument("--bins", required=True)
    parser.add_argument("--start", choices=("zero", "robust"), default="zero",
                        help="the bins' CMA-ES starts at Table II (zero) or at --controller's constant")
    args = parser.parse_args(argv)
    out = Path(args.out)
    try:
        bins = parse_bins(args.bins)
        base = json.loads(args.env_kwargs)
        robust_kwargs = merge_controller_kwargs(dict(base), args.controller, args.env)
        randomize = dict(base.get("randomize") or {})
        from_robust = args.start == "robust"
        names, _, robust_action = robust_constant(args.env, robust_kwargs, args.controller,
                                                  need_constant=from_robust)
        executor = make_executor(args.executor, args.workers, args.address)
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    results = []
    train_seeds = np.arange(args.episodes)
    x0, sigma0 = (robust_action, args.sigma) if from_robust else (np.zeros(len(names), np.float32), SIGMA0)
    try:
        for lo, hi in bins:
            name = f"{args.context}_{lo:g}_{hi:g}"
            kwargs = {**robust_kwargs, "randomize": {**randomize, args.context: [lo, hi]}}
            identity = {"env": args.env, "env_kwargs": kwargs, "episodes": args.episodes, "seed": 0}
            if from_robust:
                identity |= {"start": robust_action.tolist(), "sigma": args.sigma}
            store = ResultStore(out / name / "trials.jsonl", identity)
            # from the robust constant: what knowing the bin adds to it; from zero: best_constant.search's
            best, study, _ = cma_search(names, x0, sigma0,
                                        lambda a, kw=kwargs: score(args.env, kw, a, train_seeds, executor),
                                        args.trials, 0, store)
            path = ConstantController(best, f"constant for {name}").save(
                out / name / "constant.json", env=args.env, env_kwargs={k: v for k, v in kwargs.items()
                                                                        if k != "randomize"},
                groups=list(names), score=study.best_value, context={args.context: [lo, hi]})
            s_bin, r_bin = evaluate_episodes(str(path), args.env, kwargs, args.eval_episodes, args.seed,
                                             out / name / "context_constant", executor)
            s_rob, r_rob = evaluate_episodes(args.controller, args.env, kwargs, args.eval_episodes, args.seed,
                                             out / name / "robust", executor)
            results.append({"bin": [lo, hi], "constant": best.tolist(), "names": list(names),
                            "context_constant": s_bin["fall_rate"], "robust": s_rob["fall_rate"],
                            "paired": paired(r_bin, r_rob)})
    finally:
        executor.close()
    width = np.array([hi - lo for lo, hi in bins])
    w = width / width.sum()
    overall = {k: float(sum(wi * r[k]["rate"] for wi, r in zip(w, results, strict=True)))
               for k in ("context_constant", "robust")}
    report = {"env": args.env, "context": args.context, "controller": args.controller, "bins": results,
              "weighted_fall_rate": overall, "eval_episodes_per_bin": args.eval_episodes, "seed": args.seed}
    (out / "headroom.json").write_text(json.dumps(report, indent=2))
    lines = [f"| {args.context} bin | constant for the bin | robust constant | paired difference (95% CI) | McNemar p |",
             "|---|---|---|---|---|"]
    for r in results:
        p = r["paired"]
        lines.append(f"| {r['bin'][0]:g} to {r['bin'][1]:g} | {r['context_constant']['rate']:.3f} | "
                     f"{r['robust']['rate']:.3f} | {p['difference']:+.3f} ({p['ci95'][0]:+.3f} to {p['ci95'][1]:+.3f}) "
                     f"| {p['mcnemar_p']:.3g} |")
    lines.append(f"| weighted | {overall['context_constant']:.3f} | {overall['robust']:.3f} | | |")
    (out / "headroom.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
