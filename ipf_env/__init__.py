"""Simulations of the NMPC: reduced IPF plant, MuJoCo COMAN, scenarios, Gymnasium envs."""

import os

# Headless rendering by default (before anything imports mujoco): EGL when there is no display.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"
# OpenBLAS's idle threads sleep at once instead of spinning for about 0.1 s (set before anything
# imports NumPy): spinning threads take the cores from the processes beside them (docs/speed.md).
# The number of BLAS threads is left as it is: results depend on it at the rounding level.
os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")

from gymnasium.envs.registration import register, registry  # noqa: E402

from ipf_env.core.pushes import Push  # noqa: E402
from ipf_env.core.scenario import Scenario, load_scenario  # noqa: E402

__all__ = ["Push", "Scenario", "load_scenario", "ENV_IDS"]
__version__ = "0.8.0"

#: Registered environment ids (episodes of episode_duration, 6 s: 120 steps at the default 20 Hz replanning).
ENV_IDS = {
    "ipf_env/IPFPush-v0": ("ipf_env.envs.push_recovery:IPFPushEnv", {}),
    # point feet need larger weight changes (the shipped schedulers use 10^[-2, 2])
    "ipf_env/IPFPushPointFeet-v0": ("ipf_env.envs.push_recovery:IPFPushEnv", {"feet": "point", "log_range": 2.0}),
    "ipf_env/ComanPush-v0": ("ipf_env.envs.push_recovery:ComanPushEnv", {}),
    # steps that land: the swing re-planned, touchdown by contact, the support where the foot is
    "ipf_env/ComanPush-v1": ("ipf_env.envs.push_recovery:ComanPushEnvV1", {}),
    # ComanPush-v1 under randomised conditions the controller is not told of, 1-2 pushes
    "ipf_env/ComanVersatile-v0": ("ipf_env.envs.push_recovery:ComanVersatileEnv", {}),
}
for _id, (_entry, _kwargs) in ENV_IDS.items():
    if _id not in registry:
        # no TimeLimit: the env truncates its episodes itself after episode_duration, whatever the
        # replan period (a registered max_episode_steps of 120 ended a 0.025 s replan's episodes at
        # 3 s and an episode_duration of 9 s at 6 s, without a word)
        register(id=_id, entry_point=_entry, kwargs=_kwargs)
