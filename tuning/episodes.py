"""Episode mode: the fall rate of a controller over episodes drawn from an env's own distribution.

    python -m tuning.evaluate --controller hand-tuned --env ipf_env/ComanVersatile-v0 \\
        --episodes 1000 --seed 1000000 --out DIR

Episode ``i`` is ``env.reset(seed=seed + i)``: its pushes and, with ``randomize``, its conditions are
drawn from that seed, so every controller meets the same episodes. Training (seeds from 0) and the
CMA-ES selection (seeds 0..episodes-1) stay below :data:`HELD_OUT_SEED`, the default here. Each
finished episode is appended to ``DIR/episodes.jsonl`` (a rerun resumes). Writes
``DIR/summary.json`` (``fall_rate`` with its Wilson interval, breakdowns by push, payload,
friction and floor), ``DIR/episodes.csv`` and ``DIR/fall_rate.png``. :func:`paired` compares two
controllers over the same episodes (McNemar's exact test, a paired bootstrap interval).
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from .cells import ResultStore
from .sweep import bootstrap_ci, wilson

#: The first seed of the held-out episodes: training and selection use seeds below it.
HELD_OUT_SEED = 1_000_000

#: Breakdown bins: (key of an episode row, bin edges).
BREAKDOWNS = {
    "push_impulse_Ns": (0.0, 10.0, 20.0, 30.0, 40.0, 60.0),
    "payload": (-0.1, 0.0, 0.1, 0.2),
    "friction": (0.4, 0.6, 0.8, 1.0),
    "floor_tilt_rad": (0.0, 0.005, 0.01),
    "pushes": (0.5, 1.5, 2.5, 3.5),
}

#: The response to a push: the actions this long after its onset, s (``push_action``).
PUSH_WINDOW = 0.5

_ENVS: dict = {}


def env_and_controller(env_id: str, env_kwargs: dict, controller_spec: str):
    """The env and the controller of a chunk, made once per worker process and reused."""
    from .controllers import load_controller

    key = (env_id, json.dumps(env_kwargs, sort_keys=True, default=str), controller_spec)
    if key not in _ENVS:
        env = gym.make(env_id, **env_kwargs)
        _ENVS[key] = (env, load_controller(controller_spec, env.action_space.shape[0], env_id))
    return _ENVS[key]


def run_chunk(env_id: str, env_kwargs: dict, controller_spec: str, seeds: list[int]) -> list[dict]:
    """The episodes of ``seeds``, one row each: fell, time, what was drawn, the mean action."""
    env, controller = env_and_controller(env_id, env_kwargs, controller_spec)
    return episode_rows(env, controller, seeds)


def episode_rows(env: gym.Env, controller, seeds) -> list[dict]:
    """:func:`run_chunk`'s episodes with a made env and controller. A controller with a ``see``
    method is shown each step's ``info`` (the reset's first): only oracles use it."""
    see = getattr(controller, "see", None)
    rows = []
    for seed in seeds:
        obs, info = env.reset(seed=int(seed))
        if see is not None:
            see(info)
        pushes = info["pushes"]
        conditions = info.get("conditions", {})
        actions, times = [], []
        t = float(info.get("time", 0.0))
        while True:
            a = controller.act(obs)
            actions.append(np.asarray(a, float))
            times.append(t)
            obs, _, term, trunc, info = env.step(a)
            t = float(info["time"])
            if see is not None:
                see(info)
            if term or trunc:
                break
        # the actions in the half second after each push's onset (the response to it)
        after = [a for a, t0 in zip(actions, times, strict=True)
                 if any(p["time"] <= t0 < p["time"] + PUSH_WINDOW for p in pushes)]
        forces = [math.hypot(*p["force"][:2]) for p in pushes]
        tilt = conditions.get("floor_tilt", (0.0, 0.0))
        rows.append({
            "seed": int(seed), "fell": bool(info["fallen"]), "time": float(info["time"]),
            "pushes": len(pushes), "push_max_N": max(forces, default=0.0),
            "push_impulse_Ns": max((f * p["duration"] for f, p in zip(forces, pushes, strict=True)), default=0.0),
            "payload": float(conditions.get("payload", 0.0)), "friction": conditions.get("friction"),
            "floor_tilt_rad": float(math.hypot(*tilt)), "latency_s": float(conditions.get("latency", 0.0)),
            "qp_failures": int(info["qp_failures"]), "mean_action": np.mean(actions, axis=0).tolist(),
            "push_action": np.mean(after, axis=0).tolist() if after else None,
        })
    return rows


def run_episodes(controller: str, env_id: str, env_kwargs: dict, episodes: int, seed: int, out: Path,
                 executor, progress: bool = True, chunk: int = 10) -> list[dict]:
    """The episodes ``seed .. seed + episodes - 1`` of one controller (resumed from ``out``)."""
    from tqdm.auto import tqdm

    store = ResultStore(out / "episodes.jsonl", {"kind": "episodes", "controller": controller, "env": env_id,
                                                 "env_kwargs": env_kwargs, "seed": seed})
    todo = [s for s in range(seed, seed + episodes) if str(s) not in store.results]
    chunks = [(env_id, env_kwargs, controller, todo[i:i + chunk]) for i in range(0, len(todo), chunk)]
    with tqdm(total=episodes, initial=episodes - len(todo), desc=f"{controller} episodes", disable=not progress,
              unit="ep") as bar:
        for _, rows in executor.run(run_chunk, chunks):
            for row in rows:
                store.add(str(row["seed"]), row)
            bar.update(len(rows))
    return [store.results[str(s)] for s in range(seed, seed + episodes)]


def breakdown(rows: list[dict], key: str, edges) -> list[dict]:
    """Fall rate per bin of ``key`` (bins ``[edges[i], edges[i + 1])``, the last one closed)."""
    out = []
    for i in range(len(edges) - 1):
        lo, hi = edges[i], edges[i + 1]
        last = i == len(edges) - 2
        sel = [r for r in rows if r.get(key) is not None and lo <= r[key] and (r[key] < hi or last and r[key] <= hi)]
        k = sum(r["fell"] for r in sel)
        out.append({"bin": [lo, hi], "episodes": len(sel), "fall_rate": k / len(sel) if sel else None,
                    "ci95": list(wilson(k, len(sel))) if sel else None})
    return out


def summarize_episodes(rows: list[dict], controller: str, env_id: str, env_kwargs: dict, seed: int,
                       seconds: float) -> dict:
    n = len(rows)
    k = sum(r["fell"] for r in rows)
    return {
        "controller": controller, "env": env_id, "env_kwargs": env_kwargs, "mode": "episodes",
        "episodes": n, "seeds": {"first": seed, "last": seed + n - 1, "episode_seed": "first + i"},
        "fall_rate": {"rate": k / n if n else None, "falls": k, "ci95": list(wilson(k, n))},
        "breakdowns": {key: breakdown(rows, key, edges) for key, edges in BREAKDOWNS.items()},
        "mean_action": np.mean([r["mean_action"] for r in rows], axis=0).tolist() if rows else [],
        "qp_failures": int(sum(r["qp_failures"] for r in rows)),
        "wall_time_s": seconds,
    }


def paired(a: list[dict], b: list[dict], seed: int = 0) -> dict:
    """``a`` against ``b`` over the same episodes: the difference of their fall rates with a paired
    bootstrap 95 % interval, the ratio, and McNemar's exact test on the discordant episodes."""
    from scipy.stats import binomtest

    if [r["seed"] for r in a] != [r["seed"] for r in b]:
        raise ValueError("paired comparison needs the same episodes (seeds) for both controllers")
    fa = np.array([r["fell"] for r in a], float)
    fb = np.array([r["fell"] for r in b], float)
    lo, hi = bootstrap_ci(fa - fb, np.random.default_rng(seed))
    only_a, only_b = int(((fa == 1) & (fb == 0)).sum()), int(((fa == 0) & (fb == 1)).sum())
    p = binomtest(only_a, only_a + only_b, 0.5).pvalue if only_a + only_b else 1.0
    return {"difference": float(fa.mean() - fb.mean()), "ci95": [lo, hi],
            "ratio": float(fa.mean() / fb.mean()) if fb.mean() > 0 else None,
            "falls_only_this": only_a, "falls_only_other": only_b, "mcnemar_p": float(p)}


def write_csv(rows: list[dict], path: Path) -> None:
    lists = ("mean_action", "push_action")
    keys = [k for k in rows[0] if k not in lists] + [k for k in lists if k in rows[0]] if rows else []
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for r in rows:
            w.writerow([json.dumps(r[k]) if k in lists else r[k] for k in keys])


def plot_breakdowns(summaries: list[dict], path: Path) -> None:
    """Fall rate per bin of each breakdown, one line per controller, with Wilson intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(BREAKDOWNS)
    fig, axes = plt.subplots(1, len(keys), figsize=(3.2 * len(keys), 3.2), sharey=True)
    for ax, key in zip(axes, keys, strict=True):
        for s in summaries:
            bins = [b for b in s["breakdowns"][key] if b["episodes"]]
            x = [0.5 * (b["bin"][0] + b["bin"][1]) for b in bins]
            y = [b["fall_rate"] for b in bins]
            err = np.array([[max(b["fall_rate"] - b["ci95"][0], 0.0), max(b["ci95"][1] - b["fall_rate"], 0.0)]
                            for b in bins]).T
            ax.errorbar(x, y, yerr=err if len(bins) else None, marker="o", capsize=3,
                        label=f"{s.get('label', s['controller'])} ({s['fall_rate']['rate']:.2f})")
        ax.set_xlabel(key)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fall rate")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def evaluate_episodes(controller: str, env_id: str, env_kwargs: dict, episodes: int, seed: int, out: Path,
                      executor, progress: bool = True) -> tuple[dict, list[dict]]:
    """Run (or resume) the episodes and write the summary, the CSV and the plot."""
    start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    rows = run_episodes(controller, env_id, env_kwargs, episodes, seed, out, executor, progress)
    summary = summarize_episodes(rows, controller, env_id, env_kwargs, seed, time.perf_counter() - start)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    write_csv(rows, out / "episodes.csv")
    plot_breakdowns([summary], out / "fall_rate.png")
    return summary, rows
