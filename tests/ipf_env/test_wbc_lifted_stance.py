"""``tracking.wbc.lifted_stance``: a stance foot pulled off the ground while the other one touches."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import ipf_env  # noqa: F401


def pulled_stance_foot(mode: str) -> tuple[float, int]:
    """``ComanPush-v1`` at rest in double support; the stance foot is pulled up with 400 N for
    40 ms (MuJoCo's ``xfrc_applied``). The largest distance of its ankle from where it stood over
    the first 0.15 s (before the other foot lifts), and the physics ticks it spends off the ground."""
    env = gym.make("ipf_env/ComanPush-v1", tracking={"wbc": {"lifted_stance": mode}})
    env.reset(seed=0)
    sim = env.unwrapped.sim
    stance = sim.stance_side(sim.step_index)
    body, site = sim._foot_body[stance], sim.ix.ankle_site[stance]
    start = sim.data.site_xpos[site].copy()
    worst, off = 0.0, 0

    def pull(s):
        nonlocal worst, off
        s.data.xfrc_applied[body, 2] = 400.0 if 0.02 <= s.time < 0.06 else 0.0
        worst = max(worst, float(np.linalg.norm(s.data.site_xpos[site] - start)))
        off += not s.stands_on(stance)

    sim.frame_callback = pull
    action = np.zeros(env.action_space.shape, np.float32)
    while sim.time < 0.15 and not sim.fell:
        env.step(action)
    assert sim.step_index == 0 and not sim.fell
    return worst, off


def test_a_lifted_stance_foot_goes_back_to_where_it_stood():
    """``level`` (the default) keeps only the lifted foot's sole level: it drifts off (53 mm,
    measured 2026-12-22); ``pose`` drives its ankle back to where it stood: within half of that,
    and back on the ground sooner."""
    level, level_off = pulled_stance_foot("level")
    pose, pose_off = pulled_stance_foot("pose")
    assert level > 0.04 and level_off > 0
    assert pose < 0.5 * level and pose_off < level_off
