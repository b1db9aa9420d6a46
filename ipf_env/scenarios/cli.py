"""Command line: run a scenario file and write summary.json, trajectory.npz and plot.png.

    python -m ipf_env.scenarios SCENARIO.yaml|NAME --out DIR [--plant ipf|ipf_ideal|coman]
"""

from __future__ import annotations

import argparse
import json
import sys

from ipf_env.core.scenario import load_scenario
from ipf_env.scenarios.plotting import plot_result
from ipf_env.scenarios.runner import run_scenario
from nmpc.exceptions import ConfigError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ipf_env.scenarios", description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help="shipped scenario name (configs/scenarios/<name>.yaml) or a YAML path")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--plant", choices=["ipf", "ipf_ideal", "coman"], help="override the file's plant")
    parser.add_argument("--video", help="render an MP4 of the run (plant coman)")
    parser.add_argument("--no-plot", action="store_true", help="skip plot.png")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        result = run_scenario(scenario, args.plant, progress=not args.quiet, video=args.video)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = result.save(args.out)
    if not args.no_plot:
        plot_result(result, out / "plot.png")
    s = result.summary
    print(json.dumps({k: s[k] for k in ("scenario", "plant", "fell", "fall_time", "max_abs_slack_m",
                                        "dcm_violations", "qp_failures", "solve_time_ms")}))
    print(f"wrote {out}/summary.json, trajectory.npz" + ("" if args.no_plot else ", plot.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
