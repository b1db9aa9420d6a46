"""The per-iteration work of the SQP (building one QP, taking its step), compiled with Numba.

Each kernel performs the same floating-point operations, in the same order, as the NumPy
expression it replaces (written next to it): matrix products through ``np.dot`` (the same BLAS
call as NumPy's ``@`` on these layouts), row norms through NumPy's pairwise summation, so a plan
is bit for bit the one of the NumPy code (``tests/nmpc/test_compiled.py`` checks the kernels
against those expressions; ``benchmarks.scenario_digest`` checks whole runs). What it saves is
the per-call overhead of about forty small NumPy operations per SQP iteration.

"The same BLAS call" holds for the locked versions on this machine: Numba's ``np.dot`` calls
SciPy's bundled OpenBLAS, NumPy's ``@`` NumPy's own; both pick the same routine (gemv, gemm, dot)
for these shapes, and the tests check the results are equal. Another OpenBLAS build or CPU may
round a product differently: then the kernels still compute the same expressions, only no longer
bit for bit. Divisions follow NumPy's rules (``error_model="numpy"``: inf or nan, no exception).

Compiled once per machine (``cache=True``, in ``__pycache__``); everything compiled in ``nmpc``
lives in this one module so that editing any of it invalidates Numba's cache of all of it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

jit = njit(cache=True, error_model="numpy")


@jit
def _block_sum(a: np.ndarray, start: int, n: int) -> float:
    """NumPy's pairwise summation of ``a[start:start + n]`` for ``n <= 128``: eight accumulators."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[start + i]
        return res
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    while i < n - (n % 8):
        k = start + i
        r0 += a[k]
        r1 += a[k + 1]
        r2 += a[k + 2]
        r3 += a[k + 3]
        r4 += a[k + 4]
        r5 += a[k + 5]
        r6 += a[k + 6]
        r7 += a[k + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[start + i]
        i += 1
    return res


@jit
def pairwise_sum(a: np.ndarray, start: int, n: int) -> float:
    """``np.add.reduce(a[start:start + n])`` for a contiguous ``a``, bit for bit: NumPy's pairwise
    summation (blocks of up to 128 entries, halves above: ``n2 = n / 2`` rounded down to a multiple
    of 8). The halving is evaluated with an explicit stack: Numba's cache does not load recursive
    functions reliably."""
    if n <= 128:
        return _block_sum(a, start, n)
    starts = np.empty(128, np.int64)
    lengths = np.empty(128, np.int64)
    expanded = np.zeros(128, np.bool_)
    values = np.empty(128)
    sp, vp = 1, 0
    starts[0], lengths[0], expanded[0] = start, n, False
    while sp > 0:
        sp -= 1
        s, m = starts[sp], lengths[sp]
        if m <= 128:
            values[vp] = _block_sum(a, s, m)
            vp += 1
        elif expanded[sp]:  # both halves done: left below right
            values[vp - 2] = values[vp - 2] + values[vp - 1]
            vp -= 1
        else:
            m2 = m // 2
            m2 -= m2 % 8
            starts[sp], lengths[sp], expanded[sp] = s, m, True
            starts[sp + 1], lengths[sp + 1], expanded[sp + 1] = s + m2, m - m2, False
            starts[sp + 2], lengths[sp + 2], expanded[sp + 2] = s, m2, False
            sp += 3
    return values[0]


@jit
def row_norms(M: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(M, axis=1)`` bit for bit (``sqrt(add.reduce(M * M, axis=1))``)."""
    m, n = M.shape
    out = np.empty(m)
    sq = np.empty(n)
    for i in range(m):
        for j in range(n):
            sq[j] = M[i, j] * M[i, j]
        out[i] = np.sqrt(pairwise_sum(sq, 0, n))
    return out


@jit
def cop_values_and_jacobian(X, LA, l0, BA, b0, CA, c0, EA, FA, sign, cols):
    """:meth:`nmpc.cop_constraints.CopConstraints.values_and_jacobian` with the Jacobian's columns
    ``cols`` only: ``q = s (L B - C E + F X)``, ``J = s (B LA + L BA - E CA - C EA + FA)``."""
    L = np.dot(LA, X) + l0
    B = np.dot(BA, X) + b0
    C = np.dot(CA, X) + c0
    E = np.dot(EA, X)
    F = np.dot(FA, X)
    m = len(l0)
    q = np.empty(m)
    J = np.empty((m, len(cols)))
    for i in range(m):
        q[i] = sign[i] * (L[i] * B[i] - C[i] * E[i] + F[i])
        for jj in range(len(cols)):
            j = cols[jj]
            J[i, jj] = sign[i] * ((((B[i] * LA[i, j] + L[i] * BA[i, j]) - E[i] * CA[i, j]) - C[i] * EA[i, j])
                                  + FA[i, j])
    return q, J


@jit
def build_scaled_qp(X, H, g, A, lb, ub, lin_lo, lin_hi, LA, l0, BA, b0, CA, c0, EA, FA, sign, free, T,
                    lo_idx, hi_idx, lo_norm, hi_norm, lin_norm, G, cop_row0, h):
    """:meth:`nmpc.mpc_qp.QPBuilder.build` (scaled): writes the CoP rows of ``G`` and all of ``h``
    for the iterate ``X``; returns the linear cost ``T^T (H X + g)_free``."""
    q, Jf = cop_values_and_jacobian(X, LA, l0, BA, b0, CA, c0, EA, FA, sign, free)
    full = np.dot(H, X) + g
    grad = np.empty(len(free))
    for k in range(len(free)):
        grad[k] = full[free[k]]
    AX = np.dot(A, X)
    JT = np.dot(Jf, T)
    jn = row_norms(JT)
    for i in range(len(jn)):
        jn[i] = max(jn[i], 1e-300)
        for j in range(JT.shape[1]):
            G[cop_row0 + i, j] = JT[i, j] / jn[i]
    a = 0
    for k in range(len(lo_idx)):
        h[a + k] = (X[lo_idx[k]] - lb[lo_idx[k]]) / lo_norm[k]
    a += len(lo_idx)
    for k in range(len(hi_idx)):
        h[a + k] = (ub[hi_idx[k]] - X[hi_idx[k]]) / hi_norm[k]
    a += len(hi_idx)
    n_lin = len(lin_norm)
    for k in range(n_lin):
        h[a + k] = (lin_hi[k] - AX[k]) / lin_norm[k]
        h[a + n_lin + k] = (AX[k] - lin_lo[k]) / lin_norm[k]
    a += 2 * n_lin
    for k in range(len(q)):
        h[a + k] = -q[k] / jn[k]
    return np.dot(T.T, grad)


@jit
def take_step(X, z, T, free, block_index, block_starts, rule_min):
    """The SQP step ``X + dX`` with ``dX_free = T z`` (zero elsewhere) and eq. 12's value for it:
    ``F_i = max |dX_i|`` per block, their min (``rule_min``) or max."""
    dX = np.zeros(len(X))
    step = np.dot(T, z)
    for k in range(len(free)):
        dX[free[k]] = step[k]
    X_new = X + dX
    n_blocks = len(block_starts)
    term = np.inf if rule_min else -np.inf
    for b in range(n_blocks):
        stop = block_starts[b + 1] if b + 1 < n_blocks else len(block_index)
        F = 0.0
        for k in range(block_starts[b], stop):
            F = max(F, abs(dX[block_index[k]]))
        term = min(term, F) if rule_min else max(term, F)
    return X_new, term


@jit
def sample_plan(pos, vel, u, q, tau):
    """:meth:`nmpc.plan.Plan.sample` within interval ``q``, ``tau`` after its start, as the rows
    of one (3, n) array (one array to return to Python, not three):
    ``pos[q] + vel[q] tau + 0.5 u[q] tau^2``, ``vel[q] + u[q] tau``, ``u[q]``."""
    n = pos.shape[1]
    out = np.empty((3, n))
    for c in range(n):
        ac = u[q, c]
        out[0, c] = pos[q, c] + vel[q, c] * tau + 0.5 * ac * tau * tau
        out[1, c] = vel[q, c] + ac * tau
        out[2, c] = ac
    return out


@jit
def cost_hessian_blocks(n_total, n_h, n_f, channel_weights, PtP, VtV, foothold_weights, slack_start, slack_weight):
    """:func:`nmpc.cost.cost_hessian`: per channel ``c`` (rows ``c n_h ..``) the block
    ``alpha_c PtP + beta_c VtV + gamma_c I`` (``channel_weights[c] = alpha, beta, gamma``), the
    foothold x and y blocks ``delta I`` after the five channels, ``lambda_xi I`` on the slacks."""
    H = np.zeros((n_total, n_total))
    for c in range(5):
        a, b, g = channel_weights[c, 0], channel_weights[c, 1], channel_weights[c, 2]
        o = c * n_h
        for i in range(n_h):
            for j in range(n_h):
                H[o + i, o + j] = a * PtP[i, j] + b * VtV[i, j] + g * (1.0 if i == j else 0.0)
    for axis in range(2):
        o = 5 * n_h + axis * n_f
        for i in range(n_f):
            H[o + i, o + i] = foothold_weights[axis] * 1.0
    for i in range(4):
        H[slack_start + i, slack_start + i] = slack_weight * 1.0
    return H


@jit
def problem_vectors(xhat, com_ref, P_ps, P_pu, P_vs, P_vu, S_ps, alpha, beta, n_total, fh_x, fh_y, delta_x, delta_y,
                    lin_state_x, lin_has_state, lin_state_channel, lin_bounds, height_rows, e_start, support,
                    cop_x, cop_y, gravity):
    """The state-dependent vectors of :func:`nmpc.mpc_problem.build_problem`, as its NumPy lines:

    * cost gradient ``g``: ``P_pu^T (alpha (P_ps xhat - R)) + P_vu^T (beta P_vs xhat)`` per channel
      (``R`` the CoM reference, zero for the angles), ``-delta d_ref`` on the footholds;
    * linear rows' bounds ``lo, hi``: structural bounds minus each row's state term, the height
      rows shifted by the height reference (the step rows are shifted by the caller);
    * CoP constants ``l0, b0, c0`` of eq. 17 (``cop_x, cop_y`` = (low, high) of the CoP box).
    """
    n_h = P_ps.shape[0]
    R = np.zeros((n_h, 5))
    for i in range(n_h):
        for c in range(3):
            R[i, c] = com_ref[i, c]
    pos_free = np.dot(P_ps, xhat)
    vel_free = np.dot(P_vs, xhat)
    a_term = np.empty((n_h, 5))
    b_term = np.empty((n_h, 5))
    for i in range(n_h):
        for c in range(5):
            a_term[i, c] = alpha[c] * (pos_free[i, c] - R[i, c])
            b_term[i, c] = beta[c] * vel_free[i, c]
    g_acc = np.dot(P_pu.T, a_term) + np.dot(P_vu.T, b_term)
    g = np.zeros(n_total)
    for c in range(5):
        for i in range(n_h):
            g[c * n_h + i] = g_acc[i, c]
    n_f = len(fh_x)
    for j in range(n_f):
        g[5 * n_h + j] = -delta_x * fh_x[j]
        g[5 * n_h + n_f + j] = -delta_y * fh_y[j]
    n_lin = lin_bounds.shape[0]
    lo = np.empty(n_lin)
    hi = np.empty(n_lin)
    for i in range(n_lin):
        s = 0.0
        if lin_has_state[i]:
            ch = lin_state_channel[i]
            s = lin_state_x[i, 0] * xhat[0, ch] + lin_state_x[i, 1] * xhat[1, ch]
        lo[i] = lin_bounds[i, 0] - s
        hi[i] = lin_bounds[i, 1] - s
    for k in range(len(height_rows)):
        lo[height_rows[k]] += com_ref[k, 2]
        hi[height_rows[k]] += com_ref[k, 2]
    cx0 = np.dot(S_ps, xhat[:, 0].copy())
    cy0 = np.dot(S_ps, xhat[:, 1].copy())
    cz0 = np.dot(S_ps, xhat[:, 2].copy())
    l0 = np.empty(4 * n_h)
    c0 = np.empty(4 * n_h)
    b0 = np.full(4 * n_h, gravity)
    for i in range(n_h):
        lx = cx0[i] - e_start[i] * support[0]
        ly = cy0[i] - e_start[i] * support[1]
        l0[i] = lx - cop_x[1]
        l0[n_h + i] = lx - cop_x[0]
        l0[2 * n_h + i] = ly - cop_y[1]
        l0[3 * n_h + i] = ly - cop_y[0]
        cz = cz0[i] - e_start[i] * support[2]
        for k in range(4):
            c0[k * n_h + i] = cz
    return g, lo, hi, l0, b0, c0


@jit
def plan_arrays(X, xhat, n_h, n_f, P_ps, P_pu, P_vs, P_vu, S_ps, S_pu, e_start, E_start, support, mass, gravity,
                inertia_x, inertia_y, dcm_ps, dcm_pu, dcm_vs, dcm_vu, omega, H, g):
    """What :meth:`nmpc.controller.NMPC._make_plan` derives from the solution ``X``, as its NumPy
    lines: positions and velocities at the interval ends and starts, footholds, the support at
    each interval start, the CoP of eq. 1 per interval, the DCM offset at the end of the step
    and the cost ``0.5 X^T H X + g^T X``."""
    U = X[: 5 * n_h].reshape(5, n_h).T
    pos = np.dot(P_ps, xhat) + np.dot(P_pu, U)
    vel = np.dot(P_vs, xhat) + np.dot(P_vu, U)
    start_pos = np.dot(S_ps, xhat) + np.dot(S_pu, U)
    footholds = np.empty((n_f, 3))
    for a in range(3):
        for j in range(n_f):
            footholds[j, a] = X[5 * n_h + a * n_f + j]
    EF = np.dot(E_start, footholds)
    cop_support = np.empty((n_h, 3))
    cop = np.empty((n_h, 2))
    for i in range(n_h):
        for a in range(3):
            cop_support[i, a] = e_start[i] * support[a] + EF[i, a]
        # eq. 1: p = c - (c_z - d_z) / (g + cdd_z) cdd -+ I thdd / (m (g + cdd_z))
        gz = gravity + U[i, 2]
        h = start_pos[i, 2] - cop_support[i, 2]
        cop[i, 0] = start_pos[i, 0] - h / gz * U[i, 0] - inertia_y * U[i, 4] / (mass * gz)
        cop[i, 1] = start_pos[i, 1] - h / gz * U[i, 1] + inertia_x * U[i, 3] / (mass * gz)
    a_s = dcm_ps + dcm_vs / omega
    a_u = dcm_pu + dcm_vu / omega
    dcm = np.empty(2)
    for a in range(2):
        dcm[a] = np.dot(a_s, xhat[:, a].copy()) + np.dot(a_u, U[:, a].copy()) - footholds[0, a]
    cost = np.dot(np.dot(0.5 * X, H), X) + np.dot(g, X)  # 0.5 * X @ H @ X + g @ X, left to right
    return U, pos, vel, footholds, cop_support, cop, dcm, cost


@jit
def com_reference_xy(com_xy, support_xy, footholds_xy, steps, current, prev, nxt_unclipped, ch_d, sh_d, ch_t, sh_t):
    """:class:`nmpc.references.ComReference` at its samples (eq. 7-8), as its NumPy lines: per
    sample the LIP two-point boundary solution about the step's support from the segment's start
    (the CoM on the current step, else the midpoint of the previous and present supports) to the
    midpoint of the present and next supports."""
    n_sup = footholds_xy.shape[0] + 1
    n = len(steps)
    out = np.empty((n, 2))
    for i in range(n):
        j = steps[i]
        k = min(nxt_unclipped[i], n_sup - 1)
        p = prev[i]
        for a in range(2):
            sup = support_xy[a] if j == 0 else footholds_xy[j - 1, a]
            nxt = support_xy[a] if k == 0 else footholds_xy[k - 1, a]
            prv = support_xy[a] if p == 0 else footholds_xy[p - 1, a]
            start = com_xy[a] if current[i, 0] else 0.5 * (prv + sup)
            end = 0.5 * (sup + nxt)
            A = start - sup
            if sh_d[i, 0] > 1e-9:
                B = (end - sup - A * ch_d[i, 0]) / sh_d[i, 0]
                out[i, a] = sup + A * ch_t[i, 0] + B * sh_t[i, 0]
            else:
                out[i, a] = end
    return out


@jit
def interval_starts(x0, v0, u, dt):
    """:meth:`nmpc.plan.Plan._interval_starts`: the channels' positions and velocities at the start
    of each interval from the state ``(x0, v0)`` and the inputs ``u`` (n, 5), eq. 2 accumulated as
    ``np.cumsum`` does (in sequence): ``v_i = v0 + dt sum_{k<i} u_k``,
    ``x_i = x0 + sum_{k<i} (v_k dt + 0.5 u_k dt^2)``."""
    n, m = u.shape
    vel = np.empty((n, m))
    pos = np.empty((n, m))
    for c in range(m):
        cu = 0.0  # cumsum of u up to the previous row
        ci = 0.0  # cumsum of the position increments up to the previous row
        for i in range(n):
            vel[i, c] = v0[c] + (cu if i > 0 else 0.0) * dt
            pos[i, c] = x0[c] + (ci if i > 0 else 0.0)
            cu = u[i, c] if i == 0 else cu + u[i, c]
            incr = vel[i, c] * dt + 0.5 * u[i, c] * dt * dt
            ci = incr if i == 0 else ci + incr
    return pos, vel


@jit
def scaled_hessian(H, free, n):
    """:class:`nmpc.mpc_qp._ScaledBounds`' first half: ``Hf = H[free][:, free]`` (``free`` the flat
    indices of that block, ``n`` its size), ``D = 1 / sqrt(max(diag(Hf), 1e-300))`` and the
    scaled ``D[:, None] * Hf * D[None, :]`` (each entry ``(D_i H_ij) D_j``, NumPy's order)."""
    flat = H.ravel()
    D = np.empty(n)
    for i in range(n):
        D[i] = 1.0 / np.sqrt(max(flat[free[i * n + i]], 1e-300))
    S = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            S[i, j] = (D[i] * flat[free[i * n + j]]) * D[j]
    return D, S


@jit
def _normalised_rows(T, pos, sign):
    """``sign * T[pos]`` (``-T`` exactly for -1) and those rows divided by their norms, with the norms."""
    n = T.shape[1]
    rows = np.empty((pos.shape[0], n))
    for r in range(pos.shape[0]):
        for j in range(n):
            rows[r, j] = sign * T[pos[r], j]
    norm = row_norms(rows)
    for r in range(rows.shape[0]):
        for j in range(n):
            rows[r, j] = rows[r, j] / norm[r]
    return rows, norm


@jit
def scaled_bound_rows(D, R_inv, lo_pos, hi_pos):
    """Its second half, after ``R^-1``: ``T = D[:, None] * R^-1`` (Fortran-ordered), the bound rows ``-T[lo_pos]`` and
    ``T[hi_pos]`` with their norms (``np.linalg.norm(axis=1)``) and divided by them."""
    n = D.shape[0]
    Tt = np.empty((n, n))  # T is Fortran-ordered, as NumPy's broadcast of the Fortran-ordered R^-1 gives
    for i in range(n):
        for j in range(n):
            Tt[j, i] = D[i] * R_inv[i, j]
    T = Tt.T
    lo, lo_norm = _normalised_rows(T, lo_pos, -1.0)
    hi, hi_norm = _normalised_rows(T, hi_pos, 1.0)
    return T, lo_norm, hi_norm, lo, hi


@jit
def builder_rows(A, T, lo_rows, hi_rows, n_cop):
    """:class:`nmpc.mpc_qp.QPBuilder`'s constant rows: ``AT = A @ T`` normalised by
    ``max(norm(AT, axis=1), 1e-300)``, stacked under the bound rows as ``[lo; hi; AT; -AT]``, with
    ``n_cop`` rows left for the CoP linearisation. Returns (the norms, G)."""
    AT = np.dot(A, T)
    lin_norm = row_norms(AT)
    for r in range(lin_norm.shape[0]):
        lin_norm[r] = max(lin_norm[r], 1e-300)
    n_lo, n_hi, n_lin, n = lo_rows.shape[0], hi_rows.shape[0], AT.shape[0], T.shape[1]
    G = np.empty((n_lo + n_hi + 2 * n_lin + n_cop, n))
    G[:n_lo] = lo_rows
    G[n_lo:n_lo + n_hi] = hi_rows
    for r in range(n_lin):
        for j in range(n):
            v = AT[r, j] / lin_norm[r]
            G[n_lo + n_hi + r, j] = v
            G[n_lo + n_hi + n_lin + r, j] = -v
    return lin_norm, G
