"""The Hessian of the NMPC's cost (eq. 4), for one weight set."""

from __future__ import annotations

import numpy as np

from .compiled import cost_hessian_blocks
from .config import NMPCConfig
from .layout import DecisionLayout
from .prediction import PredictionMatrices

#: the five channels of eq. 4, in the decision vector's order
CHANNELS = ("cx", "cy", "cz", "theta_r", "theta_p")


def channel_weights(w, kind: str) -> np.ndarray:
    """``alpha``, ``beta`` or ``gamma`` of the five channels (:data:`CHANNELS`)."""
    return np.array([getattr(w, f"{kind}_{c}") for c in CHANNELS])


def cost_hessian(config: NMPCConfig, layout: DecisionLayout, pred: PredictionMatrices) -> np.ndarray:
    """H of eq. 4: per channel ``alpha P_pu^T P_pu + beta P_vu^T P_vu + gamma I``.

    The foothold heights carry no weight in Table II (they are pinned to the terrain) and
    get none here.
    """
    w = config.weights
    channel = np.column_stack([channel_weights(w, k) for k in ("alpha", "beta", "gamma")])
    PtP, VtV = pred.gram
    assert layout.acc(4).stop == layout.foothold(0).start and layout.foothold(1).start == layout.foothold(0).stop
    return cost_hessian_blocks(layout.n_total, layout.n_h, layout.n_f, channel, PtP, VtV,
                               np.array([w.delta_dx, w.delta_dy]), layout.slack.start, w.lambda_xi)
