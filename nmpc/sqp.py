"""Sequential Quadratic Programming over the QCQP (Sec. IV-C, eq. 12)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mpc_problem import MPCProblem
from .mpc_qp import QPBuilder, solve_qp


@dataclass(frozen=True)
class SQPResult:
    X: np.ndarray
    iterations: int  # successful QP solves
    termination: float  # eq. 12 value at the last successful iteration (inf if none)
    status: str  # converged | max_iterations | failed
    failures: int
    message: str


def solve_sqp(problem: MPCProblem, X0: np.ndarray, builder: QPBuilder, max_iterations: int,
              tolerance: float, rule: str, backend: str) -> SQPResult:
    """Iterate ``X += dX`` from ``X0`` until eq. 12 holds or ``max_iterations`` QPs ran.

    A failed QP stops the loop and keeps the last iterate (``X0`` if the first failed).
    """
    X = problem.clip_to_bounds(X0)
    term = np.inf
    for k in range(max_iterations):
        z, message = solve_qp(builder.build(problem, X), backend)
        if z is None:
            return SQPResult(X, k, term, "failed", 1, message)
        X, term = builder.step(X, z, rule)
        if term <= tolerance:
            return SQPResult(X, k + 1, term, "converged", 0, "")
    return SQPResult(X, max_iterations, term, "max_iterations", 0, "")
