"""What the NMPC solves at one instant: the QCQP of the Appendix (eq. 13).

Decision vector (eq. 5), ``N_t = 5 N_h + 3 N_f + 4``::

    X = [cdd_x(N_h); cdd_y(N_h); cdd_z(N_h); thdd_r(N_h); thdd_p(N_h);
         d_x(N_f); d_y(N_f); d_z(N_f); xi_xl, xi_xu, xi_yl, xi_yu]

Cost (eq. 4) ``0.5 X^T H X + g^T X``; linear constraints ``lo <= A X <= hi``; variable
bounds ``lb <= X <= ub`` (``lb == ub`` pins a variable: the foothold heights, and the slacks
of the hard-CoP variant); and the soft CoP constraints (eq. 9, 17-18), one per interval,
axis and side, each a bilinear function of X kept ``<= 0``:

    s [ L(X) B(X) - C(X) E(X) + F(X) ] <= 0,
    L = c_a - d_a - (p_bound + xi),  B = g + cdd_z,  C = c_z - d_z,  E = cdd_a,
    F = -I_y thdd_p / m (x axis) or +I_x thdd_r / m (y axis),

with ``s = +1`` for the upper bound and ``-1`` for the lower one: eq. 17 divided by ``m``.
**Pairing**: the CoP of interval ``i`` (``i = 0 .. N_h - 1``) uses the CoM position at the
*start* of the interval and the acceleration applied over it, so the first constraint
binds the input applied now; the foothold is the support at that start time.

The parts of the problem that depend only on the timing (time left in the step, side)
are a :class:`ProblemStructure`, cached; each tick only fills in the constant vectors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .compiled import problem_vectors
from .config import NMPCConfig
from .cop_constraints import CopConstraints
from .cost import channel_weights
from .exceptions import ConfigError
from .gait import GaitConfig, GaitState, dcm_offset_bounds_next, dcm_offset_bounds_x, dcm_offset_bounds_y, n_future_footholds
from .layout import ConstraintRows, DecisionLayout
from .model import IPFState
from .prediction import PredictionMatrices
from .references import ComReference, step_index_of_times

#: Names of the slack variables, in the order of the decision vector.
SLACK_NAMES: tuple[str, ...] = ("xi_xl", "xi_xu", "xi_yl", "xi_yu")
#: Magnitude bound for variables the paper leaves unbounded (a numerical safeguard).
_BIG_ACC = 1.0e3  # m/s^2 or rad/s^2
_BIG_POS = 1.0e3  # m
#: CoM height band when the height strategy is disabled, m.
_NO_HEIGHT_BAND = 0.002


@dataclass(frozen=True)
class ProblemStructure:
    """Timing-dependent, state-independent parts of the problem (cached per timing)."""

    layout: DecisionLayout
    time_remaining: float
    side: int
    steps_start: np.ndarray  # step index at the start of each interval
    steps_end: np.ndarray  # step index at the end of each interval
    E_start: np.ndarray  # (N_h, N_f) foothold mapping at interval starts (eq. 15)
    e_start: np.ndarray  # (N_h,) current-support mapping at interval starts
    E_end: np.ndarray
    e_end: np.ndarray
    dcm_rows: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    A_lin: np.ndarray  # (n_lin, N_t)
    lin_state_x: np.ndarray  # (n_lin, 2): state coefficient of each row on its channel
    lin_channel: np.ndarray  # (n_lin,) channel index of that state coefficient (-1: none)
    lin_bounds: np.ndarray  # (n_lin, 2) structural bounds (before state / refs)
    lin_names: tuple[str, ...]
    rows: ConstraintRows  # the blocks of A_lin by name
    cop_X: tuple[np.ndarray, ...]  # LA, BA, CA, EA, FA
    cop_sign: np.ndarray
    acc_lb: np.ndarray  # (N_t,) structural lower bounds
    acc_ub: np.ndarray
    pinned: np.ndarray  # (N_t,) variables fixed at every tick
    # eq. 7-8 at the ends of the intervals, per exact (time remaining, step duration, omega, dt)
    com_reference: dict[tuple, ComReference]
    next_duration: float | None = None  # the next step's duration when it is not T
    # the state term of each linear row (lin_state_x against its channel), as a gather
    lin_has_state: np.ndarray = field(init=False)
    lin_state_channel: np.ndarray = field(init=False)
    height_rows: np.ndarray = field(init=False)  # the height band's rows, as indices
    # what consumers derive from the structure alone (e.g. the QP builders' index), by name
    cache: dict = field(init=False, default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "lin_has_state", self.lin_channel >= 0)
        object.__setattr__(self, "lin_state_channel", np.maximum(self.lin_channel, 0))
        object.__setattr__(self, "height_rows", np.arange(self.rows["height"].start, self.rows["height"].stop))


def build_structure(config: NMPCConfig, gait: GaitConfig, time_remaining: float, side: int,
                    pred: PredictionMatrices, next_duration: float | None = None) -> ProblemStructure:
    """Assemble the cached structure for one (time remaining, side) pair (and the next step's
    duration, when it is not T: ``timing.next_durations``)."""
    n_h, dt = config.horizon.n_samples, config.horizon.dt
    n_f = n_future_footholds(config.horizon.duration, gait.step_duration)
    lay = DecisionLayout(n_h, n_f)
    n_t = lay.n_total
    T = gait.step_duration
    m, I_x, I_y = config.model.mass, config.model.inertia_x, config.model.inertia_y
    omega = config.model.omega

    t_start = np.arange(n_h) * dt
    t_end = t_start + dt
    steps_start = step_index_of_times(t_start, time_remaining, T, next_duration)
    steps_end = step_index_of_times(t_end, time_remaining, T, next_duration)
    if steps_end.max() > n_f:
        raise ConfigError(f"a next step of {next_duration} s puts {int(steps_end.max())} footholds in the "
                          f"horizon, more than the {n_f} of T = {T} s: timing.next_durations must be longer")

    def mapping(steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        E = np.zeros((n_h, n_f))
        rows = np.nonzero(steps > 0)[0]
        E[rows, np.minimum(steps[rows], n_f) - 1] = 1.0
        return E, (steps == 0).astype(float)

    E_start, e_start = mapping(steps_start)
    E_end, e_end = mapping(steps_end)
    sides_end = side * np.where(steps_end % 2 == 0, 1, -1)
    sides_start = side * np.where(steps_start % 2 == 0, 1, -1)

    # ---- linear constraints lo <= A X + (state term) <= hi --------------------------------
    rows: list[np.ndarray] = []
    state_x: list[np.ndarray] = []
    channel: list[int] = []
    bounds: list[tuple[float, float]] = []
    names: list[str] = []
    lim = config.limits

    def add(row: np.ndarray, sx: np.ndarray | None, ch: int, lo: float, hi: float, name: str) -> None:
        rows.append(row)
        state_x.append(np.zeros(2) if sx is None else sx)
        channel.append(ch)
        bounds.append((lo, hi))
        names.append(name)

    band = lim.com_height_band if config.strategies.height else _NO_HEIGHT_BAND
    for i in range(n_h):  # CoM height band around its reference (bounds added per tick)
        r = np.zeros(n_t)
        r[lay.acc(2)] = pred.P_pu[i]
        add(r, pred.P_ps[i], 2, -band, band, f"height[{i}]")
    # Body angles at the end *and the middle* of every interval: with accelerations of up to
    # tau / I ~ 250 rad/s^2 the angle can overshoot a bound between two samples by several
    # degrees; the midpoint rows catch most of it.
    t_mid = t_start + 0.5 * dt
    sides_mid = side * np.where(step_index_of_times(t_mid, time_remaining, T, next_duration) % 2 == 0, 1, -1)
    angle_rows = [(pred.P_ps[i], pred.P_pu[i], sides_end[i], f"[{i}]") for i in range(n_h)]
    angle_rows += [(*pred.rows_at_time(t_mid[i])[:2], sides_mid[i], f"[{i}.5]") for i in range(n_h)]
    for ps_i, pu_i, side_i, tag in angle_rows:  # body roll, mirrored on a right stance
        r = np.zeros(n_t)
        r[lay.acc(3)] = pu_i
        lo, hi = lim.roll.as_tuple() if side_i > 0 else (-lim.roll.high, -lim.roll.low)
        add(r, ps_i, 3, lo, hi, f"roll{tag}")
    for ps_i, pu_i, _, tag in angle_rows:
        r = np.zeros(n_t)
        r[lay.acc(4)] = pu_i
        add(r, ps_i, 4, lim.pitch.low, lim.pitch.high, f"pitch{tag}")

    # DCM offset at the end of the current step (eq. 10-11): c + cdot / omega - d_1
    ps, pu, vs, vu = pred.rows_at_time(time_remaining)
    step_x = lim.step_x.as_tuple()
    if next_duration is None:
        bx = dcm_offset_bounds_x(step_x, omega, T, lim.dcm_margin_x)
        by = dcm_offset_bounds_y(lim.step_y_later.as_tuple(), omega, T, side, lim.dcm_margin_y)
    else:
        bx, by = dcm_offset_bounds_next(step_x, lim.step_y_later.as_tuple(), omega, T, next_duration, side,
                                        lim.dcm_margin_x, lim.dcm_margin_y)
    for axis, b in ((0, bx), (1, by)):
        r = np.zeros(n_t)
        r[lay.acc(axis)] = pu + vu / omega
        r[lay.foothold(axis).start] = -1.0
        add(r, ps + vs / omega, axis, b[0], b[1], f"dcm_{'xy'[axis]}")

    # footholds relative to the previous one (support for the first)
    for j in range(n_f):
        r = np.zeros(n_t)
        r[lay.foothold(0).start + j] = 1.0
        if j > 0:
            r[lay.foothold(0).start + j - 1] = -1.0
        add(r, None, -1, step_x[0], step_x[1], f"step_x[{j}]")
    for j in range(n_f):
        side_prev = side * (1 if j % 2 == 0 else -1)  # stance side of the step before foothold j
        r = np.zeros(n_t)
        r[lay.foothold(1).start + j] = -side_prev
        if j > 0:
            r[lay.foothold(1).start + j - 1] = side_prev
        wy = lim.step_y_first if j == 0 else lim.step_y_later
        add(r, None, -1, wy.low, wy.high, f"step_y[{j}]")

    A_lin = np.array(rows)
    # ---- CoP constraints (eq. 17) -----------------------------------------------------------
    nq = 4 * n_h
    LA = np.zeros((nq, n_t))
    BA = np.zeros((nq, n_t))
    CA = np.zeros((nq, n_t))
    EA = np.zeros((nq, n_t))
    FA = np.zeros((nq, n_t))
    sign = np.zeros(nq)
    slack_index = {"xu": 1, "xl": 0, "yu": 3, "yl": 2}
    samples = np.arange(n_h)
    k = 0
    for axis in (0, 1):
        for upper in (True, False):
            xi = lay.slack.start + slack_index[("x" if axis == 0 else "y") + ("u" if upper else "l")]
            rows_k = slice(k, k + n_h)  # one row per interval i
            LA[rows_k, lay.acc(axis)] = pred.S_pu
            LA[rows_k, lay.foothold(axis)] = -E_start
            LA[rows_k, xi] = -1.0
            BA[k + samples, lay.acc(2).start + samples] = 1.0
            CA[rows_k, lay.acc(2)] = pred.S_pu
            CA[rows_k, lay.foothold(2)] = -E_start
            EA[k + samples, lay.acc(axis).start + samples] = 1.0
            if axis == 0:
                FA[k + samples, lay.acc(4).start + samples] = -I_y / m
            else:
                FA[k + samples, lay.acc(3).start + samples] = I_x / m
            sign[rows_k] = 1.0 if upper else -1.0
            k += n_h

    # ---- structural variable bounds --------------------------------------------------------
    lb = np.full(n_t, -_BIG_POS)
    ub = np.full(n_t, _BIG_POS)
    for c in range(5):
        lb[lay.acc(c)] = -_BIG_ACC
        ub[lay.acc(c)] = _BIG_ACC
    lb[lay.acc(2)] = -config.model.gravity + lim.vertical_acc_margin
    tx = np.where(sides_start > 0, lim.torque_x.low, -lim.torque_x.high) / I_x
    txh = np.where(sides_start > 0, lim.torque_x.high, -lim.torque_x.low) / I_x
    lb[lay.acc(3)], ub[lay.acc(3)] = tx, txh
    lb[lay.acc(4)], ub[lay.acc(4)] = lim.torque_y.low / I_y, lim.torque_y.high / I_y
    smax = config.cop.max_slack if config.cop.soft else 0.0
    lb[lay.slack] = [-smax, 0.0, -smax, 0.0]
    ub[lay.slack] = [0.0, smax, 0.0, smax]
    if not config.strategies.hip:
        lb[lay.acc(3)] = ub[lay.acc(3)] = 0.0
        lb[lay.acc(4)] = ub[lay.acc(4)] = 0.0
    # variables pinned at every tick: structural (lb == ub), foothold heights (terrain), and
    # the horizontal footholds when stepping is disabled (set to their references per tick)
    pinned = lb >= ub
    pinned[lay.foothold(2)] = True
    if not config.strategies.stepping:
        pinned[lay.foothold(0)] = True
        pinned[lay.foothold(1)] = True

    for a in (A_lin, LA, BA, CA, EA, FA, lb, ub, pinned):
        a.setflags(write=False)
    return ProblemStructure(
        layout=lay, time_remaining=time_remaining, side=side,
        steps_start=steps_start, steps_end=steps_end, E_start=E_start, e_start=e_start,
        E_end=E_end, e_end=e_end, dcm_rows=(ps, pu, vs, vu), A_lin=A_lin,
        lin_state_x=np.array(state_x), lin_channel=np.array(channel), lin_bounds=np.array(bounds),
        lin_names=tuple(names), rows=ConstraintRows.from_names(tuple(names)), cop_X=(LA, BA, CA, EA, FA), cop_sign=sign, acc_lb=lb, acc_ub=ub,
        pinned=pinned,
        com_reference={(time_remaining, T, omega, dt, next_duration): ComReference(
            (np.arange(n_h) + 1) * dt, steps_end, time_remaining, T, omega, next_duration)},
        next_duration=next_duration,
    )


@dataclass
class MPCProblem:
    """The QCQP of one NMPC instant (see module docstring)."""

    config: NMPCConfig
    structure: ProblemStructure
    state: IPFState
    gait_state: GaitState
    H: np.ndarray
    g: np.ndarray
    lin_lo: np.ndarray
    lin_hi: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    cop: CopConstraints
    com_ref: np.ndarray  # (N_h, 3) at the end of each interval
    foothold_refs: np.ndarray  # (N_f, 3)
    dcm_bounds: np.ndarray  # (2, 2): [[bx_lo, bx_hi], [by_lo, by_hi]]
    fixed: np.ndarray = field(default=None)  # boolean mask of pinned variables

    def __post_init__(self) -> None:
        if self.fixed is None:
            self.fixed = self.structure.pinned | (self.lb >= self.ub)

    @property
    def layout(self) -> DecisionLayout:
        return self.structure.layout

    @property
    def A_lin(self) -> np.ndarray:
        return self.structure.A_lin

    def cost(self, X: np.ndarray) -> float:
        """Eq. 4 without its constant term."""
        return float(0.5 * X @ self.H @ X + self.g @ X)

    def clip_to_bounds(self, X: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(X, self.lb), self.ub)


def _intersect(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """The intersection of the intervals ``a`` and ``b``; if they do not meet, the point of ``b``
    nearest to ``a`` (``b`` is the interval that must hold)."""
    lo, hi = max(a[0], b[0]), min(a[1], b[1])
    if lo <= hi:
        return lo, hi
    p = b[0] if a[1] < b[0] else b[1]
    return p, p


def weight_vectors(config: NMPCConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`build_problem` reads of the weights and the CoP box as arrays: alpha and beta of
    the five channels, the CoP bounds (low, high) along x and y. A controller computes them with its
    cost Hessian, once per weight set."""
    w, cop = config.weights, config.cop
    return (channel_weights(w, "alpha"), channel_weights(w, "beta"), np.array(cop.x.as_tuple()),
            np.array(cop.y.as_tuple()))


def build_problem(config: NMPCConfig, gait: GaitConfig, structure: ProblemStructure, H: np.ndarray,
                  pred: PredictionMatrices, state: IPFState, gait_state: GaitState,
                  planned_footholds: np.ndarray | None, previous_landing: np.ndarray | None,
                  replan_period: float, vectors: tuple | None = None) -> MPCProblem:
    """Fill in the state- and reference-dependent vectors of the problem.

    Args:
        planned_footholds: footholds 1..N_f of the last plan (shifted to this step), used
            as the far boundaries of the CoM reference (eq. 8); reference footholds if None.
        previous_landing: the landing point planned at the previous tick for the next
            foothold; bounds its change to ``landing_speed * replan_period``.
        vectors: :func:`weight_vectors` of ``config`` (computed here if None).
    """
    lay = structure.layout
    n_h, n_f = lay.n_h, lay.n_f
    w = config.weights
    omega = config.model.omega
    g0 = config.model.gravity
    T = gait.step_duration
    dt = config.horizon.dt
    gs = gait_state
    t_rem = gs.time_remaining
    support = gs.support
    refs = gs.foothold_refs  # (N_f + 1, 3)

    xhat = state.channels()  # (2, 5)

    # ---- references (eq. 6-8) ---------------------------------------------------------------
    boundary_footholds = refs[:, :2].copy()
    if planned_footholds is not None:
        boundary_footholds[:n_f] = planned_footholds[:, :2]
    key = (t_rem, T, omega, dt, structure.next_duration)
    com_reference = structure.com_reference.get(key)
    if com_reference is None:  # a structure serves the times within 1 us of its own: one per exact value
        com_reference = ComReference((np.arange(n_h) + 1) * dt, structure.steps_end, t_rem, T, omega,
                                     structure.next_duration)
        if len(structure.com_reference) < 16:
            structure.com_reference[key] = com_reference
    xy_ref = com_reference(state.com[:2], support[:2], boundary_footholds)
    heights = np.concatenate([[support[2]], refs[:, 2]])
    steps_end = np.minimum(structure.steps_end, n_f + 1)
    z_ref = gs.com_height_refs[steps_end] + heights[steps_end]
    com_ref = np.column_stack([xy_ref, z_ref])
    fh_ref = refs[:n_f]
    rows = structure.rows
    # the cost gradient, the linear rows' bounds (height band around its reference) and the CoP
    # constants of eq. 17, compiled (nmpc/compiled.py: the NumPy expressions, bit for bit)
    alpha, beta, cop_x, cop_y = weight_vectors(config) if vectors is None else vectors  # read only
    g, lo, hi, l0, b0, c0 = problem_vectors(
        xhat, com_ref, pred.P_ps, pred.P_pu, pred.P_vs, pred.P_vu, pred.S_ps, alpha,
        beta, lay.n_total, fh_ref[:, 0].copy(), fh_ref[:, 1].copy(), w.delta_dx, w.delta_dy,
        structure.lin_state_x, structure.lin_has_state, structure.lin_state_channel, structure.lin_bounds,
        structure.height_rows, structure.e_start, support, cop_x, cop_y, g0)
    if gs.cop_offset is not None:
        # the plant's CoP is the model's plus the offset: the bounds hold for both (L = c - d - p_bound
        # of eq. 17 gains the offset, upper and lower rows alike)
        offset = np.asarray(gs.cop_offset, dtype=float)
        if offset.shape != (n_h, 2) or not np.isfinite(offset).all():
            raise ConfigError(f"gait_state.cop_offset must be finite with shape ({n_h}, 2) (N_h, axes), "
                              f"got shape {offset.shape}")
        l0 = l0 + np.concatenate([offset[:, 0], offset[:, 0], offset[:, 1], offset[:, 1]])
    i_sx = rows["step_x"].start
    lo[i_sx] += support[0]  # first foothold relative to the support
    hi[i_sx] += support[0]
    i_sy = rows["step_y"].start
    lo[i_sy] -= gs.side * support[1]
    hi[i_sy] -= gs.side * support[1]

    # ---- variable bounds ---------------------------------------------------------------
    lb = structure.acc_lb.copy()
    ub = structure.acc_ub.copy()
    lb[lay.foothold(2)] = fh_ref[:, 2]
    ub[lay.foothold(2)] = fh_ref[:, 2]
    if not config.strategies.stepping:
        for axis in (0, 1):
            lb[lay.foothold(axis)] = fh_ref[:, axis]
            ub[lay.foothold(axis)] = fh_ref[:, axis]
    elif previous_landing is not None:
        lim = config.limits
        for axis, speed in ((0, lim.landing_speed_x), (1, lim.landing_speed_y)):
            k = lay.foothold(axis).start
            lb[k] = previous_landing[axis] + speed.low * replan_period
            ub[k] = previous_landing[axis] + speed.high * replan_period
    if config.strategies.stepping and config.timing.adaptive and config.timing.swing_speed and gs.swing_foot is not None:
        # the swing foot reaches at most swing_speed * t_rem along each axis (inside the step range)
        lim = config.limits
        reach = config.timing.swing_speed * t_rem
        y_range = sorted(support[1] - gs.side * np.array(lim.step_y_first.as_tuple()))
        ranges = ((support[0] + lim.step_x.low, support[0] + lim.step_x.high), tuple(y_range))
        for axis in (0, 1):
            k = lay.foothold(axis).start
            c = float(gs.swing_foot[axis])
            lo_r, hi_r = _intersect((c - reach, c + reach), ranges[axis])
            lb[k], ub[k] = _intersect((lo_r, hi_r), (lb[k], ub[k]))
    if config.strategies.stepping and gs.landing is not None:
        # the swing foot is committed: the first landing point is where it lands
        for axis in (0, 1):
            k = lay.foothold(axis).start
            lb[k] = ub[k] = float(gs.landing[axis])

    # ---- CoP constraints --------------------------------------------------------------
    LA, BA, CA, EA, FA = structure.cop_X
    cop = CopConstraints(LA, l0, BA, b0, CA, c0, EA, FA, structure.cop_sign)

    dcm_bounds = np.array([structure.lin_bounds[rows["dcm_x"].start], structure.lin_bounds[rows["dcm_y"].start]])
    return MPCProblem(
        config=config, structure=structure, state=state, gait_state=gs, H=H, g=g,
        lin_lo=lo, lin_hi=hi, lb=lb, ub=ub, cop=cop, com_ref=com_ref, foothold_refs=fh_ref,
        dcm_bounds=dcm_bounds,
    )
