"""Both plants implement the simulation protocol; the layers import only what they may."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from ipf_env.core.protocol import Simulation
from ipf_env.core.scenario import parse_scenario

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


#: ipf_env's floors, bottom up: a module may import its own floor and those below, never above.
FLOORS = (
    ("ipf_env.core",),                                   # the scenario format and its options, pushes, clock, results
    ("ipf_env.ipf", "ipf_env.coman"),                     # the plants
    ("ipf_env.scenarios", "ipf_env.envs"),                # the front ends: runner, CLI, plots; the Gymnasium envs
)


def floor_of(module: str) -> int | None:
    for i, prefixes in enumerate(FLOORS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return i
    return None


def test_ipf_env_layers_run_one_way():
    """The base imports no plant and no front end; a plant imports no front end; every import
    (TYPE_CHECKING ones too) goes down or stays on its floor."""
    for p in modules("ipf_env"):
        module = ".".join(p.relative_to(ROOT).with_suffix("").parts)
        own = floor_of(module)
        if own is None:
            continue
        for m in imports(p):
            other = floor_of(m)
            assert other is None or other <= own, f"{module} (floor {own}) imports {m} (floor {other})"
    for p in modules("ipf_env/core"):
        bad = {m for m in imports(p) if m.split(".")[0] in {"mujoco", "numba", "gymnasium"}}
        assert not bad, (p, bad)


def test_configs_import_without_mujoco_or_numba():
    """The option models (scenario, plant, tracking, env kwargs) load without MuJoCo or Numba."""
    code = ("import sys\n"
            "import ipf_env.core.scenario, ipf_env.core.plant_config, ipf_env.core.tracking_config, ipf_env.envs.config\n"
            "import nmpc.config\n"
            "heavy = sorted(m for m in ('mujoco', 'numba', 'torch') if m in sys.modules)\n"
            "assert not heavy, heavy\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_no_import_hides_behind_type_checking_and_no_private_access():
    """The robot's helpers get the closed loop as a protocol (ipf_env.coman.loop): no module imports
    an ipf_env module under TYPE_CHECKING (a cycle hidden from the import graph), and none reads
    another object's private attributes (``sim._x``)."""
    for p in modules("ipf_env"):
        tree = ast.parse(p.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                hidden = {m for n in node.body for m in imports_of(n)}
                assert not {m for m in hidden if m.startswith("ipf_env")}, (p, hidden)
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                owner = ast.unparse(node.value)
                assert owner in ("self", "cls") or owner.startswith("self."), f"{p}: {owner}.{node.attr}"


def imports_of(node) -> set[str]:
    if isinstance(node, ast.Import):
        return {a.name for a in node.names}
    if isinstance(node, ast.ImportFrom) and node.module:
        return {node.module}
    return set()
