"""The nonlinear Inverted Pendulum plus Flywheel (IPF) model (eq. 1).

.. math::

    p_x = c_x - \\frac{c_z - d_z}{g + \\ddot c_z} \\ddot c_x - \\frac{I_y \\ddot\\theta_p}{m (g + \\ddot c_z)}

    p_y = c_y - \\frac{c_z - d_z}{g + \\ddot c_z} \\ddot c_y + \\frac{I_x \\ddot\\theta_r}{m (g + \\ddot c_z)}

and its inverse: the horizontal CoM acceleration produced by a given CoP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .exceptions import InvalidStateError

_FIELDS = ("com", "com_vel", "angles", "angle_rates")
_SHAPES = ((3,), (3,), (2,), (2,))


@dataclass(frozen=True)
class IPFState:
    """Measured state of the IPF: CoM position/velocity, body angles/rates (world frame).

    Attributes:
        com: CoM position [c_x, c_y, c_z], m.
        com_vel: CoM velocity, m/s.
        angles: body angles [theta_r, theta_p], rad.
        angle_rates: body angular rates, rad/s.
    """

    com: np.ndarray
    com_vel: np.ndarray
    angles: np.ndarray
    angle_rates: np.ndarray

    def __post_init__(self) -> None:
        values = [np.asarray(getattr(self, name), dtype=float) for name in _FIELDS]
        # plain Python on the 10 numbers: a control loop builds several states per tick, and NumPy's
        # isfinite().all() costs more than the rest of this check
        if (tuple(v.shape for v in values) != _SHAPES
                or not all(map(math.isfinite, values[0].tolist() + values[1].tolist() + values[2].tolist()
                                + values[3].tolist()))):
            for name, size, value in zip(_FIELDS, (3, 3, 2, 2), values):
                if value.shape != (size,):
                    raise InvalidStateError(f"state field {name!r} has shape {value.shape}, expected ({size},)")
                if not np.isfinite(value).all():
                    raise InvalidStateError(f"state field {name!r} is not finite: {value.tolist()}")
        for name, value in zip(_FIELDS, values):
            object.__setattr__(self, name, value)

    def channels(self) -> np.ndarray:
        """(2, 5): positions and velocities of the channels (c_x, c_y, c_z, theta_r, theta_p)."""
        out = np.empty((2, 5))
        out[0, :3], out[0, 3:] = self.com, self.angles
        out[1, :3], out[1, 3:] = self.com_vel, self.angle_rates
        return out

    def channel(self, index: int) -> np.ndarray:
        """[position, velocity] of channel ``index`` in (c_x, c_y, c_z, theta_r, theta_p)."""
        if index < 3:
            return np.array([self.com[index], self.com_vel[index]])
        return np.array([self.angles[index - 3], self.angle_rates[index - 3]])
