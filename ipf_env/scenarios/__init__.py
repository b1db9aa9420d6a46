"""Running scenarios: the runner for either plant, the CLI, the plots (above both plants).

``python -m ipf_env.scenarios NAME|FILE --out DIR`` (see :mod:`ipf_env.scenarios.cli`). The
scenario file format itself is :mod:`ipf_env.core.scenario`.
"""

__all__ = ["runner", "cli", "plotting"]
