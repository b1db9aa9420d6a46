"""Scenarios: the file format, the runner for either plant, the CLI, results and plots.

``python -m ipf_env.scenarios NAME|FILE --out DIR`` (see :mod:`ipf_env.scenarios.cli`).
"""

__all__ = ["config", "pushes", "runner", "cli", "results", "summary", "plotting"]
