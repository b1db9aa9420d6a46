"""The base below both plants: the scenario file format and the options it holds, pushes, the
step clock, the simulation protocol, results and summaries. Imports neither MuJoCo nor Numba."""

__all__ = ["plant_config", "protocol", "pushes", "results", "scenario", "step_clock", "summary", "tracking_config"]
