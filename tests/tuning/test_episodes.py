"""Episode mode: the fall rate over drawn episodes, resumable, paired between controllers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.stats import binom

from tuning.compare import main as compare_main
from tuning.episodes import breakdown, paired
from tuning.evaluate import main as evaluate_main
from tuning.sweep import wilson

SMALL = ["--env", "ipf_env/IPFPush-v0", "--env-kwargs", '{"push_force_range": [150, 400], "episode_duration": 3.0}',
         "--episodes", "6", "--seed", "7", "--workers", "1", "--quiet"]


def _rows(falls):
    return [{"seed": i, "fell": bool(f)} for i, f in enumerate(falls)]


def test_paired_difference_and_mcnemar_match_hand_computation():
    a = _rows([1, 1, 1, 0, 0, 1, 0, 0, 1, 1])
    b = _rows([1, 0, 0, 0, 0, 0, 0, 0, 1, 0])
    p = paired(a, b)
    assert p["difference"] == pytest.approx(0.6 - 0.2)
    assert p["falls_only_this"] == 4 and p["falls_only_other"] == 0
    assert p["mcnemar_p"] == pytest.approx(2 * binom.cdf(0, 4, 0.5))  # exact two-sided: 2 x 0.5^4
    assert p["ratio"] == pytest.approx(3.0)
    assert p["ci95"][0] <= p["difference"] <= p["ci95"][1]
    with pytest.raises(ValueError, match="same episodes"):
        paired(a, b[:-1])


def test_breakdown_bins_and_wilson():
    rows = [{"fell": f, "payload": x} for f, x in [(1, -0.05), (0, -0.01), (1, 0.05), (1, 0.2), (0, 0.15)]]
    bins = breakdown(rows, "payload", (-0.1, 0.0, 0.1, 0.2))
    assert [b["episodes"] for b in bins] == [2, 1, 2]  # the last bin holds its upper edge
    assert bins[0]["fall_rate"] == 0.5 and bins[0]["ci95"] == list(wilson(1, 2))


def test_episode_evaluation_resumes_and_pairs(tmp_path):
    out = tmp_path / "ht"
    assert evaluate_main(["--controller", "hand-tuned", "--out", str(out), *SMALL]) == 0
    first = json.loads((out / "summary.json").read_text())
    assert first["episodes"] == 6 and first["seeds"]["first"] == 7
    k = first["fall_rate"]["falls"]
    assert first["fall_rate"]["rate"] == pytest.approx(k / 6) and first["fall_rate"]["ci95"] == pytest.approx(wilson(k, 6))
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (out / "episodes.jsonl").write_text("\n".join(lines[:4]) + "\n")  # 3 episodes left, as if killed
    assert evaluate_main(["--controller", "hand-tuned", "--out", str(out), *SMALL]) == 0
    again = json.loads((out / "summary.json").read_text())
    assert again["fall_rate"] == first["fall_rate"]
    cmp = tmp_path / "cmp"
    assert compare_main(["--controllers", "hand-tuned", "hand-tuned", "--out", str(cmp), *SMALL]) == 0
    result = json.loads((cmp / "comparison.json").read_text())
    assert result["paired"][0]["difference"] == 0.0 and (cmp / "fall_rate.png").exists()
    assert not math.isnan(result["summaries"][0]["fall_rate"]["rate"])
    assert np.isfinite(result["summaries"][0]["mean_action"]).all()


def test_schedule_recovers_a_known_slope(tmp_path):
    """An action that is 2 x payload gives a slope of 2 against the payload and its bins' means."""
    from tuning.cells import ResultStore
    from tuning.schedule import main as schedule_main

    rng = np.random.default_rng(0)
    store = ResultStore(tmp_path / "episodes.jsonl", {"kind": "episodes"})
    for i in range(40):
        x = float(rng.uniform(-0.1, 0.2))
        store.add(str(i), {"seed": i, "fell": False, "payload": x, "friction": 0.7, "floor_tilt_rad": 0.0,
                           "push_impulse_Ns": 5.0, "mean_action": [0.0], "push_action": [2.0 * x]})
    assert schedule_main(["--episodes", str(tmp_path), "--names", "com", "--out", str(tmp_path / "s")]) == 0
    dep = json.loads((tmp_path / "s" / "schedule.json").read_text())
    assert dep["payload"]["com"]["slope_per_unit"] == pytest.approx(2.0)
    assert (tmp_path / "s" / "schedule.png").exists()


def test_headroom_bins_are_validated():
    from nmpc.exceptions import ConfigError
    from tuning.headroom import parse_bins

    assert parse_bins("-0.1:0.05,0.05:0.2") == [(-0.1, 0.05), (0.05, 0.2)]
    with pytest.raises(ConfigError, match="LO < HI"):
        parse_bins("0.2:0.1")
    with pytest.raises(ConfigError, match="LO:HI"):
        parse_bins("a:b")


def test_headroom_from_the_robust_constant_starts_at_it(tmp_path):
    """``--start robust``: the first action each bin's CMA-ES scores is the robust constant, and
    the bin's constant and the robust one run the same held-out episodes."""
    from tuning.controllers import load_controller
    from tuning.headroom import main as headroom_main

    out = tmp_path / "h"
    kwargs = {"nmpc": "finite_feet_timing", "adjust_timing": True, "episode_duration": 1.5}
    assert headroom_main(["--env", "ipf_env/ComanVersatile-v0", "--env-kwargs", json.dumps(kwargs),
                          "--context", "payload", "--bins=0.1:0.2", "--start", "robust", "--trials", "1",
                          "--episodes", "2", "--eval-episodes", "2", "--workers", "1", "--out", str(out)]) == 0
    robust = load_controller("best-constant", 6, "ipf_env/ComanVersatile-v0").action
    first = json.loads((out / "payload_0.1_0.2" / "trials.jsonl").read_text().splitlines()[1])["key"]
    assert np.allclose(json.loads(first), robust)
    report = json.loads((out / "headroom.json").read_text())
    assert report["bins"][0]["paired"]["difference"] == pytest.approx(
        report["bins"][0]["context_constant"]["rate"] - report["bins"][0]["robust"]["rate"])
