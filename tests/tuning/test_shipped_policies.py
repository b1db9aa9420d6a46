"""Each shipped controller pinned on stored observation -> action pairs.

The pairs in ``data/shipped_actions.json`` were recorded from the shipped files (regenerate
after retraining a shipped policy, and say so in the CHANGELOG)::

    .venv/bin/python -m tests.tuning.test_shipped_policies

For a learned policy both the Gaussian mean of the SB3 policy (before SB3 clips it to the
action box, so any change of the network shows) and the controller's action (with the
residual offset of ``offset.json`` where there is one) are pinned.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import ipf_env  # noqa: F401  (registers the env ids)
from tuning.controllers import PolicyController, controller_env_kwargs, load_controller, shipped

DATA = Path(__file__).with_name("data") / "shipped_actions.json"
ENVS = ("ipf_env/IPFPush-v0", "ipf_env/IPFPushPointFeet-v0")
#: (env, kind) of every shipped controller pinned here (ComanPush-v0's best constant: below)
CASES = [(e, k) for e in ENVS for k in ("best-constant", "learned")] + [("ipf_env/ComanPush-v0", "learned")] + \
    [("ipf_env/ComanVersatile-v0", k) for k in ("best-constant", "learned")] + [("ipf_env/ComanPush-v1", "learned")]
PUSH = {"time": 2.0, "duration": 0.1, "force": [120.0, 60.0, 0.0]}


def make_env(env_id: str, kind: str):
    """The env the controller runs in (with the kwargs it was trained with)."""
    return gym.make(env_id, **controller_env_kwargs(kind, env_id))


def observations(env_id: str, kind: str) -> np.ndarray:
    """Observations of a pushed hand-tuned episode: at rest, before, during and after the push."""
    env = make_env(env_id, kind)
    obs, _ = env.reset(seed=0, options={"pushes": [PUSH]})
    out = [obs]
    for k in range(1, 60):
        obs, _, term, trunc, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        if k in (20, 40, 42, 45, 50):
            out.append(obs)
        if term or trunc:
            break
    return np.array(out, np.float32)


def policy_mean(ctl: PolicyController, obs: np.ndarray) -> np.ndarray:
    """The SB3 policy's Gaussian mean, unclipped."""
    import torch

    with torch.no_grad():
        obs_t, _ = ctl.model.policy.obs_to_tensor(obs)
        return ctl.model.policy.get_distribution(obs_t).distribution.mean.cpu().numpy()


def record(cases=CASES) -> dict:
    out: dict = {}
    for env_id, kind in cases:
        obs = observations(env_id, kind)
        n = make_env(env_id, kind).action_space.shape[0]
        ctl = load_controller(kind, n, env_id)
        entry = {"observations": obs.tolist(), "action": [np.asarray(ctl.act(o), float).tolist() for o in obs]}
        if isinstance(ctl, PolicyController):
            entry["policy_mean"] = policy_mean(ctl, obs).tolist()
            entry["offset"] = None if ctl.offset is None else ctl.offset.tolist()
        out.setdefault(env_id, {})[kind] = entry
    return out


@pytest.fixture(scope="module")
def pinned() -> dict:
    return json.loads(DATA.read_text())


@pytest.mark.parametrize(("env_id", "kind"), CASES)
def test_shipped_controller_reproduces_its_pinned_actions(pinned, env_id, kind):
    entry = pinned[env_id][kind]
    obs = np.array(entry["observations"], np.float32)
    n = make_env(env_id, kind).action_space.shape[0]
    ctl = load_controller(kind, n, env_id)
    got = np.array([ctl.act(o) for o in obs], float)
    np.testing.assert_allclose(got, entry["action"], atol=1e-6)
    if kind == "learned":
        np.testing.assert_allclose(policy_mean(ctl, obs), entry["policy_mean"], atol=1e-5)
        mean = np.array(entry["policy_mean"])
        assert np.ptp(mean, axis=0).max() > 1e-3  # the pinned observations do move the policy


def test_point_feet_learned_policy_is_residual_around_its_offset(pinned):
    """The shipped point-feet policy loads its offset.json and acts clip(offset + mean, -1, 1)."""
    env_id = "ipf_env/IPFPushPointFeet-v0"
    offset_file = shipped(env_id, "learned").with_name("offset.json")
    offset = np.array(json.loads(offset_file.read_text())["offset"])
    entry = pinned[env_id]["learned"]
    assert entry["offset"] == pytest.approx(offset.tolist())
    ctl = load_controller("learned", offset.size, env_id)
    assert isinstance(ctl, PolicyController) and np.allclose(ctl.offset, offset)
    expected = np.clip(offset + np.clip(np.array(entry["policy_mean"]), -1.0, 1.0), -1.0, 1.0)
    np.testing.assert_allclose(entry["action"], expected, atol=1e-6)


if __name__ == "__main__":
    # ``python -m tests.tuning.test_shipped_policies [ENV_ID ...]``: record all, or only those envs' entries
    import sys

    DATA.parent.mkdir(exist_ok=True)
    only = sys.argv[1:]
    data = json.loads(DATA.read_text()) if only and DATA.exists() else {}
    for env_id, entries in record([c for c in CASES if not only or c[0] in only]).items():
        data.setdefault(env_id, {}).update(entries)
    DATA.write_text(json.dumps(data, indent=1))
    print(f"wrote {DATA}")


def test_shipped_coman_best_constant_loads_and_acts_its_vector():
    """``--controller best-constant`` on ComanPush-v0 is the shipped CMA-ES vector (one per strategy
    group, inside the action box), whatever the observation, and says which env it was found on."""
    env_id = "ipf_env/ComanPush-v0"
    data = json.loads(shipped(env_id, "best-constant").read_text())
    assert data["env"] == env_id and data["groups"] == ["com", "height", "hip", "stepping", "ankle"]
    vec = np.array(data["action"])
    assert vec.shape == (5,) and np.all(np.abs(vec) <= 1.0)
    ctl = load_controller("best-constant", 5, env_id)
    rng = np.random.default_rng(0)
    for _ in range(3):
        np.testing.assert_allclose(ctl.act(rng.normal(size=25).astype(np.float32)), vec, atol=1e-7)
