"""Run a scenario on the plant it names (reduced IPF or the MuJoCo COMAN)."""

from __future__ import annotations

from ipf_env.core.results import SimulationResult
from ipf_env.core.scenario import Scenario


def run_scenario(scenario: Scenario, plant: str | None = None, progress: bool = False,
                 video: str | None = None) -> SimulationResult:
    """Run ``scenario``; ``plant`` overrides its ``plant`` field."""
    which = plant or scenario.plant
    if which == "coman":
        from ipf_env.coman.simulation import run_coman  # MuJoCo is only imported when needed

        return run_coman(scenario, progress=progress, video=video)
    if video:
        raise ValueError("--video renders the MuJoCo robot; it needs plant 'coman'")
    from ipf_env.ipf.simulation import run_ipf

    return run_ipf(scenario, which, progress=progress)
