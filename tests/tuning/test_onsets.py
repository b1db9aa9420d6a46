"""Push onsets by gait phase (``--onset-by step``): a swing that lands earlier runs a faster gait,
and the same time on the gait clock falls at another phase of the step; ``step`` pushes at the
same fraction of the same step."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import ipf_env  # noqa: F401
from nmpc.exceptions import ConfigError
from tuning.cells import sweep_identity
from tuning.controllers import load_controller
from tuning.sweep import SweepSpec, onset_times

ENV = "ipf_env/ComanPush-v1"


def spec(mode: str, **kwargs) -> SweepSpec:
    return SweepSpec(ENV, (0.0,), 8, 2, 1, base_onset=2.0, env_kwargs=tuple(sorted(kwargs.items())), onset_by=mode)


def step_starts(env, until: float) -> list[float]:
    """The times at which the stance switches, seen physics tick by physics tick (not from the step
    records)."""
    sim = env.unwrapped.sim
    env.reset(seed=1, options={"pushes": []})
    starts, index = [sim.gait_start], [sim.step_index]

    def on_tick(s):
        if s.step_index != index[0]:
            starts.append(s.time)
            index[0] = s.step_index

    sim.frame_callback = on_tick
    action = np.zeros(env.action_space.shape, np.float32)
    while sim.time < until:
        env.step(action)
    sim.frame_callback = None
    return starts


@pytest.mark.slow
def test_step_onsets_push_a_faster_gait_at_the_same_phase_of_the_same_step():
    by_config = {}
    for name, kwargs in (("v1", {}), ("early", {"tracking": {"land_early": 0.04}})):
        env = gym.make(ENV, **kwargs)
        controller = load_controller("hand-tuned", env.action_space.shape[0], ENV)
        sim = env.unwrapped.sim
        assert onset_times(env, controller, spec("clock", **kwargs)) == [sim.gait_start + 2.0, sim.gait_start + 2.8]
        onsets = by_config[name] = onset_times(env, controller, spec("step", **kwargs))
        starts = step_starts(env, 3.5)
        # nominal 2.0 s and 2.8 s on the 0.8 s clock: half-way through steps 2 and 3 (the switch is
        # seen at the end of its physics tick)
        for t, k in zip(onsets, (2, 3)):
            assert t == pytest.approx(0.5 * (starts[k] + starts[k + 1]), abs=sim.h + 1e-9)
    # the earlier landing runs a faster gait: by the fourth step its push comes 0.1 s sooner
    assert by_config["early"][1] < by_config["v1"][1] - 0.1


def test_an_unknown_onset_mode_is_refused_and_clock_keeps_the_old_identity():
    env = gym.make(ENV)
    controller = load_controller("hand-tuned", env.action_space.shape[0], ENV)
    with pytest.raises(ConfigError, match="onset_by 'phase'"):
        onset_times(env, controller, spec("phase"))
    # the default leaves the identity of the sweeps stored before the field (they resume)
    assert "onset_by" not in sweep_identity(spec("clock"), "hand-tuned")
    assert sweep_identity(spec("step"), "hand-tuned")["onset_by"] == "step"


def test_compare_names_the_onset_mode_where_the_runs_differ_in_it():
    from tuning.compare import label_runs

    runs = [{"env": ENV, "env_kwargs": {}, "controller": "hand-tuned"},  # written before the field: clock
            {"env": ENV, "env_kwargs": {}, "controller": "hand-tuned", "onset_by": "step"}]
    label_runs(runs)
    assert [r["label"] for r in runs] == ["hand-tuned [onsets by clock]", "hand-tuned [onsets by step]"]
    same = [{"env": ENV, "env_kwargs": {}, "controller": "hand-tuned", "onset_by": "step"}]
    label_runs(same)
    assert same[0]["label"] == "hand-tuned"
