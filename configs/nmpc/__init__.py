"""The shipped NMPC configs: Table II (finite_feet, point_feet), adaptive step timing and the ablations. Installed as the data package ``nmpc.configs``."""
