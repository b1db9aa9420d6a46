"""Learned scheduling of the NMPC's cost weights (SB3), baselines and push-recovery sweeps."""

import os

# OpenBLAS's idle threads sleep at once (see ipf_env/__init__.py), set before NumPy loads
os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")

from .controllers import ConstantController, PolicyController, load_controller  # noqa: E402

__all__ = ["ConstantController", "PolicyController", "load_controller"]
__version__ = "0.8.0"
