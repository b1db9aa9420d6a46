"""tuning.ablate: the same episodes with one drawn condition nominal."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from tuning import ablate


def test_table_counts_the_falls_each_nominal_group_removes():
    rows = [{"seed": s, "variant": v, "fell": f} for s, v, f in [
        (1, "full", True), (1, "damping", False), (2, "full", True), (2, "damping", True),
        (3, "full", False), (3, "damping", True)]]
    by = {r["variant"]: r for r in ablate.table(rows) if r["episodes"]}
    assert by["full"]["falls"] == 2 and by["full"]["falls_removed"] == 0
    # seed 1's fall goes away with nominal damping; seed 3's new fall is not a removal
    assert by["damping"]["falls"] == 2 and by["damping"]["falls_removed"] == 1
    assert by["damping"]["fall_rate"] == pytest.approx(2 / 3)


def test_select_filters_falls_and_impulse():
    rows = [{"seed": 1, "fell": True, "push_impulse_Ns": 3.0}, {"seed": 2, "fell": False, "push_impulse_Ns": 3.0},
            {"seed": 3, "fell": True, "push_impulse_Ns": 20.0}]
    assert ablate.select(rows, True, 8.0) == [1]
    assert ablate.select(rows, False, None) == [1, 2, 3]


def test_variants_are_conditions_fields():
    from ipf_env.core.randomization import Conditions

    for nominal in ablate.VARIANTS.values():
        Conditions(**nominal)  # every group names real fields with nominal values


def test_ablation_reruns_an_episode_with_its_pushes(tmp_path):
    kwargs = {"episode_duration": 1.5}
    src = tmp_path / "run"
    src.mkdir()
    job = {"kind": "episodes", "controller": "hand-tuned", "env": "ipf_env/ComanVersatile-v0", "env_kwargs": kwargs,
           "seed": 7}
    row = {"seed": 7, "fell": False, "push_impulse_Ns": 1.0}
    (src / "episodes.jsonl").write_text(json.dumps({"job": job}) + "\n" + json.dumps({"key": "7", "value": row}) + "\n")
    assert ablate.main(["--episodes-from", str(src), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    result = json.loads((tmp_path / "out" / "ablation.json").read_text())
    assert [r["variant"] for r in result["rows"]] == list(ablate.VARIANTS)
    # "full" is the seed's own episode: the same draw, pushes and noise
    env = gym.make("ipf_env/ComanVersatile-v0", **kwargs)
    env.reset(seed=7)
    while True:
        _, _, term, trunc, info = env.step(np.zeros(env.action_space.shape))
        if term or trunc:
            break
    full = result["rows"][0]
    assert (full["fell"], full["time"]) == (bool(info["fallen"]), float(info["time"]))
    assert ablate.main(["--episodes-from", str(tmp_path / "nothing"), "--out", str(tmp_path / "o2")]) == 2
