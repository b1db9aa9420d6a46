"""Reference trajectories of Sec. III-C (eq. 6-8).

* body angles: 0;
* CoM height (eq. 6): ``c_z_ref = h_c_ref + d_z_ref`` of the step under each sample;
* horizontal CoM (eq. 7-8): on each step the LIP two-point boundary solution about that
  step's support, from the current CoM (current step) or the midpoint of the previous and
  present support (future steps) to the midpoint of the present and next support at the
  step's end.
"""

from __future__ import annotations

import numpy as np

from .compiled import com_reference_xy


def step_index_of_times(times: np.ndarray, time_remaining: float, step_duration: float,
                        next_duration: float | None = None) -> np.ndarray:
    """Index of the step containing each time (0 = current step, j = j-th future foothold).

    A time exactly on a boundary belongs to the step that starts there. The step after the
    current one lasts ``next_duration`` (None: ``step_duration``, as every later step).
    """
    times = np.asarray(times, dtype=float)
    after = times >= time_remaining - 1e-9
    if next_duration is None:
        j = np.floor((times - time_remaining) / step_duration + 1e-9).astype(int) + 1
        return np.where(after, j, 0)
    second = times >= time_remaining + next_duration - 1e-9
    j = np.floor((times - time_remaining - next_duration) / step_duration + 1e-9).astype(int) + 2
    return np.where(second, j, np.where(after, 1, 0))


def lip_boundary_reference(start: np.ndarray, end: np.ndarray, support: np.ndarray, duration: np.ndarray,
                           omega: float, t: np.ndarray) -> np.ndarray:
    """LIP position ``t`` after a segment start, with fixed start and end positions (eq. 7).

    ``x(t) - d = A cosh(omega t) + B sinh(omega t)`` with ``A = x_s - d`` and ``B`` chosen
    so that ``x(duration) = x_e``. Arrays broadcast; a zero-length segment returns ``end``.
    """
    A = start - support
    sh_d = np.sinh(omega * duration)
    safe = sh_d > 1e-9
    B = np.where(safe, (end - support - A * np.cosh(omega * duration)) / np.where(safe, sh_d, 1.0), 0.0)
    x = support + A * np.cosh(omega * t) + B * np.sinh(omega * t)
    return np.where(safe, x, end)


class ComReference:
    """Eq. 7-8 at fixed sample times and steps (one per problem structure): the parts that
    depend only on the timing (segment of each sample, its hyperbolic terms) computed once.

    ``footholds_xy`` of :meth:`__call__` holds the footholds 1 .. N_f + 1 (the last one only
    closes the last segment), e.g. from the previous plan, with reference footholds beyond it.
    """

    def __init__(self, sample_times: np.ndarray, steps: np.ndarray, time_remaining: float, step_duration: float,
                 omega: float, next_duration: float | None = None) -> None:
        steps = np.asarray(steps)
        self.steps = steps
        self._next = steps + 1  # clipped to the supports given, per call
        self._prev = np.maximum(steps - 1, 0)
        self._current = (steps == 0)[:, None]
        if next_duration is None:
            seg_start = np.where(steps == 0, 0.0, time_remaining + (steps - 1) * step_duration)
            duration = np.where(steps == 0, time_remaining, step_duration)[:, None]
        else:  # the step after the current one lasts next_duration
            seg_start = np.where(steps == 0, 0.0, np.where(steps == 1, time_remaining,
                                                           time_remaining + next_duration + (steps - 2) * step_duration))
            duration = np.where(steps == 0, time_remaining, np.where(steps == 1, next_duration, step_duration))[:, None]
        t = (np.asarray(sample_times, dtype=float) - seg_start)[:, None]
        self._hyperbolic = (np.cosh(omega * duration), np.sinh(omega * duration), np.cosh(omega * t),
                            np.sinh(omega * t))

    def __call__(self, com_xy: np.ndarray, support_xy: np.ndarray, footholds_xy: np.ndarray) -> np.ndarray:
        """The reference at the sample times, shape (n, 2)."""
        return com_reference_xy(np.asarray(com_xy, dtype=float), np.asarray(support_xy, dtype=float),
                                np.ascontiguousarray(footholds_xy, dtype=float), self.steps, self._current, self._prev,
                                self._next, *self._hyperbolic)


def horizontal_com_reference(com_xy: np.ndarray, support_xy: np.ndarray, footholds_xy: np.ndarray,
                             sample_times: np.ndarray, steps: np.ndarray, time_remaining: float,
                             step_duration: float, omega: float) -> np.ndarray:
    """Eq. 7-8 evaluated at ``sample_times`` (steps given by ``steps``), shape (n, 2); see
    :class:`ComReference`."""
    return ComReference(sample_times, steps, time_remaining, step_duration, omega)(com_xy, support_xy, footholds_xy)
