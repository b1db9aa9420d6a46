"""The interleaved speed benchmark's bookkeeping (not its speed)."""

import pytest

from benchmarks.env_speed import Runner, measure


@pytest.fixture(scope="module")
def runner():
    r = Runner("ipf_env/IPFPush-v0")
    yield r
    r.close()


def test_run_counts_steps_and_simulated_time(runner):
    wall, simulated, n = runner.run(7)
    assert n == 7 and wall > 0.0
    assert simulated == pytest.approx(7 * runner.env.unwrapped.dt)  # no reset within 7 steps of 6 s episodes


def test_run_for_a_wall_time_stops_after_it(runner):
    wall, simulated, n = runner.run(seconds=0.05)
    assert wall >= 0.05 and n >= 1
    assert simulated >= n * runner.env.unwrapped.dt - 1e-12  # a reset may add the physics it simulates


def test_run_takes_steps_or_seconds(runner):
    with pytest.raises(ValueError, match="steps or seconds"):
        runner.run()
    with pytest.raises(ValueError, match="steps or seconds"):
        runner.run(3, seconds=0.1)


def test_measure_interleaves_rounds_with_the_reference(runner):
    reference = Runner("ipf_env/IPFPush-v0", seed=1, zero_action=True)
    try:
        row = measure(runner, reference, steps=6, rounds=3, warmup=1)
    finally:
        reference.close()
    assert row["rounds"] == 3 and row["actions"] == "random"
    lo, hi = row["ratio_range"]
    assert 0.0 < lo <= row["ratio_to_humanoid_v5"] <= hi
