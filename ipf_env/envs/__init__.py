"""Gymnasium environments in which the NMPC is the controller and the action rescales its weights.

Registered by ``import ipf_env`` (ids in :data:`ipf_env.ENV_IDS`).
"""

__all__ = ["push_recovery"]
