"""A box foot in contact on an edge (``tracking.wbc.edge_contact``).

The whole-body QP models a box foot in contact by forces at its four sole corners and holds the
foot still (its 6-D acceleration zero). A foot that touches down on its heel or toe, or rolls
over an edge under a CoP at the sole's border, touches the ground along one edge only, and
``hold`` (the default) keeps it at its tilt. For such a foot the other modes change the problem
that :func:`~ipf_env.coman.qp_pieces.assemble` wrote:

* ``roll``: the foot's rotation is no longer held but driven flat, ``dw = kp e - kd w`` with ``e``
  the rotation that takes the sole's normal to the vertical, and its sole centre ``c`` moves as the
  foot rolls about the touching corners ``p`` (their mean): ``dv = dw x (c - p)``. The contact
  rows keep their layout; only their targets change. The corners in the air keep their forces:
  the QP's moment about the edge is what presses the raised end down;
* ``partial``: as ``roll``, and the corners more than ``tolerance`` above the lowest carry no force
  (their normal force is bounded to 0, and with it, through the friction pyramid, their tangential
  force), as IHMC's partial-foothold handling shrinks the support to the part of the sole in
  contact.

A foot whose sole normal is within ``tilt`` of the vertical is left as it is.
"""

from __future__ import annotations

import numpy as np

__all__ = ["edge_corners", "roll_flat"]


def edge_corners(points: np.ndarray, normal: np.ndarray, tilt: float, tolerance: float) -> np.ndarray | None:
    """For a foot whose sole normal (world, unit) is tilted beyond ``tilt`` (the larger horizontal
    component), the mask of its corners ``points`` (k, 3, world) within ``tolerance`` of the lowest;
    None for a flat foot."""
    if max(abs(float(normal[0])), abs(float(normal[1]))) < tilt:
        return None
    z = points[:, 2]
    return z - z.min() <= tolerance


def roll_flat(lower: np.ndarray, upper: np.ndarray, force_start: int, row: int, touching: np.ndarray,
              points: np.ndarray, centre: np.ndarray, normal: np.ndarray, omega: np.ndarray,
              kp: float, kd: float, unload_raised: bool) -> tuple[np.ndarray, np.ndarray]:
    """Edit one contact foot's part of the QP (see the module docstring) in place; returns the
    accelerations it now asks of the foot: its sole centre's ``dv`` and its angular ``dw``.

    ``lower``, ``upper``: DAQP's bounds (variables first, then rows); ``force_start``: the index of
    the foot's first corner force in x (3 per corner, the normal last); ``row``: the index in
    ``lower`` / ``upper`` of the foot's first contact row (3 translation rows of its sole centre,
    then 3 rotation rows, targets ``-Jdot qd``); ``omega``: the foot's angular velocity (world);
    ``unload_raised``: the corners in the air carry no force (``partial``)."""
    if unload_raised:
        for c in range(len(touching)):
            if not touching[c]:
                upper[force_start + 3 * c + 2] = 0.0
    # the rotation taking the sole normal n to z: axis n x z, angle ~ |n x z| (small tilts)
    e = np.cross(normal, np.array([0.0, 0.0, 1.0]))
    dw = kp * e - kd * omega
    dv = np.cross(dw, centre - points[touching].mean(axis=0))
    for j in range(3):
        lower[row + j] = upper[row + j] = upper[row + j] + dv[j]
        lower[row + 3 + j] = upper[row + 3 + j] = upper[row + 3 + j] + dw[j]
    return dv, dw
