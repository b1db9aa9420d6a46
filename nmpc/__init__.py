"""NMPC of Ding et al. (ICRA 2021) on the nonlinear Inverted Pendulum plus Flywheel model."""

from .config import WEIGHT_NAMES, NMPCConfig, Weights, load_nmpc_config
from .controller import NMPC
from .exceptions import ConfigError, InvalidStateError, NMPCError
from .gait import GaitConfig, GaitState
from .model import IPFState
from .plan import Plan

__all__ = [
    "NMPC", "NMPCConfig", "Weights", "WEIGHT_NAMES", "load_nmpc_config", "GaitConfig", "GaitState",
    "IPFState", "Plan", "ConfigError", "InvalidStateError", "NMPCError",
]
__version__ = "0.7.0"
