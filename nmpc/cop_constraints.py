"""The soft CoP constraints of eq. 9, 17-18: bilinear functions of the decision vector.

Each of the ``4 N_h`` constraints (interval, axis, side) is kept ``<= 0``::

    s [ L(X) B(X) - C(X) E(X) + F(X) ] <= 0,
    L = c_a - d_a - (p_bound + xi),  B = g + cdd_z,  C = c_z - d_z,  E = cdd_a,
    F = -I_y thdd_p / m (x axis) or +I_x thdd_r / m (y axis),

with ``s = +1`` for the upper bound and ``-1`` for the lower one (eq. 17 divided by ``m``);
``L, B, C, E, F`` are affine in X. The SQP linearises them at each iterate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CopConstraints:
    """The 4 N_h bilinear CoP constraints ``q(X) <= 0`` (see module docstring)."""

    LA: np.ndarray
    l0: np.ndarray
    BA: np.ndarray
    b0: np.ndarray
    CA: np.ndarray
    c0: np.ndarray
    EA: np.ndarray
    FA: np.ndarray
    sign: np.ndarray

    def values(self, X: np.ndarray) -> np.ndarray:
        """q(X), shape (4 N_h,)."""
        L = self.LA @ X + self.l0
        B = self.BA @ X + self.b0
        C = self.CA @ X + self.c0
        E = self.EA @ X
        return self.sign * (L * B - C * E + self.FA @ X)

    def values_and_jacobian(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q(X) and its Jacobian dq/dX, shape (4 N_h, N_t)."""
        L = self.LA @ X + self.l0
        B = self.BA @ X + self.b0
        C = self.CA @ X + self.c0
        E = self.EA @ X
        q = self.sign * (L * B - C * E + self.FA @ X)
        J = B[:, None] * self.LA + L[:, None] * self.BA - E[:, None] * self.CA - C[:, None] * self.EA + self.FA
        return q, self.sign[:, None] * J

    def quadratic_form(self, row: int) -> tuple[np.ndarray, np.ndarray, float]:
        """``(V, v, sigma)`` with ``q_row(X) = X^T V X + v^T X + sigma`` (eq. 13, V symmetric)."""
        s = self.sign[row]
        la, ba, ca, ea, fa = self.LA[row], self.BA[row], self.CA[row], self.EA[row], self.FA[row]
        M = np.outer(la, ba) - np.outer(ca, ea)
        V = s * 0.5 * (M + M.T)
        v = s * (self.b0[row] * la + self.l0[row] * ba - self.c0[row] * ea + fa)
        sigma = s * self.l0[row] * self.b0[row]
        return V, v, float(sigma)
