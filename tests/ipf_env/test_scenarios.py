"""Shipped scenarios reproduce the paper's IPF results; the CLI writes its contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ipf_env.core.scenario import load_scenario, parse_scenario
from ipf_env.ipf.simulation import run_ipf
from ipf_env.scenarios.cli import main as scenarios_main
from nmpc.exceptions import ConfigError


@pytest.fixture(scope="module")
def fig3_ideal():
    return run_ipf(load_scenario("fig3_finite_feet"), "ipf_ideal")


def test_fig3_ideal_reproduces_the_paper(fig3_ideal):
    """Fig. 3 on ipf_ideal: no fall, every final DCM inside its bounds, slack < 1 mm outside the push window."""
    s = fig3_ideal.summary
    assert not s["fell"]
    assert s["dcm_violations"] == 0 and s["steps"] == 7
    assert s["max_abs_slack_outside_push_window_m"] < 1e-3
    assert s["qp_failures"] == 0


def test_fig3_uses_hip_and_height_during_the_push(fig3_ideal):
    """Body rotation and height variation are recruited by the push and not before it: the pitch
    reaches its bound (the hip strategy saturates) during the push and stays below 1 % of it before."""
    tr = fig3_ideal.trajectory
    t = tr["t"]
    before = t < 2.0
    during = (t >= 2.0) & (t < 3.0)
    bound = np.degrees(load_scenario("fig3_finite_feet").nmpc_config().limits.pitch.high)
    pitch = np.degrees(np.abs(tr["angles"][:, 1]))
    assert pitch[before].max() < 0.01 * bound and pitch[during].max() > bound - 0.01
    dz = tr["com"][:, 2] - tr["com_ref"][:, 2]
    assert np.abs(dz[during]).max() > 2 * np.abs(dz[(t > 1.7) & (t < 2.0)]).max()


@pytest.mark.slow
def test_fig3_physical_plant_recovers():
    """On the physical plant (CoP clamped to the sole), the full Fig. 3 push is recovered at 20 Hz replanning."""
    r = run_ipf(load_scenario("fig3_finite_feet"), "ipf")
    assert not r.summary["fell"]
    foot = np.array(r.trajectory["cop"]) - np.array(r.trajectory["cop_support"])[:, :2]
    assert foot[:, 0].max() <= 0.13 + 1e-9 and foot[:, 0].min() >= -0.07 - 1e-9


def test_fig4_soft_walks_and_hard_fails():
    """Point feet on ipf_ideal: soft CoP walks 6 s; hard CoP (Goldfarb-Idnani) reports infeasible QPs and falls."""
    soft = run_ipf(load_scenario("fig4_point_feet_soft"), "ipf_ideal").summary
    assert not soft["fell"] and soft["duration"] == pytest.approx(6.0)
    hard = run_ipf(load_scenario("fig4_point_feet_hard"), "ipf_ideal").summary
    assert hard["qp_failures"] > 0 and hard["fell"]


def test_cli_writes_the_contract(tmp_path):
    """summary.json has the documented keys (docs/design.md); trajectory.npz the series at >= 100 Hz; plot.png exists."""
    path = tmp_path / "short.yaml"
    path.write_text(
        "nmpc: finite_feet\nplant: ipf\nduration: 1.0\n"
        "gait: {step_duration: 0.8, step_length: 0.1, step_width: 0.145}\n"
        "pushes: [{time: 0.5, duration: 0.1, force: [30.0, 0.0, 0.0]}]\n"
    )
    assert scenarios_main([str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    for key in ("fell", "fall_time", "duration", "max_abs_slack_m", "dcm_violations", "qp_failures", "solve_time_ms"):
        assert key in summary
    assert set(summary["solve_time_ms"]) >= {"median", "p90", "max"}
    data = np.load(tmp_path / "out" / "trajectory.npz")
    for key in ("t", "com", "com_vel", "cop", "support", "footholds", "slack", "angles", "dcm_offset"):
        assert key in data
    assert np.max(np.diff(data["t"])) <= 0.01 + 1e-9
    assert (tmp_path / "out" / "plot.png").stat().st_size > 10_000


def test_same_scenario_same_result():
    """Two runs of one scenario give identical trajectories (no hidden randomness)."""
    sc = load_scenario("fig3_finite_feet").model_copy(update={"duration": 2.5})
    a = run_ipf(sc, "ipf").trajectory
    b = run_ipf(sc, "ipf").trajectory
    np.testing.assert_array_equal(a["com"], b["com"])


@pytest.mark.parametrize("data,fragment", [
    ({"nmpc": "finite_feet", "duration": -1.0}, "duration"),
    ({"nmpc": "finite_feet", "duration": 1.0, "plant": "gazebo"}, "plant"),
    ({"nmpc": "nope", "duration": 1.0}, "nope"),
    ({"nmpc": "finite_feet", "duration": 1.0, "pushes": [{"time": 1.0, "duration": 0.1, "force": [1, 2]}]}, "pushes.0.force"),
    ({"nmpc": "finite_feet", "duration": 1.0, "nmpc_overrides": {"weights": {"alpha_cx": -3}}}, "weights.alpha_cx"),
])
def test_bad_scenarios_name_the_field(data, fragment):
    """Scenario errors name the offending field."""
    with pytest.raises(ConfigError, match=fragment):
        sc = parse_scenario(data, "test")
        sc.nmpc_config()


def test_passage_terrain_by_position_on_the_ipf():
    """The point-foot passage on the IPF plant: no fall; footholds beyond the stair edge (x >= 2.0 m)
    are planned and landed at its 2 cm height, those before it at 0 (terrain by position)."""
    sc = load_scenario("coman_passage_point_feet").model_copy(update={"plant": "ipf"})
    r = run_ipf(sc)
    assert not r.summary["fell"]
    landed = np.array([st["landing"] for st in r.steps])
    assert np.any(landed[:, 0] >= 2.05)
    assert np.allclose(landed[landed[:, 0] >= 2.0, 2], 0.02) and np.allclose(landed[landed[:, 0] < 2.0, 2], 0.0)
