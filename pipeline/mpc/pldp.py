"""PLDP: the Primal Least Distance Problem active-set solver of Dimitrov, Wieber, Stasse, Ferreau, Diedam (2009).

A QP  min 1/2 u^T Q u + p^T u  s.t.  lb <= A u <= ub  becomes, with Q = L L^T and v = L^T u (paper (17)-(20)),
the least distance problem  min 1/2 |v - v0|^2  s.t.  lb <= C v <= ub,  v0 = -L^{-1} p,  C = A L^{-T}.
For the walking LMPC, A_k = D_k G with G = blockdiag(P_zu, P_zu) constant and D_k two non-zeros per row, so
M = G L^{-T} and K = M M^T are computed once per walk (offline) and every row of C_k is a combination of two rows
of M: forming a row of C_k costs 2 n flops, and the Gram entry of two rows c_i c_j^T = D_i K D_j^T costs 4.

Primal active set in the range space of the active constraints (compiled with numba):

* the working set W holds active constraints with their side (upper or lower bound: double-sided rows are
  handled natively, never doubled); the Gram matrix C_W C_W^T has a Cholesky factor that is *updated* when a
  constraint enters (its Gram row from K: 4 k flops, a forward substitution: k^2/2), never refactorised;
* one iteration: multipliers from (C_W C_W^T) lam = C_W v0 - b_W (k^2 flops), the working-set optimum
  v* = v0 - C_W^T lam (k n), the direction d = v* - v and its image M d = M v0 - sum_W lam_i K D_i^T - M v (k n:
  M v0 and M v are kept), the ratio test over the other rows (C d = D (M d): 2 m), a step to the first blocking
  constraint, which enters W (its rows of C and K D^T: 4 n). About 2 k n + k^2 + 4 n + 6 m flops (the counted
  flop: one multiply-add, as in the paper): ~4.5 kflop for n = m = 150 and k = 10, ~15 kflop for k = 40.
  Fixed cost per walk QP: v0 = -L^{-1} p, M v0, the start v and M v, and u = L^{-T} v, five products with
  per-axis (N, N) blocks (Q and G are blockdiag over the two axes): 5 n^2 / 2 = 56 kflop. At the end, the
  iterate is projected onto the active equalities twice (iterative refinement, 2 (2 k n + k^2)): with tens of
  active rows the Gram matrix is ill-conditioned and it would miss them by ~1e-6;
* paper mode (``exact=False``): no removal, multipliers are not checked; the iterate stays feasible, so an
  iteration limit returns a feasible, possibly sub-optimal point;
* exact mode (``exact=True``): at a working-set optimum the multipliers are checked and the most negative one
  leaves W (the Cholesky factor is then rebuilt from W: removals are rare); equality rows (lb = ub) never leave;
* feasible start for any state: A u = (lb + ub) / 2 (every row at the middle of its interval; for the LMPC, the ZMP
  at the centre of every support rectangle), solved through P_zu, which is invertible (lower triangular with a
  non-zero diagonal); warm start: the previous solution shifted by one sample with the previous active set (the
  rows whose multipliers were >= 0 and that are still within ``carry_band`` of their bound; the start is projected
  onto them, k^3 / 6 + 2 k n flops, since a state off the prediction moves them off their bounds). When the shift
  leaves a rectangle (a new footstep entering the horizon), its jerks are kept up to the first violated sample i0
  and the ZMP is put at the centres from i0 on (forward substitution through the causal P_zu): feasible, and the
  first samples, which the robot applies, stay those of the previous plan. (Blending the whole shifted trajectory
  towards the centre point instead gave 10-100x the closed-loop drift at 2 iterations.)

The general entry for any dense QP of that form (and sequences of them) is :mod:`pipeline.mpc.dense`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg

from pipeline import validation

STATUS_OPTIMAL = 0
STATUS_ITERATION_LIMIT = 1
STATUS_INFEASIBLE = 2
STATUS_STOPPED = 3
"""The kernel's ``stop_row`` blocked (internal to the general entry's elastic phase)."""
# Per-axis blocks of the walk solver's offline matrices (stored transposed in WalkSolver.axis_t).
_AXIS_LINV, _AXIS_M, _AXIS_S, _AXIS_H, _AXIS_LINV_T, _AXIS_LT, _AXIS_G = range(7)


class InfeasibleQPError(ValueError):
    """The constraints of the QP cannot all hold. ``rows``: the constraints at fault, as (row, side) pairs of the
    solver's constraint rows (side -1: its lower bound, +1: its upper bound), when the solver found them."""

    def __init__(self, message: str, rows: tuple[tuple[int, int], ...] = ()):
        super().__init__(message)
        self.rows = tuple(rows)


@numba.njit(cache=True, inline="always")
def _dot(a, b):  # pragma: no cover - compiled
    """a . b for short vectors: a loop LLVM vectorises (np.dot calls BLAS, ~30 ns of call per pair of rows)."""
    acc = 0.0
    for j in range(a.size):
        acc += a[j] * b[j]
    return acc


@numba.njit(cache=True)
def _matvec(M, x, out):  # pragma: no cover - compiled
    """out = M x (M (r, c) C-contiguous) without a BLAS call: small products are call-bound."""
    for i in range(M.shape[0]):
        out[i] = _dot(M[i], x)
    return out


@numba.njit(cache=True)
def _matvec_t(MT, x, out):  # pragma: no cover - compiled
    """out = M x from MT = M^T (c, r) C-contiguous, column by column: the same sums in the same order as
    :func:`_matvec` (the same bits), but the inner loop runs over out's entries with no dependence between them,
    so LLVM vectorises it (4x :func:`_matvec` at 60 x 60, 1.3x at 16 x 16)."""
    r, c = MT.shape[1], MT.shape[0]
    block = r - r % 8
    for i0 in range(0, block, 8):  # eight sums in locals: registers, not a load and a store of out for every j
        a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
        for j in range(c):
            xj = x[j]
            a0 += MT[j, i0] * xj
            a1 += MT[j, i0 + 1] * xj
            a2 += MT[j, i0 + 2] * xj
            a3 += MT[j, i0 + 3] * xj
            a4 += MT[j, i0 + 4] * xj
            a5 += MT[j, i0 + 5] * xj
            a6 += MT[j, i0 + 6] * xj
            a7 += MT[j, i0 + 7] * xj
        out[i0], out[i0 + 1], out[i0 + 2], out[i0 + 3] = a0, a1, a2, a3
        out[i0 + 4], out[i0 + 5], out[i0 + 6], out[i0 + 7] = a4, a5, a6, a7
    for i in range(block, r):
        out[i] = 0.0
    for j in range(c):
        xj = x[j]
        for i in range(block, r):
            out[i] += MT[j, i] * xj
    return out


@numba.njit(cache=True)
def _chol_append(lg, k, g_row, g_diag):  # pragma: no cover - compiled
    """Append row k to the Cholesky factor lg (k x k used) of the Gram matrix; returns False if dependent."""
    s = 0.0
    for i in range(k):
        acc = g_row[i]
        for j in range(i):
            acc -= lg[i, j] * lg[k, j]
        lg[k, i] = acc / lg[i, i]
        s += lg[k, i] * lg[k, i]
    rest = g_diag - s
    if rest <= 1e-14 * max(g_diag, 1.0):
        return False
    lg[k, k] = np.sqrt(rest)
    return True


@numba.njit(cache=True)
def _chol_append_solved(lg, k, y, g_diag):  # pragma: no cover - compiled
    """:func:`_chol_append` when the forward solve y = L^{-1} g_row (k,) is already known (the first half of
    :func:`_gram_solve` on g_row, the same operations in the same order: the same bits)."""
    s = 0.0
    for i in range(k):
        lg[k, i] = y[i]
        s += y[i] * y[i]
    rest = g_diag - s
    if rest <= 1e-14 * max(g_diag, 1.0):
        return False
    lg[k, k] = np.sqrt(rest)
    return True


@numba.njit(cache=True)
def _gram_solve(lg, n_w, rhs, y, out):  # pragma: no cover - compiled
    """Solve (L L^T) out = rhs with the Cholesky factor lg of the working set's Gram matrix (k^2 flops)."""
    for i in range(n_w):
        acc = rhs[i]
        for j in range(i):
            acc -= lg[i, j] * y[j]
        y[i] = acc / lg[i, i]
    for i in range(n_w - 1, -1, -1):
        acc = y[i]
        for j in range(i + 1, n_w):
            acc -= lg[j, i] * out[j]
        out[i] = acc / lg[i, i]


@numba.njit(cache=True)
def _ldp(M, K, d_index, d_coef, lb, ub, v0, mv0, v, mv, w_idx, w_side, n_w, max_iter, exact, tol, lg, cw, kw,
         mult, stop_row=-1):  # pragma: no cover - compiled
    """Primal active set for min 1/2|v - v0|^2, lb <= C v <= ub, C = D M (row r of C is
    d_coef[r, 0] M[d_index[r, 0]] + d_coef[r, 1] M[d_index[r, 1]]), from the feasible v and the working set W.

    C is never formed: C x = D (M x). ``K`` = M M^T (offline; or shape (0, 0) to form Gram entries from the rows),
    ``mv0`` = M v0, ``mv`` = M v. With K, a Gram entry c_i . c_j = D_i K D_j^T costs 4 flops instead of n, and
    M d = M v0 - sum_W lam_i (K D_i^T) - M v costs k n instead of n^2. v, mv, w_idx, w_side are updated in place.
    ``lg`` (cap, cap), ``cw`` (cap, n) and ``kw`` (cap, rows of M) are work arrays (the Gram factor, the working
    set's rows c_i and K D_i^T) allocated once by the caller: at 180 kB each, allocating them per call costs page
    faults. ``mult`` (cap,) receives the multipliers of the final working set, signed so that >= 0 is the
    optimality condition (KKT multipliers of the bound each row sits on). ``stop_row``: a row whose blocking ends
    the solve at once, with status STATUS_STOPPED (the general entry's elastic phase stops when its slack reaches
    0). A blocking row that depends on the working set (rounding: its direction is 0 on the working set's null
    space) is set aside until the working set next loses a row. Returns (status, iterations, n_w).
    """
    m = d_index.shape[0]
    n = M.shape[1]
    n_rows = M.shape[0]
    use_k = K.shape[0] > 0
    cap = min(m, n)
    cwv0 = np.empty(cap)
    bw = np.empty(cap)
    lam = np.empty(cap)
    y = np.empty(cap)
    g_row = np.empty(cap)
    in_w = np.zeros(m, dtype=np.bool_)
    aside = np.zeros(m, dtype=np.bool_)  # dependent rows that blocked: skipped until a removal
    vstar = np.empty(n)
    d = np.empty(n)
    md = np.empty(n_rows)
    cv = np.empty(m)
    for r in range(m):
        cv[r] = d_coef[r, 0] * mv[d_index[r, 0]] + d_coef[r, 1] * mv[d_index[r, 1]]

    def add(row, side, k):
        a, b = d_index[row, 0], d_index[row, 1]
        ca, cb = d_coef[row, 0], d_coef[row, 1]
        for j in range(n):
            cw[k, j] = ca * M[a, j] + cb * M[b, j]
        if use_k:
            for j in range(n_rows):
                kw[k, j] = ca * K[a, j] + cb * K[b, j]
            diag = ca * kw[k, a] + cb * kw[k, b]
            for i in range(k):
                ri = w_idx[i]
                g_row[i] = d_coef[ri, 0] * kw[k, d_index[ri, 0]] + d_coef[ri, 1] * kw[k, d_index[ri, 1]]
            acc = ca * mv0[a] + cb * mv0[b]
        else:
            diag = _dot(cw[k], cw[k])
            for i in range(k):
                g_row[i] = _dot(cw[i], cw[k])
            acc = _dot(cw[k], v0)
        if not _chol_append(lg, k, g_row, diag):
            return False
        cwv0[k] = acc
        bw[k] = ub[row] if side > 0 else lb[row]
        return True

    k = np.int64(0)  # not the literal 0 (see dense_kernel._solve_merged)
    for i in range(n_w):
        row, side = w_idx[i], w_side[i]
        w_idx[k], w_side[k] = row, side  # add() reads the rows already in W from w_idx[:k]
        if add(row, side, k):
            in_w[row] = True
            k += 1
    n_w = k
    iterations = 0
    status = STATUS_ITERATION_LIMIT
    while iterations < max_iter:
        iterations += 1
        # Multipliers: (L L^T) lam = C_W v0 - b_W, then v* = v0 - C_W^T lam.
        for i in range(n_w):
            g_row[i] = cwv0[i] - bw[i]
        _gram_solve(lg, n_w, g_row, y, lam)
        vstar[:] = v0
        for i in range(n_w):
            li = lam[i]
            for j in range(n):
                vstar[j] -= li * cw[i, j]
        for j in range(n):
            d[j] = vstar[j] - v[j]
        dn = _dot(d, d)
        block = -1
        if dn > 1e-28 * (1.0 + _dot(v, v)):  # d = 0 to rounding (relative: v may be large)
            if use_k:  # M d = M v* - M v = M v0 - sum lam_i K D_i^T - M v
                for j in range(n_rows):
                    md[j] = mv0[j] - mv[j]
                for i in range(n_w):
                    li = lam[i]
                    for j in range(n_rows):
                        md[j] -= li * kw[i, j]
            else:
                _matvec(M, d, md)
            alpha = 1.0
            block_side = 0
            for r in range(m):
                if in_w[r] or aside[r]:
                    continue
                cd = d_coef[r, 0] * md[d_index[r, 0]] + d_coef[r, 1] * md[d_index[r, 1]]
                if cd > 1e-14:
                    a = (ub[r] - cv[r]) / cd
                    if a < alpha:
                        alpha = max(a, 0.0)
                        block = r
                        block_side = 1
                elif cd < -1e-14:
                    a = (lb[r] - cv[r]) / cd
                    if a < alpha:
                        alpha = max(a, 0.0)
                        block = r
                        block_side = -1
            for j in range(n):
                v[j] += alpha * d[j]
            for j in range(n_rows):
                mv[j] += alpha * md[j]
            for r in range(m):
                cv[r] += alpha * (d_coef[r, 0] * md[d_index[r, 0]] + d_coef[r, 1] * md[d_index[r, 1]])
        if block >= 0:
            if block == stop_row:
                status = STATUS_STOPPED
                break
            if n_w == cap:  # a full working set is a vertex (d = 0): a block here is rounding
                aside[block] = True
                continue
            w_idx[n_w], w_side[n_w] = block, block_side
            if add(block, block_side, n_w):
                in_w[block] = True
                n_w += 1
            else:
                aside[block] = True
            continue
        if not exact:  # the paper's mode: multipliers are not checked
            status = STATUS_OPTIMAL
            break
        worst = -1
        worst_val = -tol
        for i in range(n_w):
            if lb[w_idx[i]] == ub[w_idx[i]]:
                continue  # an equality row stays in W whatever the sign of its multiplier
            val = w_side[i] * lam[i]
            if val < worst_val:
                worst_val = val
                worst = i
        if worst < 0:
            status = STATUS_OPTIMAL
            break
        in_w[w_idx[worst]] = False
        aside[:] = False
        for i in range(worst, n_w - 1):
            w_idx[i] = w_idx[i + 1]
            w_side[i] = w_side[i + 1]
        old = n_w - 1
        k = np.int64(0)
        for i in range(old):  # removal: rebuild the factor of the smaller working set
            row, side = w_idx[i], w_side[i]
            w_idx[k], w_side[k] = row, side
            if add(row, side, k):
                k += 1
            else:
                in_w[row] = False
        n_w = k
    # Final projection onto the active equalities, twice (iterative refinement): with tens of active rows the
    # Gram matrix is ill-conditioned and the iterate misses them by ~1e-6 otherwise (2 (2 k n + k^2) flops).
    for _ in range(2):
        for i in range(n_w):
            g_row[i] = _dot(cw[i], v) - bw[i]
        _gram_solve(lg, n_w, g_row, y, lam)
        for i in range(n_w):
            li = lam[i]
            for j in range(n):
                v[j] -= li * cw[i, j]
    for i in range(n_w):  # multipliers of the final working set (k^2 flops)
        g_row[i] = cwv0[i] - bw[i]
    _gram_solve(lg, n_w, g_row, y, lam)
    for i in range(n_w):
        mult[i] = w_side[i] * lam[i]
    return status, iterations, n_w


@numba.njit(cache=True)
def _axes(bt, x):  # pragma: no cover - compiled
    """blockdiag(B, B) x for x (2 N,), given bt = B^T (N, N): both axes in one (2, N) x (N, N) product."""
    return (x.reshape(2, bt.shape[0]) @ bt).ravel()


@numba.njit(cache=True)
def _centre_zmp(d_index, d_coef, lb, ub, n):  # pragma: no cover - compiled
    """z (n,) with D z = (lb + ub) / 2: the u-dependent ZMP part at the centre of every rectangle. Rows r and
    r + m/2 are the two directions of sample r and share its two columns: a 2 x 2 system per sample."""
    half = d_index.shape[0] // 2
    z = np.zeros(n)
    for r in range(half):
        r2 = r + half
        a, b = d_index[r, 0], d_index[r, 1]
        m1, m2 = 0.5 * (lb[r] + ub[r]), 0.5 * (lb[r2] + ub[r2])
        det = d_coef[r, 0] * d_coef[r2, 1] - d_coef[r, 1] * d_coef[r2, 0]
        z[a] = (m1 * d_coef[r2, 1] - m2 * d_coef[r, 1]) / det
        z[b] = (d_coef[r, 0] * m2 - d_coef[r2, 0] * m1) / det
    return z


@numba.njit(cache=True)
def _walk_solve(M, K, axis_t, p, d_index, d_coef, lb, ub, v_prev, prev_idx, prev_side, n_prev, use_warm, max_iter,
                exact, tol, lg, cw, kw, mult, carry_band):  # pragma: no cover - compiled
    """The whole online work of one walk QP: v0, a feasible start (warm or centre), the LDP, u.

    ``axis_t`` (7, N, N) holds the per-axis blocks of L^{-1}, M, S, H, L^{-T}, L^T transposed (see ``_AXIS_*``),
    and P_zu itself: every n x n product of the walk is one (2, N) x (N, N) product, a quarter of the memory
    traffic of a 2N x 2N one. The rows of D follow the LMPC's layout: rows r and r + N are the two directions of
    sample r, on columns r (x) and N + r (y).
    """
    m, n = d_index.shape[0], M.shape[1]
    per_block = n // 2
    for r in range(m):
        if not lb[r] <= ub[r]:  # an empty interval (or NaN): no feasible point
            return np.zeros(n), v_prev.copy(), prev_idx[:0].copy(), prev_side[:0].copy(), mult[:0].copy(), \
                STATUS_INFEASIBLE, 0
    v0 = -_axes(axis_t[_AXIS_LINV], p)
    mv0 = _axes(axis_t[_AXIS_M], v0)
    w_idx = np.empty(min(m, n), dtype=np.int64)
    w_side = np.empty(min(m, n), dtype=np.int64)
    n_w = np.int64(0)
    if use_warm:
        v = _axes(axis_t[_AXIS_S], v_prev)
        mv = _axes(axis_t[_AXIS_M], v)
        for i in range(n_prev):  # the previous active set, shifted: the rows near their bound
            row = prev_idx[i]
            if row % per_block == 0:
                continue  # its sample left the horizon
            row -= 1
            c = d_coef[row, 0] * mv[d_index[row, 0]] + d_coef[row, 1] * mv[d_index[row, 1]]
            bound = ub[row] if prev_side[i] > 0 else lb[row]
            if abs(c - bound) <= carry_band * (ub[row] - lb[row]):
                w_idx[n_w] = row
                w_side[n_w] = prev_side[i]
                n_w += 1
        if n_w > 0:
            # A state that differs from the prediction (noise, model error) moves the carried rows off their
            # bounds: project the shift onto their equalities (Gram matrix from K, k^2 / 2 flops of Cholesky
            # per row, k n for the step and its image M dv); dependent rows are dropped.
            g_row = np.empty(n_w)
            res = np.empty(n_w)
            y = np.empty(n_w)
            lam = np.empty(n_w)
            k = np.int64(0)
            for i in range(n_w):
                row = w_idx[i]
                a, b = d_index[row, 0], d_index[row, 1]
                ca, cb = d_coef[row, 0], d_coef[row, 1]
                for j in range(k):
                    rj = w_idx[j]
                    aj, bj = d_index[rj, 0], d_index[rj, 1]
                    g_row[j] = (ca * (d_coef[rj, 0] * K[a, aj] + d_coef[rj, 1] * K[a, bj])
                                + cb * (d_coef[rj, 0] * K[b, aj] + d_coef[rj, 1] * K[b, bj]))
                diag = ca * (ca * K[a, a] + cb * K[a, b]) + cb * (ca * K[b, a] + cb * K[b, b])
                w_idx[k], w_side[k] = row, w_side[i]
                if _chol_append(lg, k, g_row, diag):
                    bound = ub[row] if w_side[k] > 0 else lb[row]
                    res[k] = ca * mv[a] + cb * mv[b] - bound
                    k += 1
            n_w = k
            _gram_solve(lg, n_w, res, y, lam)
            for i in range(n_w):
                row = w_idx[i]
                a, b = d_index[row, 0], d_index[row, 1]
                la, lb_ = lam[i] * d_coef[row, 0], lam[i] * d_coef[row, 1]
                for j in range(n):
                    v[j] -= la * M[a, j] + lb_ * M[b, j]
                    mv[j] -= la * K[a, j] + lb_ * K[b, j]
        first_bad = per_block  # the first sample whose rows the (projected) shift violates
        for r in range(m):
            c = d_coef[r, 0] * mv[d_index[r, 0]] + d_coef[r, 1] * mv[d_index[r, 1]]
            if c < lb[r] - tol or c > ub[r] + tol:
                first_bad = min(first_bad, r % per_block)
        if first_bad < per_block:
            # Repair the tail (typically a new footstep entering the horizon): keep the jerks before sample i0
            # and, from i0 on, put the ZMP at the centre of every rectangle: G is lower triangular per axis, so
            # the jerks from i0 on follow by forward substitution and the samples before i0 keep their ZMP
            # (N^2 / 2 flops per axis at most). The point is feasible and equals the shift up to sample i0.
            z = _centre_zmp(d_index, d_coef, lb, ub, n)
            u = _axes(axis_t[_AXIS_LINV_T], v)
            g = axis_t[_AXIS_G]  # P_zu itself (stored as the transpose of its transpose)
            for o in (0, per_block):
                for i in range(first_bad, per_block):
                    acc = z[o + i]
                    for j in range(i):
                        acc -= g[i, j] * u[o + j]
                    u[o + i] = acc / g[i, i]
                    mv[o + i] = z[o + i]
            v = _axes(axis_t[_AXIS_LT], u)
            k = np.int64(0)
            for i in range(n_w):  # the carried rows of the repaired samples are at the centre now
                if w_idx[i] % per_block < first_bad:
                    w_idx[k], w_side[k] = w_idx[i], w_side[i]
                    k += 1
            n_w = k
    else:  # centre point: G u = z, so v = L^T G^{-1} z = H z and M v = G u = z
        z = _centre_zmp(d_index, d_coef, lb, ub, n)
        v = _axes(axis_t[_AXIS_H], z)
        mv = z
    status, iterations, n_w = _ldp(M, K, d_index, d_coef, lb, ub, v0, mv0, v, mv, w_idx, w_side, n_w, max_iter, exact,
                                   tol, lg, cw, kw, mult, np.int64(-1))  # the general entry's types: one compilation
    u = _axes(axis_t[_AXIS_LINV_T], v)
    return u, v, w_idx[:n_w].copy(), w_side[:n_w].copy(), mult[:n_w].copy(), status, iterations


@dataclass(slots=True)
class Solution:
    """A PLDP result: u (n,), the final working set (row indices ``active``, ``sides`` +1 upper / -1 lower bound),
    its ``multipliers`` (KKT multipliers of those bounds: all >= 0 at an exact optimum; a negative one marks a
    constraint the paper's no-removal mode kept unnecessarily), iterations and status."""

    u: np.ndarray
    active: np.ndarray
    sides: np.ndarray
    iterations: int
    status: int
    multipliers: np.ndarray | None = None


class WalkSolver:
    """PLDP for the sequence of QPs of one walk: constant Q and G (A_k = D_k G), warm start between instants.

    The walk's Q = blockdiag(Q', Q') and G = blockdiag(P_zu, P_zu) are the same for both axes (paper (12)-(15)).
    Offline (once per walk), per axis: L' = chol(Q'), M' = P_zu L'^{-T}, L'^{-1}, L'^{-T}, the centre map
    H' = L'^T P_zu^{-1} and the shift map S' = L'^T (shift by one sample) L'^{-T}; and the full M = G L^{-T} and
    K = M M^T, whose rows the active set reads. Online: everything in one compiled call, each n x n product done
    as one (2, N) x (N, N) product over both axes.

    Args:
        Q: (n, n) constant Hessian; G: (n, n) the constant part of the constraint matrices, both block diagonal
            with the same (n/2, n/2) block for the two axes (other QPs: :func:`pipeline.mpc.dense.solve_qp`).
        exact: constraint removal with multiplier check (exact) or the paper's no-removal mode.
        max_iter: iteration limit per QP (None: 4 n, in practice never reached).
        warm: start from the previous solution shifted by one sample, with its active set.
        carry_all: which of the previous working set is carried to the next QP's start. False (default): the
            constraints whose multipliers are >= 0 at the end of the previous QP (the paper: "by observing the
            Lagrangian multipliers we can guess which constraint will be activated"); within a QP nothing is
            removed. True: the whole working set, so in the no-removal mode a constraint kept in excess stays
            until its sample leaves the horizon. On the recorded walks both give the same closed loop (wrong-sign
            multipliers are rare, docs/mpc.md).
        carry_band: a carried row is kept if the shifted solution is within this fraction of the row's interval
            width from its bound, and the start is projected onto the kept rows' equalities (a state that
            differs from the prediction, by noise or a model error, moves them off their bounds). 0.01 (1-2 mm
            on a 10 x 20 cm foot): with 0.1 mm / 1 mm/s state noise it halves the 2-iteration walk's distance
            to the exact one on the straight walk; wider bands also keep rows a push has released (docs/mpc.md).
    """

    def __init__(self, Q: np.ndarray, G: np.ndarray, *, exact: bool = False, max_iter: int | None = None,
                 warm: bool = True, tol: float = 1e-10, carry_all: bool = False, carry_band: float = 0.01):
        Q, G = np.asarray(Q, dtype=np.float64), np.asarray(G, dtype=np.float64)
        if not self.accepts(Q, G):
            raise ValueError("WalkSolver needs Q = blockdiag(Q', Q') and G = blockdiag(P, P) with the same block for "
                             "both axes, P lower triangular; use pipeline.mpc.dense.solve_qp for other QPs")
        n = Q.shape[0]
        N = n // 2
        try:
            L = np.linalg.cholesky(Q[:N, :N])
        except np.linalg.LinAlgError:
            raise ValueError("Q must be symmetric positive definite") from None
        Linv = scipy.linalg.solve_triangular(L, np.eye(N), lower=True)
        M = G[:N, :N] @ Linv.T
        shift = np.eye(N, k=1)
        shift[N - 1, N - 1] = 1.0  # the last jerk is repeated
        axis = np.empty((7, N, N))
        axis[_AXIS_LINV], axis[_AXIS_M], axis[_AXIS_LINV_T], axis[_AXIS_LT] = Linv, M, Linv.T, L.T
        axis[_AXIS_G] = G[:N, :N].T  # stored transposed like the others: axis_t[_AXIS_G] is P_zu
        axis[_AXIS_S] = L.T @ shift @ Linv.T
        try:
            axis[_AXIS_H] = L.T @ np.linalg.inv(G[:N, :N])
        except np.linalg.LinAlgError:
            raise ValueError(
                "WalkSolver needs an invertible G (P_zu is: lower triangular, non-zero diagonal)"
            ) from None
        self.axis_t = np.ascontiguousarray(axis.transpose(0, 2, 1))
        two = np.eye(2)
        self.M = np.ascontiguousarray(np.kron(two, M))
        self.K = np.ascontiguousarray(np.kron(two, M @ M.T))  # Gram entries of any two rows of C = D M in 4 flops
        self.n = n
        self.exact, self.warm, self.tol, self.carry_all = exact, warm, tol, carry_all
        self.carry_band = validation.non_negative("carry_band", carry_band)
        self.max_iter = max_iter or 4 * n
        self._mult = np.empty(n)
        self._lg = np.empty((n, n))
        self._cw = np.empty((n, n))
        self._kw = np.empty((n, n))
        self.reset()

    @staticmethod
    def accepts(Q: np.ndarray, G: np.ndarray) -> bool:
        """Whether (Q, G) have the walk's structure: square, even size, blockdiag of one block per axis."""
        n = Q.shape[0] if Q.ndim == 2 else 0
        if n == 0 or n % 2 or Q.shape != (n, n) or G.shape != (n, n):
            return False
        N = n // 2
        for X in (Q, G):
            if np.any(X[:N, N:]) or np.any(X[N:, :N]) or not np.array_equal(X[:N, :N], X[N:, N:]):
                return False
        return not np.any(np.triu(G[:N, :N], 1))  # causal: the ZMP of sample i depends on the jerks up to i

    @staticmethod
    def row_layout(n: int) -> np.ndarray:
        """(n, 2) the D index layout the walk kernel expects for m = n rows: rows r and r + N (N = n / 2) are the
        two directions of sample r, on columns r (x) and N + r (y), as ``LMPC.qp`` builds them."""
        N = n // 2
        rows = np.arange(N)
        return np.tile(np.stack([rows, N + rows], axis=1), (2, 1))

    def snapshot(self) -> tuple:
        """What the warm start carries from one QP to the next (for re-solving a QP from the same state)."""
        return self._v_prev.copy(), self._prev_idx.copy(), self._prev_side.copy(), self._has_prev

    def restore(self, state: tuple) -> None:
        self._v_prev, self._prev_idx, self._prev_side, self._has_prev = (
            state[0].copy(), state[1].copy(), state[2].copy(), state[3])

    def reset(self) -> None:
        """Forget the previous solution (the next solve starts cold)."""
        self._v_prev = np.zeros(self.n)
        self._prev_idx = np.zeros(0, dtype=np.int64)
        self._prev_side = np.zeros(0, dtype=np.int64)
        self._has_prev = False

    def solve(self, p: np.ndarray, d_index: np.ndarray, d_coef: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> Solution:
        """Solve the next QP of the walk (p (n,), D as (m, 2) index and coefficient arrays, bounds (m,))."""
        u, v, idx, side, mult, status, iterations = _walk_solve(
            self.M, self.K, self.axis_t, p, d_index, d_coef, lb, ub, self._v_prev, self._prev_idx, self._prev_side,
            self._prev_idx.size, self.warm and self._has_prev, self.max_iter, self.exact, self.tol, self._lg,
            self._cw, self._kw, self._mult, self.carry_band)
        if status == STATUS_INFEASIBLE:
            bad = int(np.flatnonzero(~(lb <= ub))[0])
            raise InfeasibleQPError(f"row {bad}: lower bound {lb[bad]} above upper bound {ub[bad]}: no feasible point")
        if self.carry_all:
            self._prev_idx, self._prev_side = idx, side
        else:
            keep = mult >= -self.tol
            self._prev_idx, self._prev_side = idx[keep], side[keep]
        self._v_prev, self._has_prev = v, True
        return Solution(u, idx, side, int(iterations), int(status), mult)
