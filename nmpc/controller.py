"""The NMPC as a stateful controller: warm start, structure caching, fallback on failure."""

from __future__ import annotations

import dataclasses
import math
import time as _time

import numpy as np

from .compiled import plan_arrays
from .config import NMPCConfig
from .cost import cost_hessian
from .exceptions import ConfigError, InvalidStateError
from .gait import (
    GaitConfig,
    GaitState,
    dcm_offset_bounds_next,
    dcm_offset_bounds_x,
    dcm_offset_bounds_y,
    gait_state,
    n_future_footholds,
)
from .model import IPFState
from .mpc_problem import DecisionLayout, MPCProblem, ProblemStructure, build_problem, build_structure, weight_vectors
from .mpc_qp import QPBuilder, check_backend
from .plan import Plan
from .prediction import PredictionMatrices
from .references import step_index_of_times
from .sqp import solve_sqp

#: the problem structures of each structural configuration (what build_structure reads: horizon,
#: model, limits, CoP, strategies, step duration), shared by the controllers of one process: a
#: structure is state- and weight-independent, so a sweep's episodes build each one once. Keyed
#: per configuration by (exact time remaining, side); the configurations least recently used
#: beyond _MAX_SHARED_CONFIGS are dropped.
_SHARED_STRUCTURES: dict[tuple, dict[tuple[float, int], ProblemStructure]] = {}
_MAX_SHARED_CONFIGS = 4
# per configuration (about 0.22 MB each): a table that grows past it starts again. Fixed timing
# meets one remaining time per replan of a step and side; adaptive timing meets hundreds of
# distinct remaining times, so the bound keeps the shared part under about 60 MB per
# configuration (what a controller keeps for itself is its own cache)
_MAX_SHARED_STRUCTURES = 256


def _shared_structures(config: NMPCConfig, gait: GaitConfig) -> dict[tuple, ProblemStructure]:
    key = (config.horizon, config.model, config.limits, config.cop, config.strategies, gait.step_duration)
    table = _SHARED_STRUCTURES.pop(key, None)
    if table is None:
        table = {}
        while len(_SHARED_STRUCTURES) >= _MAX_SHARED_CONFIGS:
            _SHARED_STRUCTURES.pop(next(iter(_SHARED_STRUCTURES)), None)
    _SHARED_STRUCTURES[key] = table  # most recently used last
    return table


class NMPC:
    """The paper's NMPC on the nonlinear IPF model.

    Args:
        config: validated NMPC configuration (weights, limits, SQP settings).
        gait: the walking task (step duration, length, width, terrain heights).
        replan_period: time between two solves, s (bounds the change of the landing point
            and the warm-start shift); at most ``config.horizon.dt``.

    ``solve(state, gait_state, t)`` never raises on a failed QP: the plan reports it, and
    when the first QP of a solve fails the previous plan shifted in time is returned with
    ``fallback=True``. Failures are counted in :attr:`qp_failures`.
    """

    def __init__(self, config: NMPCConfig, gait: GaitConfig, replan_period: float | None = None) -> None:
        self.config = config
        self.gait = gait
        dt = config.horizon.dt
        self.replan_period = dt if replan_period is None else float(replan_period)
        if not (0.0 < self.replan_period <= dt + 1e-12):
            raise ConfigError(f"replan_period = {replan_period} s must be in (0, horizon.dt = {dt}] s")
        if gait.step_duration > config.horizon.duration + 1e-12:
            raise ConfigError(
                f"gait.step_duration = {gait.step_duration} s exceeds the horizon "
                f"N_h dt = {config.horizon.duration} s; the DCM constraint needs the step end inside it"
            )
        self.backend = check_backend(config.sqp.backend)
        lim, omega, T = config.limits, config.model.omega, gait.step_duration  # margins leave a bound?
        dcm_offset_bounds_x(lim.step_x.as_tuple(), omega, T, lim.dcm_margin_x)
        dcm_offset_bounds_y(lim.step_y_later.as_tuple(), omega, T, 1, lim.dcm_margin_y)
        self._check_next_durations(config)
        self.n_f = n_future_footholds(config.horizon.duration, gait.step_duration)
        self.layout = DecisionLayout(config.horizon.n_samples, self.n_f)
        self.pred = PredictionMatrices.build(dt, config.horizon.n_samples)
        self.H = cost_hessian(config, self.layout, self.pred)
        self._vectors = weight_vectors(config)  # what build_problem reads of the weights, with H
        # per (time remaining in us, side, next step's duration in us or None): the structure, its QP builder and the weight set it was
        # built for (set_weights starts a new one; builders of older sets are rebuilt when used)
        self._structures: dict[tuple[int, ...], tuple[ProblemStructure, QPBuilder | None, int]] = {}
        self._shared = _shared_structures(config, gait)  # the structures alone, across controllers
        self._weight_set = 0
        self._scaled: dict = {}  # the current weight set's scalings, shared by its builders (mpc_qp)
        self.previous: Plan | None = None
        self.qp_failures = 0
        self.fallbacks = 0
        self.n_solves = 0
        self.candidate_solves = 0

    # ------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the previous plan, the counters and the structures met so far: a reset controller
        plans as a new one does, bit for bit. (Its cache is keyed to the microsecond, and two remaining
        times that round to the same one, 0.35 and 0.35000000000000003, would share the structure of
        whichever came first: kept across a reset, an env's episodes would depend on the episodes
        before them, and a sweep's results on how its episodes fell to the worker processes. The
        structures themselves stay in the process-wide cache, keyed by the exact time.)"""
        self._structures.clear()
        self.previous = None
        self.qp_failures = 0
        self.fallbacks = 0
        self.n_solves = 0
        self.candidate_solves = 0

    def set_weights(self, weights) -> None:
        """Replace the cost weights (e.g. a scheduled log-weight adjustment) keeping the warm start.
        The same weights again keep the QP builders too (an env's reset applies its base weights)."""
        if weights == self.config.weights:
            return
        self.config = self.config.with_weights(weights)
        self.H = cost_hessian(self.config, self.layout, self.pred)
        self._vectors = weight_vectors(self.config)
        # the QP builders depend on H: rebuilt lazily, for the structures actually used
        self._weight_set += 1
        self._scaled = {}

    def set_timing(self, **changes: object) -> None:
        """Replace step-timing settings (``TimingConfig`` fields, validated), e.g. a scheduled
        trigger or longest step; the warm start and the QP structures are kept (they do not
        depend on them)."""
        config = self.config.with_timing(**changes)
        self._check_next_durations(config)
        self.config = config

    def _check_next_durations(self, config: NMPCConfig) -> None:
        """The DCM-offset bounds before each of ``timing.next_durations`` leave an offset with the
        margins (a ConfigError naming the margin otherwise), at construction, not in a solve."""
        lim, omega, T = config.limits, config.model.omega, self.gait.step_duration
        for d in config.timing.next_durations:
            dcm_offset_bounds_next(lim.step_x.as_tuple(), lim.step_y_later.as_tuple(), omega, T, d, 1,
                                   lim.dcm_margin_x, lim.dcm_margin_y)

    def _fits(self, t_rem: float, next_duration: float | None) -> bool:
        """Whether the steps of (t_rem, next duration) put no more footholds in the horizon than N_f."""
        if next_duration is None:
            return True
        H = self.config.horizon.duration
        return int(step_index_of_times(np.array([H]), t_rem, self.gait.step_duration, next_duration)[0]) <= self.n_f

    def gait_state(self, time_in_gait: float, support: np.ndarray, step_index: int | None = None,
                   time_remaining: float | None = None, elapsed: float | None = None) -> GaitState:
        """The gait state for this controller's horizon (helper for simulations)."""
        return gait_state(self.gait, time_in_gait, support, self.n_f, self.config.model.com_height, step_index,
                          time_remaining, elapsed)

    def candidate_remaining_times(self, gs: GaitState) -> list[float]:
        """Remaining durations of the current step tried besides ``gs.time_remaining`` (adaptive
        timing): ``timing.candidates`` values spread evenly over the allowed range and rounded to
        the replan grid. Allowed: the step's total duration ``elapsed + t_rem`` within
        ``[min_duration, max_duration]``, its end no earlier than the next replan and inside the
        horizon."""
        tc, r = self.config.timing, self.replan_period
        lo = max(tc.min_duration - gs.elapsed, r)
        if gs.min_time_remaining is not None:  # the plant's swing cannot land sooner
            lo = max(lo, gs.min_time_remaining)
        hi = min(tc.max_duration - gs.elapsed, self.config.horizon.duration)
        if hi < lo - 1e-9:
            return []
        values = np.linspace(lo, hi, tc.candidates)
        # on the grid t_rem + k r of this step, so later replans stay on it (bounded structure cache)
        out = []
        for v in values:
            k = math.floor((v - gs.time_remaining) / r + 0.5)
            c = gs.time_remaining + k * r
            if c < lo - 1e-9:
                c += r
            if c > hi + 1e-9:
                c -= r
            if lo - 1e-9 <= c <= hi + 1e-9 and abs(c - gs.time_remaining) > 1e-9 and all(abs(c - o) > 1e-9 for o in out):
                out.append(round(c, 9))
        return out

    def _structure(self, gs: GaitState) -> tuple[ProblemStructure, QPBuilder]:
        nd = gs.next_duration
        key = (int(round(gs.time_remaining * 1e6)), gs.side, None if nd is None else int(round(nd * 1e6)))
        structure, builder, weight_set = self._structures.get(key, (None, None, -1))
        if structure is None:
            # shared by the exact remaining time (the controller's own cache is keyed to the
            # microsecond: what it builds must not depend on what other controllers built first)
            exact = (gs.time_remaining, gs.side, nd)
            structure = self._shared.get(exact)
            if structure is None:
                if len(self._shared) >= _MAX_SHARED_STRUCTURES:
                    self._shared.clear()
                structure = self._shared[exact] = build_structure(self.config, self.gait, gs.time_remaining,
                                                                  gs.side, self.pred, nd)
        if builder is None or weight_set != self._weight_set:
            builder = QPBuilder(structure, self.H, self.config.sqp.scale, self._scaled)
            self._structures[key] = (structure, builder, self._weight_set)
        return structure, builder

    # ------------------------------------------------------------------------------------
    def _warm_start(self, gs: GaitState, t: float) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Shifted previous plan: (X0, planned footholds for the references, previous landing)."""
        lay = self.layout
        X0 = np.zeros(lay.n_total)
        refs = gs.foothold_refs[: self.n_f]
        X0[lay.foothold(0)] = refs[:, 0]
        X0[lay.foothold(1)] = refs[:, 1]
        X0[lay.foothold(2)] = refs[:, 2]
        prev = self.previous
        if prev is None:
            return X0, None, None
        shift = int(round((t - prev.time) / self.config.horizon.dt))
        idx = np.minimum(np.arange(lay.n_h) + max(shift, 0), lay.n_h - 1)
        X0[: 5 * lay.n_h] = prev.inputs[idx].T.reshape(-1)
        step_shift = gs.step_index - prev.step_index
        footholds = refs.copy()
        if 0 <= step_shift < self.n_f:
            keep = self.n_f - step_shift
            footholds[:keep, :2] = prev.footholds[step_shift:, :2]
        X0[lay.foothold(0)] = footholds[:, 0]
        X0[lay.foothold(1)] = footholds[:, 1]
        X0[lay.slack] = prev.slacks
        landing = footholds[0].copy() if 0 <= step_shift < self.n_f else None
        return X0, footholds, landing

    def solve(self, state: IPFState, gs: GaitState, t: float = 0.0) -> Plan:
        """One NMPC solve from the measured ``state`` at time ``t``.

        With ``timing.adaptive``, when the plan for the given remaining step time needs CoP slack
        beyond ``timing.trigger_slack``, the solve is repeated for the other candidate remaining
        times (:meth:`candidate_remaining_times`, each warm-started from the same previous plan)
        and the plan with the least slack, then the least cost, is returned; its
        ``time_remaining`` is the chosen one. With ``timing.next_durations``, when that plan still
        needs slack and the current step has not been shortened (``elapsed + t_rem >= T``), every
        remaining time is tried again with each next-step duration (``Plan.next_duration``).
        ``solve_time_ms`` covers all of them."""
        timing = self.config.timing
        previous = self.previous
        start = _time.perf_counter()
        if not self._fits(gs.time_remaining, gs.next_duration):  # a planned next step that no longer fits
            gs = dataclasses.replace(gs, next_duration=None)
        plan = self._solve_one(state, gs, t)
        if not timing.adaptive or plan.max_abs_slack <= timing.trigger_slack:
            return plan
        best = plan
        remaining = self.candidate_remaining_times(gs)
        candidates = [(t_rem, gs.next_duration if self._fits(t_rem, gs.next_duration) else None) for t_rem in remaining]
        best = self._best_of(state, gs, t, previous, candidates, best)
        T = self.gait.step_duration
        if timing.next_durations and best.max_abs_slack > timing.trigger_slack and gs.elapsed + gs.time_remaining >= T - 1e-9:
            # still slack: the next step's duration too, with every remaining time (later steps keep T);
            # only from a step of at least T, so that short steps do not plan short steps on and on
            nexts = [None] + [d for d in timing.next_durations if abs(d - T) > 1e-9]
            more = [(t_rem, d) for t_rem in [gs.time_remaining] + remaining for d in nexts
                    if (t_rem, d) != (gs.time_remaining, gs.next_duration) and (t_rem, d) not in candidates
                    and self._fits(t_rem, d)]
            best = self._best_of(state, gs, t, previous, more, best)
            candidates += more
        self.n_solves -= len(candidates)  # one NMPC solve; the candidates are counted apart
        self.candidate_solves += len(candidates)
        best = dataclasses.replace(best, solve_time_ms=(_time.perf_counter() - start) * 1e3)
        self.previous = best
        return best

    def _best_of(self, state: IPFState, gs: GaitState, t: float, previous: Plan | None,
                 candidates: list[tuple[float, float | None]], best: Plan) -> Plan:
        """The plan with the least slack, then the least cost, of ``best`` and the candidates'
        (remaining time, next step's duration), each warm-started from the same previous plan."""
        for t_rem, d in candidates:
            self.previous = previous
            other = self._solve_one(state, dataclasses.replace(gs, time_remaining=t_rem, next_duration=d), t)
            if not other.fallback and (round(other.max_abs_slack, 6), other.cost) < (round(best.max_abs_slack, 6), best.cost):
                best = other
        return best

    def _solve_one(self, state: IPFState, gs: GaitState, t: float) -> Plan:
        if not isinstance(state, IPFState):
            raise InvalidStateError(f"state must be an IPFState, got {type(state).__name__}")
        if not np.isfinite(gs.support).all():
            raise InvalidStateError(f"gait state field 'support' is not finite: {gs.support.tolist()}")
        start = _time.perf_counter()
        if not self.config.strategies.hip:  # no upper-body rotation: the flywheel is at rest
            state = IPFState(state.com, state.com_vel, np.zeros(2), np.zeros(2))
        else:  # a measured angle beyond its bound would make the first angle rows infeasible
            state = self._clip_angles(state, gs.side)
        structure, builder = self._structure(gs)
        X0, footholds, landing = self._warm_start(gs, t)
        if self.gait.terrain and footholds is not None:
            # terrain by position: the height under the foothold as last planned (not under its
            # reference), so that a foothold moved across an edge is planned at the right height
            refs = gs.foothold_refs.copy()
            refs[: self.n_f, 2] = [self.gait.height_at(float(x)) for x in footholds[:, 0]]
            gs = dataclasses.replace(gs, foothold_refs=refs)
            footholds[:, 2] = refs[: self.n_f, 2]
            X0[self.layout.foothold(2)] = refs[: self.n_f, 2]
            if landing is not None:
                landing[2] = refs[0, 2]
        problem = build_problem(self.config, self.gait, structure, self.H, self.pred, state, gs,
                                footholds, landing, self.replan_period, self._vectors)
        sqp = self.config.sqp
        result = solve_sqp(problem, X0, builder, sqp.max_iterations, sqp.tolerance, sqp.termination,
                           self.backend)
        fallback = result.status == "failed" and result.iterations == 0
        X = result.X
        if fallback:
            self.fallbacks += 1
        self.qp_failures += result.failures
        self.n_solves += 1
        elapsed_ms = (_time.perf_counter() - start) * 1e3
        plan = self._make_plan(problem, X, t, result.iterations, result.termination, result.status,
                               result.failures, fallback, elapsed_ms)
        self.previous = plan
        return plan

    def _clip_angles(self, state: IPFState, side: int) -> IPFState:
        lim = self.config.limits
        roll = lim.roll.as_tuple() if side > 0 else (-lim.roll.high, -lim.roll.low)
        r, p = state.angles.tolist()
        if roll[0] <= r <= roll[1] and lim.pitch.low <= p <= lim.pitch.high:  # (as floats: the usual case, cheaply)
            return state
        lo = np.array([roll[0], lim.pitch.low])
        hi = np.array([roll[1], lim.pitch.high])
        angles = np.clip(state.angles, lo, hi)
        rates = np.where(angles != state.angles, 0.0, state.angle_rates)
        return IPFState(state.com, state.com_vel, angles, rates)

    def _make_plan(self, problem: MPCProblem, X: np.ndarray, t: float, iterations: int, termination: float,
                   status: str, failures: int, fallback: bool, elapsed_ms: float) -> Plan:
        lay = self.layout
        pred = self.pred
        st = problem.structure
        state = problem.state
        m = self.config.model
        ps, pu, vs, vu = st.dcm_rows
        U, pos, vel, footholds, cop_support, cop, dcm, cost = plan_arrays(
            X, state.channels(), lay.n_h, lay.n_f, pred.P_ps, pred.P_pu, pred.P_vs, pred.P_vu, pred.S_ps, pred.S_pu,
            st.e_start, st.E_start, problem.gait_state.support, m.mass, m.gravity, m.inertia_x, m.inertia_y,
            ps, pu, vs, vu, m.omega, problem.H, problem.g)
        if problem.gait_state.cop_offset is not None:  # the plant's CoP: the model's plus the offset
            cop = cop + problem.gait_state.cop_offset
        return Plan(
            time=t, step_index=problem.gait_state.step_index, state=state, X=X, layout=lay,
            dt=self.config.horizon.dt, com_pos=pos[:, :3], com_vel=vel[:, :3], com_acc=U[:, :3],
            angles=pos[:, 3:], angle_acc=U[:, 3:], footholds=footholds, cop=cop, cop_support=cop_support,
            slacks=X[lay.slack].copy(), dcm_offset=dcm, dcm_bounds=problem.dcm_bounds,
            com_ref=problem.com_ref, foothold_refs=problem.foothold_refs,
            time_remaining=problem.gait_state.time_remaining, next_duration=problem.gait_state.next_duration,
            sqp_iterations=iterations,
            termination=termination, qp_status=status, qp_failures=failures, fallback=fallback,
            solve_time_ms=elapsed_ms, cost=float(cost),
        )
