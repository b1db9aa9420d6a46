"""Best-constant baseline: one constant log-weight vector found by CMA-ES (Optuna).

    python -m tuning.best_constant --env ipf_env/IPFPush-v0 --trials 40 --episodes 48 [--out DIR]

The objective is the score on a fixed set of training pushes drawn from the environment's
own push distribution (seeds 0..episodes-1, the training seeds): 1 per recovered episode,
half the surviving fraction of the episode otherwise. The result is saved like a policy
(``constant.json``, loadable by every tool with ``--controller PATH`` or ``best-constant``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np

import ipf_env  # noqa: F401

from .cells import ResultStore
from .controllers import ConstantController, shipped
from .executor import add_executor_arguments, make_executor

#: CMA-ES's first step from Table II (action 0), in action units.
SIGMA0 = 0.5


def _score_chunk(env_id: str, env_kwargs: dict, action: np.ndarray, seeds: np.ndarray) -> list[float]:
    env = gym.make(env_id, **env_kwargs)
    duration = env.unwrapped.config.episode_duration
    scores = []
    for s in seeds:
        env.reset(seed=int(s))
        while True:
            _, _, term, trunc, info = env.step(action)
            if term or trunc:
                break
        scores.append(1.0 if not info["fallen"] else 0.5 * info["time"] / duration)
    env.close()
    return scores


def score(env_id: str, env_kwargs: dict, action: np.ndarray, seeds: np.ndarray, executor, chunks: int = 2) -> float:
    """Mean episode score of a constant action over the seeds, in ``chunks`` tasks of the executor."""
    parts = [(env_id, env_kwargs, action, c) for c in np.array_split(seeds, chunks) if len(c)]
    results = dict((a[3][0], r) for a, r in executor.run(_score_chunk, parts))  # chunk order, whatever finished first
    return float(np.mean([v for a in parts for v in results[a[3][0]]]))


def search(env_id: str, env_kwargs: dict, trials: int, episodes: int, seed: int, executor, store=None):
    """CMA-ES over the constant action. ``store`` (a ResultStore) keeps every evaluated score: the
    seeded sampler proposes the same actions again on a rerun, which then reuse their scores."""
    env = gym.make(env_id, **env_kwargs)
    names = env.unwrapped.config.action_names  # the weight groups, then "timing" with adjust_timing
    dim = env.action_space.shape[0]
    env.close()
    seeds = np.arange(episodes)
    best, study, baseline = cma_search(list(names), np.zeros(dim, np.float32), SIGMA0,
                                       lambda a: score(env_id, env_kwargs, a, seeds, executor), trials, seed, store)
    return best, study, baseline, names


def cma_search(names: list[str], x0: np.ndarray, sigma0: float, scorer, trials: int, seed: int, store=None):
    """Optuna's CMA-ES maximising ``scorer(action)`` over actions in [-1, 1]^len(names) from ``x0``
    (evaluated first, as the baseline). Returns (best action, study, the score of ``x0``)."""
    import optuna
    from tqdm.auto import tqdm

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    start = {n: float(v) for n, v in zip(names, x0, strict=True)}
    with warnings.catch_warnings():  # x0 and sigma0: deprecated in optuna 4.9 (for 6.0), as locked here
        warnings.simplefilter("ignore", FutureWarning)
        sampler = optuna.samplers.CmaEsSampler(x0=start, sigma0=sigma0, seed=seed)
    study = optuna.create_study(direction="maximize", sampler=sampler)

    def cached_score(a: np.ndarray) -> float:
        key = json.dumps([float(v) for v in a])
        if store is not None and key in store.results:
            return float(store.results[key])
        value = scorer(a)
        if store is not None:
            store.add(key, value)
        return value

    baseline = cached_score(np.asarray(x0, np.float32))
    study.enqueue_trial(start)

    def objective(trial):
        return cached_score(np.array([trial.suggest_float(n, -1.0, 1.0) for n in names], np.float32))

    with tqdm(total=trials, desc="CMA-ES trials") as bar:
        study.optimize(objective, n_trials=trials, callbacks=[lambda s, t: bar.update(1)])
    best = np.array([study.best_params[n] for n in names], np.float32)
    return best, study, baseline


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tuning.best_constant", description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="ipf_env/IPFPush-v0")
    parser.add_argument("--env-kwargs", default='{"push_force_range": [0.0, 250.0]}')
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--episodes", type=int, default=48)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", help="folder of constant.json (default: the shipped one of --env)")
    add_executor_arguments(parser)
    args = parser.parse_args(argv)
    kwargs = json.loads(args.env_kwargs)
    start = time.perf_counter()
    out = Path(args.out) if args.out else shipped(args.env, "best-constant").parent
    # resumable: the score of every evaluated action in trials.jsonl (runs/ by default, not the package)
    log = (Path(args.out) if args.out else Path("runs") / "best_constant" / args.env.split("/")[-1]) / "trials.jsonl"
    store = ResultStore(log, {"env": args.env, "env_kwargs": kwargs, "episodes": args.episodes, "seed": args.seed})
    if store.reused:
        print(f"{log}: reusing {store.reused} evaluated actions")
    executor = make_executor(args.executor, args.workers, args.address)
    try:
        best, study, baseline, names = search(args.env, kwargs, args.trials, args.episodes, args.seed, executor, store)
    finally:
        executor.close()
    ConstantController(best, "best-constant").save(
        out / "constant.json", env=args.env, env_kwargs=kwargs, groups=list(names), score=study.best_value,
        hand_tuned_score=baseline, trials=args.trials, training_seeds=f"0..{args.episodes - 1}",
        sampler="optuna CmaEsSampler", sampler_seed=args.seed, wall_time_s=time.perf_counter() - start)
    print(f"best constant {dict(zip(names, np.round(best, 3)))}: score {study.best_value:.3f} "
          f"(hand-tuned {baseline:.3f}) -> {out / 'constant.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
