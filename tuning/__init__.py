"""Learned scheduling of the NMPC's cost weights (SB3), baselines and push-recovery sweeps."""

from .controllers import ConstantController, PolicyController, load_controller

__all__ = ["ConstantController", "PolicyController", "load_controller"]
__version__ = "0.5.0"
