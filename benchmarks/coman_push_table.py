"""Largest forward push recovered while stepping in place, per strategy set (paper Sec. IV-B.1).

    python -m benchmarks.coman_push_table --out DIR [--step 5] [--onsets 2.0:2.8:0.05] [--plants coman,ipf]

For ``ablation_ankle`` (ankle only), ``ablation_ankle_hip`` (ankle + hip) and
``finite_feet`` (ankle + hip + stepping + height), the push of
``configs/scenarios/coman_push_step_in_place.yaml`` (forward, 0.1 s; 2.4 s on the
setup's clock is mid-step) is applied at every force of a ``--step`` N grid and every
onset of ``--onsets`` (on that clock the gait starts at 1.2 s; one step is 0.8 s), on the MuJoCo COMAN and
on the reduced IPF plant (same NMPC, same gait, same push on the gait clock). The largest
recovered force of one onset is the largest grid force *with every smaller one recovered*
(falling is not monotonic in the force on the robot: a bisection would pick either side of
a gap). Reported per config: the force at the paper's onset (2.4 s), and the mean over the
onsets with a 95 % t-interval and the paired difference to the previous strategy set.
Writes ``DIR/push_table.json`` (every run), ``DIR/push_table.md`` and ``DIR/push_table.png``
(largest recovered force against the onset, per plant); ``--plot-only DIR/push_table.json``
redraws the figure from a saved table.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from ipf_env.coman.simulation import ComanSimulation
from ipf_env.core.pushes import Push
from ipf_env.core.scenario import load_scenario
from ipf_env.ipf.simulation import IPFSimulation
from tuning.cells import ResultStore
from tuning.executor import add_executor_arguments, make_executor

CONFIGS = {"ablation_ankle": "ankle", "ablation_ankle_hip": "ankle + hip", "finite_feet": "ankle + hip + stepping + height"}
PAPER_N = {"ablation_ankle": 100, "ablation_ankle_hip": 125, "finite_feet": 155}
PAPER_ONSET = 2.4  # s, on the clock of the paper's setup
#: The paper's setup (and the servo tracker) shifts the weight for 1.2 s before the gait starts;
#: the table's onsets are on that clock, so 2.4 s is mid-step whichever tracker runs.
SETUP_SHIFT = 1.2


def recovers(plant: str, nmpc: str, force: float, onset: float, tracking: dict | None = None) -> bool:
    """One run: does the robot (or the IPF) survive the forward push of ``force`` N at ``onset``?

    ``onset`` is on the clock of the paper's setup, whose gait starts after a 1.2 s weight shift
    (``SETUP_SHIFT``: 2.4 s is mid-step); a plant or tracker without that shift (the IPF, the
    whole-body QP) gets the push at the same gait time and runs the same gait duration."""
    sc = load_scenario("coman_push_step_in_place")
    shift = SETUP_SHIFT
    coman = plant == "coman"
    if coman and tracking:
        sc = sc.updated(tracking={**sc.tracking_options(), **tracking})
    own = sc.tracking_config().weight_shift_duration if coman else 0.0
    t0 = onset - shift + own
    sc = sc.model_copy(update={"nmpc": nmpc, "plant": plant,
                               "pushes": (Push(time=t0, duration=0.1, force=(force, 0.0, 0.0)),)})
    sim = ComanSimulation(sc, record=False) if coman else IPFSimulation(sc, record=False)
    end = sc.duration - shift + own
    while sim.time < end - 1e-9 and not sim.fell:
        sim.control_step()
    return not sim.fell


def scan(plant: str, nmpc: str, onset: float, forces: list[float], extra: int = 2,
         tracking: dict | None = None) -> dict[float, bool]:
    """Outcomes up the force grid until the first fall, and ``extra`` forces beyond it (to show
    gaps: on the robot a larger push is sometimes recovered after a smaller one was not)."""
    outcomes: dict[float, bool] = {}
    left = None
    for f in forces:
        outcomes[f] = recovers(plant, nmpc, f, onset, tracking)
        if not outcomes[f] and left is None:
            left = extra
        elif left is not None:
            left -= 1
        if left is not None and left <= 0:
            break
    return outcomes


def _scan(*args):
    return scan(*args)


def largest_recovered(outcomes: dict[float, bool]) -> float:
    """Largest force with every smaller grid force recovered (0 if the smallest one fails)."""
    best = 0.0
    for f in sorted(outcomes):
        if not outcomes[f]:
            break
        best = f
    return best


def t_interval(x: np.ndarray) -> tuple[float, float]:
    """Mean and 95 % half-width (Student t) of ``x``."""
    from scipy import stats

    n = len(x)
    if n < 2:
        return float(np.mean(x)), float("nan")
    return float(np.mean(x)), float(stats.t.ppf(0.975, n - 1) * np.std(x, ddof=1) / math.sqrt(n))


def hip_authority(nmpc: str = "ablation_ankle_hip", push_duration: float = 0.1) -> dict:
    """Upper bound of what the flywheel adds to a push the ankle alone survives.

    With the CoP at the toe, the DCM excess ``e`` obeys ``e' = omega e + F / (m omega) -
    tau / (m h omega)`` (eq. 1 linearised). Discounted to the push onset, a flywheel that
    starts and ends at rest within the pitch limit ``theta_max`` is worth at most
    ``int e^{-omega t} tau dt / (m h omega) <= I theta_max / (m h)`` of DCM, and a push of ``F``
    over ``dt`` costs ``F (1 - e^{-omega dt}) / (m omega^2)``: the flywheel adds at most
    ``F = m omega^2 e / (1 - e^{-omega dt})`` to the largest recovered push.
    """
    from nmpc.config import load_nmpc_config

    cfg = load_nmpc_config(nmpc)
    m, h, I = cfg.model.mass, cfg.model.com_height, cfg.model.inertia_y
    theta = max(abs(cfg.limits.pitch.low), abs(cfg.limits.pitch.high))
    e = I * theta / (m * h)
    w = cfg.model.omega
    return {"inertia_y": I, "pitch_max_rad": theta, "dcm_m": e,
            "force_N": m * w * w * e / (1.0 - math.exp(-w * push_duration))}


def plot_table(table: dict, path: Path) -> None:
    """Largest recovered force against the push onset, one panel per plant, the paper's figures dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plants = list(table["plants"])
    onsets = np.array(table["onsets_s"])
    fig, axes = plt.subplots(1, len(plants), figsize=(6.5 * len(plants), 4.2), sharey=True, squeeze=False)
    for ax, p in zip(axes[0], plants):
        for (n, label), color in zip(CONFIGS.items(), ("tab:blue", "tab:orange", "tab:green")):
            e = table["plants"][p][n]
            ax.plot(onsets, e["per_onset_N"], "o-", color=color, ms=3.5,
                    label=f"{label}: mean {e['mean_N']:.1f} ± {e['ci95_N']:.1f} N")
            ax.axhline(PAPER_N[n], color=color, ls="--", lw=0.8)
        ax.axvline(PAPER_ONSET, color="0.5", lw=0.8, ls=":")
        tracker = ""
        if p == "coman":
            tracker = ", servo tracker" if table.get("tracking", {}).get("controller") == "servo" else ", whole-body QP"
        ax.set_title(f"{p}{tracker}: largest recovered forward push (0.1 s), {table['force_step_N']:g} N grid",
                     fontsize=10)
        ax.set_xlabel("push onset, gait start at 1.2 s [s] (one step: 0.8 s; dashed: paper)")
        ax.legend(fontsize=7.5, loc="upper left")
    axes[0][0].set_ylabel("force [N]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def parse_onsets(text: str) -> list[float]:
    if ":" in text:
        a, b, s = (float(v) for v in text.split(":"))
        return [round(a + k * s, 6) for k in range(int(round((b - a) / s)) + 1)]
    return [float(v) for v in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--step", type=float, default=5.0, help="force grid step, N")
    parser.add_argument("--max-force", type=float, default=320.0, help="largest force of the grid, N")
    parser.add_argument("--onsets", default="2.0:2.8:0.05", help="a:b:step or a,b,c (s; the gait starts at 1.2 s on this clock)")
    parser.add_argument("--plants", default="coman,ipf")
    add_executor_arguments(parser)
    parser.add_argument("--tracking", default="{}", help="COMAN tracking options as YAML/JSON, e.g. "
                        "'{controller: wbc, weight_shift_duration: 0, start_moving: true}' (the whole-body QP)")
    parser.add_argument("--plot-only", metavar="JSON", help="redraw push_table.png from a saved push_table.json")
    args = parser.parse_args(argv)
    if args.plot_only:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        plot_table(json.loads(Path(args.plot_only).read_text()), out / "push_table.png")
        print(f"wrote {out / 'push_table.png'}")
        return 0
    onsets = parse_onsets(args.onsets)
    if PAPER_ONSET not in onsets:
        onsets = sorted(onsets + [PAPER_ONSET])
    forces = [round(args.step * k, 6) for k in range(1, int(args.max_force // args.step) + 1)]
    plants = args.plants.split(",")
    import yaml

    tracking = yaml.safe_load(args.tracking) or {}
    if not isinstance(tracking, dict):
        parser.error(f"--tracking must be a mapping, got {args.tracking!r}")
    jobs = [(p, n, o, forces, 2, tracking) for p in plants for n in CONFIGS for o in onsets]
    out = Path(args.out)
    # resumable: each finished scan is appended to scans.jsonl; a rerun simulates only the rest
    store = ResultStore(out / "scans.jsonl", {"forces": forces, "tracking": tracking, "extra": 2})
    key = lambda j: f"{j[0]}|{j[1]}|{j[2]!r}"  # noqa: E731
    todo = [j for j in jobs if key(j) not in store.results]
    if store.reused:
        print(f"{out}: reusing {store.reused} finished scans, {len(todo)} to run")
    start = time.perf_counter()
    executor = make_executor(args.executor, args.workers, args.address)
    try:
        with tqdm(total=len(todo), desc="force scans", unit="scan") as bar:
            for job, outcomes in executor.run(_scan, todo):
                store.add(key(job), [[f, ok] for f, ok in outcomes.items()])
                bar.update(1)
    finally:
        executor.close()
    wall = time.perf_counter() - start
    runs: dict = {}
    results = []
    for j in jobs:
        outcomes = {float(f): bool(ok) for f, ok in store.results[key(j)]}
        runs.setdefault(j[0], {}).setdefault(j[1], {})[j[2]] = outcomes
        results.append(outcomes)
    n_runs = sum(len(r) for r in results)
    table: dict = {"onsets_s": onsets, "force_step_N": args.step, "wall_s": wall, "tracking": tracking, "plants": {}}
    lines = ["| strategies (config) | paper | plant | at 2.4 s (mid-step) | mean over onsets (95 % CI) | "
             "paired gain over the row above |", "|---|---|---|---|---|---|"]
    for p in plants:
        prev = None
        table["plants"][p] = {}
        for n, label in CONFIGS.items():
            per_onset = np.array([largest_recovered(runs[p][n][o]) for o in onsets])
            mean, half = t_interval(per_onset)
            entry = {"per_onset_N": per_onset.tolist(), "at_paper_onset_N": float(per_onset[onsets.index(PAPER_ONSET)]),
                     "mean_N": mean, "ci95_N": half,
                     "outcomes": {str(o): {str(f): ok for f, ok in runs[p][n][o].items()} for o in onsets}}
            gain = ""
            if prev is not None:
                gm, gh = t_interval(per_onset - prev)
                entry["paired_gain_N"], entry["paired_gain_ci95_N"] = gm, gh
                gain = f"{gm:+.1f} ± {gh:.1f} N"
            table["plants"][p][n] = entry
            lines.append(f"| {label} (`{n}`) | {PAPER_N[n]} N | {p} | {entry['at_paper_onset_N']:.0f} N | "
                         f"{mean:.1f} ± {half:.1f} N | {gain} |")
            prev = per_onset
    bound = hip_authority()
    table["hip_authority_bound"] = bound
    lines.append(f"\nHip (flywheel) authority bound: I_y theta_max / (m h) = {bound['inertia_y']:.4g} * "
                 f"{bound['pitch_max_rad']:.4f} / (m h) = {1000 * bound['dcm_m']:.1f} mm of DCM = "
                 f"{bound['force_N']:.1f} N of a 0.1 s push")
    out.mkdir(parents=True, exist_ok=True)
    (out / "push_table.json").write_text(json.dumps(table, indent=2))
    lines.append(f"\n{n_runs} runs, {len(onsets)} onsets {onsets[0]}..{onsets[-1]} s, {args.step:g} N grid, "
                 f"{wall:.0f} s wall ({args.executor} executor, {args.workers} workers; {store.reused} scans reused)")
    (out / "push_table.md").write_text("\n".join(lines) + "\n")
    plot_table(table, out / "push_table.png")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
