"""How a scheduler moves each weight group around a push (which strategy it recruits when).

    python -m tuning.interpret --controller learned --out DIR [--env ...] [--force 150] [--directions 0 90 180]

For each push direction, one episode with a push of ``--force`` N at ``--onset`` s; the
plot shows every adjusted weight group's log10 factor over time (0 = Table II), with the
push shaded, the planned duration of each step and the time left in it (with
``adjust_timing``, the timing action too), and the CoM distance from the support. The
controller runs with the env kwargs it was trained with. Writes
``DIR/weights_around_push.png`` and ``DIR/weights_around_push.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ipf_env  # noqa: F401,E402

from .controllers import load_controller, merge_controller_kwargs  # noqa: E402


def trace(env, controller, push: dict, seed: int = 0) -> dict:
    obs, _ = env.reset(seed=seed, options={"pushes": [push]})
    t, logw, dist, fell = [], [], [], False
    actions, duration, remaining = [], [], []
    while True:
        a = controller.act(obs)
        obs, _, term, trunc, info = env.step(a)
        sim = env.unwrapped.sim
        t.append(info["time"])
        logw.append(info["log_weights"])
        actions.append(np.asarray(a, float).tolist())
        duration.append(info["step_duration"])
        remaining.append(info["step_time_remaining"])
        com = sim.plant_state().com
        dist.append(float(np.hypot(*(com[:2] - sim.support[:2]))))
        if term or trunc:
            fell = info["fallen"]
            break
    return {"t": t, "log_weights": logw, "actions": actions, "step_duration": duration,
            "step_time_remaining": remaining, "com_support_distance": dist, "fell": fell, "push": push}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tuning.interpret", description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="learned")
    parser.add_argument("--env", default="ipf_env/IPFPush-v0")
    parser.add_argument("--env-kwargs", default="{}")
    parser.add_argument("--force", type=float, default=150.0)
    parser.add_argument("--onset", type=float, default=2.2)
    parser.add_argument("--directions", type=float, nargs="+", default=[0.0, 90.0, 180.0])
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    env = gym.make(args.env, **merge_controller_kwargs(json.loads(args.env_kwargs), args.controller, args.env))
    controller = load_controller(args.controller, env.action_space.shape[0], args.env)
    groups = env.unwrapped.config.group_names
    timing_action = env.unwrapped.config.adjust_timing
    runs = []
    for deg in args.directions:
        a = math.radians(deg)
        push = {"time": args.onset, "duration": 0.1, "force": [args.force * math.cos(a), args.force * math.sin(a), 0.0]}
        runs.append(trace(env, controller, push))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, len(runs), figsize=(4.5 * len(runs), 8), sharex=True, squeeze=False)
    for j, (deg, r) in enumerate(zip(args.directions, runs)):
        ax = axes[0, j]
        lw = np.array(r["log_weights"])
        for i, g in enumerate(groups):
            ax.plot(r["t"], lw[:, i], label=g)
        if timing_action:
            ax.plot(r["t"], np.array(r["actions"])[:, -1], "k--", label="timing action u")
        ax.set_title(f"{args.force:.0f} N at {deg:.0f} deg" + (" (fell)" if r["fell"] else ""))
        ax.set_ylabel("log10 weight factor")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.legend(fontsize=7)
        ax = axes[1, j]
        ax.step(r["t"], r["step_duration"], where="post", label="planned step duration")
        ax.plot(r["t"], r["step_time_remaining"], label="time left in the step")
        ax.set_ylabel("s")
        ax.legend(fontsize=7)
        ax = axes[2, j]
        ax.plot(r["t"], r["com_support_distance"])
        ax.set_xlabel("t [s]")
        ax.set_ylabel("|CoM - support| xy [m]")
        for ax in axes[:, j]:
            ax.axvspan(args.onset, args.onset + 0.1, color="0.8")
    fig.suptitle(f"weight schedule of {args.controller} around pushes ({args.env})")
    fig.tight_layout()
    fig.savefig(out / "weights_around_push.png", dpi=110)
    (out / "weights_around_push.json").write_text(json.dumps({"groups": list(groups), "runs": runs}, indent=1))
    print(f"wrote {out / 'weights_around_push.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
