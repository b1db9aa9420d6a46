"""Both plants implement the simulation protocol; the layers import only what they may."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from ipf_env.scenarios.config import parse_scenario
from ipf_env.scenarios.protocol import Simulation

ROOT = Path(__file__).resolve().parents[2]


def scenario(plant: str):
    return parse_scenario({"nmpc": "finite_feet", "plant": plant, "duration": 1.0, "replan_period": 0.05,
                           "gait": {"step_duration": 0.8, "step_length": 0.0, "step_width": 0.145}})


@pytest.mark.parametrize("plant", ["ipf", "coman"])
def test_both_plants_implement_the_protocol(plant):
    if plant == "coman":
        from ipf_env.coman.simulation import ComanSimulation as Sim
    else:
        from ipf_env.ipf.simulation import IPFSimulation as Sim
    sim = Sim(scenario(plant), record=False)
    assert isinstance(sim, Simulation)
    t0 = sim.time
    sim.control_step()
    assert sim.time == pytest.approx(t0 + sim.dt) and sim.plan is not None and not sim.fell
    assert sim.measured_state().com.shape == (3,) and sim.support.shape == (3,)


def imports(path: Path) -> set[str]:
    """Top-level names of every module a source file imports (absolute imports)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


def modules(package: str) -> list[Path]:
    return [p for p in (ROOT / package).rglob("*.py") if "assets" not in p.parts]


def test_layers_import_only_what_they_may():
    """nmpc knows no simulation; ipf_env knows nothing of SB3 or tuning; neither plant imports the other."""
    for p in modules("nmpc"):
        bad = {m for m in imports(p) if m.split(".")[0] in {"mujoco", "gymnasium", "ipf_env", "tuning", "stable_baselines3"}}
        assert not bad, (p, bad)
    for p in modules("ipf_env"):
        bad = {m for m in imports(p) if m.split(".")[0] in {"tuning", "stable_baselines3", "torch"}}
        assert not bad, (p, bad)
    for own, other in (("ipf", "ipf_env.coman"), ("coman", "ipf_env.ipf")):
        for p in modules(f"ipf_env/{own}"):
            assert not {m for m in imports(p) if m.startswith(other)}, p
