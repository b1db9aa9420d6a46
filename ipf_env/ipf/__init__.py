"""The reduced nonlinear IPF plant (paper Sec. IV-A): the plant, its closed loop, its rendering."""

__all__ = ["plant", "simulation", "render"]
