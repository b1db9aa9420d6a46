"""NMPC of Ding et al. (ICRA 2021) on the nonlinear Inverted Pendulum plus Flywheel model.

The names below load on first use (PEP 562), so that ``nmpc.config`` and ``nmpc.gait`` import
without the controller's compiled kernels (Numba).
"""

from importlib import import_module

#: Public name -> the module that defines it.
_EXPORTS = {
    "NMPC": "controller", "NMPCConfig": "config", "Weights": "config", "WEIGHT_NAMES": "config",
    "load_nmpc_config": "config", "GaitConfig": "gait", "GaitState": "gait", "IPFState": "model", "Plan": "plan",
    "ConfigError": "exceptions", "InvalidStateError": "exceptions", "NMPCError": "exceptions",
}

__all__ = list(_EXPORTS)
__version__ = "0.8.0"


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(import_module(f"{__name__}.{_EXPORTS[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
