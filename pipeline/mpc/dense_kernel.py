"""The compiled kernel of :mod:`pipeline.mpc.dense`: one call solves one QP of a
:class:`~pipeline.mpc.dense.DenseSolver` in the user's rows (input checks, merged bounds, the dual start, the
elastic phase, the primal kernel, the active set back to the user's rows). The algorithm is described in
:mod:`pipeline.mpc.dense`."""

from __future__ import annotations

import numba
import numpy as np

from pipeline.mpc.borrow import borrowed, float_pointer, int_pointer
from pipeline.mpc.dual import gi_checked, gi_work_size
from pipeline.mpc.pldp import (
    STATUS_INFEASIBLE,
    STATUS_ITERATION_LIMIT,
    STATUS_OPTIMAL,
    _chol_append,
    _dot,
    _gram_solve,
    _ldp,
    _matvec,
    _matvec_t,
)

_BIG = 1e300
"""Infinite bounds inside the kernel (the ratio test never reaches them)."""
_STATUS_NO_START = 7
"""The elastic phase found neither a feasible point nor an infeasibility proof, or the answer is not feasible:
the Python side referees with a linear program and, if it finds a point, solves again from it."""
_STATUS_BAD_P, _STATUS_NAN_BOUND, _STATUS_EMPTY_ROW, _STATUS_BAD_SIDE, _STATUS_BAD_SHAPE, _STATUS_BAD_WARM = \
    4, 5, 6, 8, 10, 11
"""Input errors found by the compiled call (p not finite, a NaN bound, a row with lb > ub, a warm start's side
other than +-1, p or a bound of the wrong size, a warm start point of the wrong size or not finite or a Solution
whose active and sides differ in size)."""
_STATUS_OTHER_MATRICES = 9
"""The call was asked to check (Q, A) and they are not the solver's (:func:`pipeline.mpc.dense.solve_qp`)."""
STATUS_RAISED = 12
""":func:`_solve_c` only: the kernel raised (the C caller then calls :func:`_solve`, which raises it in Python)."""


@numba.njit(cache=True)
def _merged_bounds(lb_user, ub_user, prim, sec, scale, lb, ub):  # pragma: no cover - compiled
    """Bounds (m,) of the merged rows: row r is user row prim[r] and, if sec[r] >= 0, user row sec[r] = scale[r]
    times it; +-inf becomes +-_BIG. Two intervals that meet at one value but cross by rounding (the division by
    the scale) become that equality. Returns the first merged row whose interval is empty, or -1."""
    empty = -1
    for r in range(prim.size):
        lo, hi = lb_user[prim[r]], ub_user[prim[r]]
        o = sec[r]
        if o >= 0:
            k = scale[r]
            lo2, hi2 = (lb_user[o] / k, ub_user[o] / k) if k > 0 else (ub_user[o] / k, lb_user[o] / k)
            lo, hi = max(lo, lo2), min(hi, hi2)
        lb[r], ub[r] = max(lo, -_BIG), min(hi, _BIG)
        if lb[r] > ub[r]:
            if lb[r] - ub[r] <= 1e-12 * max(1.0, abs(lb[r]), abs(ub[r])):
                lb[r] = ub[r] = 0.5 * (lb[r] + ub[r])  # two rows meeting at one value, apart by rounding
            elif empty < 0:
                empty = r
    return empty


@numba.njit(cache=True)
def _project(C, lb, ub, v, w_idx, w_side, n_w, lg, cw):  # pragma: no cover - compiled
    """Project v (in place) onto {c_i v = bound_i, i in W}; rows dependent on earlier ones leave W. Returns n_w."""
    n = C.shape[1]
    g_row = np.empty(n_w)
    res = np.empty(n_w)
    y = np.empty(n_w)
    lam = np.empty(n_w)
    k = np.int64(0)  # not the literal 0: a callee typed with it would compile twice (see _solve_merged)
    for i in range(n_w):
        row = w_idx[i]
        for j in range(n):
            cw[k, j] = C[row, j]
        for j in range(k):
            g_row[j] = _dot(cw[j, :n], cw[k, :n])
        if _chol_append(lg, k, g_row, _dot(cw[k, :n], cw[k, :n])):
            w_idx[k], w_side[k] = row, w_side[i]
            res[k] = _dot(cw[k, :n], v) - (ub[row] if w_side[i] > 0 else lb[row])
            k += 1
    if k > 0:
        _gram_solve(lg, k, res, y, lam)
        for i in range(k):
            for j in range(n):
                v[j] -= lam[i] * cw[i, j]
    return k


@numba.njit(cache=True)
def _farkas(C, lb, ub, w_idx, w_side, mult, k, m, rho):  # pragma: no cover - compiled
    """Whether the elastic phase's KKT point (sigma > 0) proves the rows infeasible (Farkas' lemma, to rounding):
    y = mult / rho >= 0 on the rows' bounds (side c_i v <= side b_i) with r = sum y_i side_i c_i = 0 to 1e-9 of
    sum y_i |c_i| and g = sum y_i side_i b_i < 0 beyond 1e-9 of sum y_i |b_i|: then sum y_i side_i c_i v <= g
    cannot hold (r = (v0 - v) / rho shrinks as rho grows)."""
    n = C.shape[1]
    r = np.zeros(n)
    g, row_scale, bound_scale = 0.0, 0.0, 0.0
    for i in range(k):
        row = w_idx[i]
        if row >= m:
            continue
        y = mult[i] / rho
        if y < 0.0:
            return False
        side = w_side[i]
        bound = ub[row] if side > 0 else lb[row]
        if abs(bound) >= _BIG:
            return False
        g += y * side * bound
        bound_scale += y * abs(bound)
        for j in range(n):
            r[j] += y * side * C[row, j]
            row_scale += y * abs(C[row, j])
    largest = 0.0
    for j in range(n):
        largest = max(largest, abs(r[j]))
    return g < -1e-9 * bound_scale and largest <= 1e-9 * row_scale


@numba.njit(cache=True)
def _trivial_rows(m):  # pragma: no cover - compiled
    """The D of C = D C: row r of C is 1 x row r (the walk kernel's two-term rows, second term zero). int32, as the
    walk's D (pipeline.mpc.lmpc): the walk solver and this entry then share one compilation of pldp._ldp."""
    d_index = np.empty((m, 2), dtype=np.int32)
    d_coef = np.zeros((m, 2))
    for r in range(m):
        d_index[r, 0], d_index[r, 1] = r, r
        d_coef[r, 0] = 1.0
    return d_index, d_coef


@numba.njit(cache=True, inline="always")  # (inlined: see gi_checked)
def _solve_merged(Linv, LinvT, LT, L, C, CT, K, norms, prim, sec, scale, lb_user, ub_user, p, u_start, start_idx,
                  start_side, max_iter, exact, tol, dual, u, out_idx, out_side, out_mult, lg_dual, nw_dual,
                  factor_rows, work, iwork):  # pragma: no cover - compiled
    """The solve on the merged rows: bounds, start, the dual (Goldfarb-Idnani) solve if ``dual`` and, if it is
    not taken or its optimum fails its check, the elastic phase if needed and the kernel on the QP; u = L^{-T} v.

    Writes u (n,) and the final working set (its merged rows, sides and multipliers: ``out_idx``, ``out_side``,
    ``out_mult``, (min(m, n) + 2,) each) and returns (status, iterations, k); status STATUS_INFEASIBLE with the
    rows at fault (and their sides and certificate weights) as the working set. ``lg_dual``, ``nw_dual``,
    ``factor_rows``: the dual start's working-set factor kept between solves (:func:`pack`). ``work``, ``iwork``:
    the hot path's scratch, the solver's (:func:`_merged_work_sizes`): the dual start allocates nothing."""
    m, n = C.shape
    cap = min(m, n)
    o = 2 * m + 3 * n + cap + 1
    lb, ub, v0, v = work[:m], work[m:2 * m], work[2 * m:2 * m + n], work[2 * m + n:2 * m + 2 * n]
    v_dual, mult_dual, work_dual = work[2 * m + 2 * n:2 * m + 3 * n], work[2 * m + 3 * n:o], work[o:]
    w_idx, w_side = iwork[:cap + 1], iwork[cap + 1:2 * (cap + 1)]
    w_dual, s_dual = iwork[2 * (cap + 1):3 * (cap + 1)], iwork[3 * (cap + 1):4 * (cap + 1)]
    in_w, in_w_dual = iwork[4 * (cap + 1):4 * (cap + 1) + m], iwork[4 * (cap + 1) + m:4 * (cap + 1) + 2 * m]
    empty = _merged_bounds(lb_user, ub_user, prim, sec, scale, lb, ub)
    if empty >= 0:
        u[:] = 0.0
        out_idx[0], out_idx[1], out_side[0], out_side[1], out_mult[0], out_mult[1] = empty, empty, -1, 1, 1.0, 1.0
        return STATUS_INFEASIBLE, 0, 2
    _matvec_t(LinvT, p, v0)  # the products below from the transposes: vectorised, the same bits as _matvec
    for j in range(n):
        v0[j] = -v0[j]
    if u_start.size == n:
        _matvec_t(L, u_start, v)
    else:
        v[:] = v0
    for r in range(m):
        in_w[r] = 0
    # np.int64(0), not 0: numba types a counter first as the literal it starts from and compiles every callee it
    # reaches for that literal too (docs/architecture.md: 15-30 s more of a first import)
    k = np.int64(0)
    for r in range(m):  # equality rows first: they never leave
        if lb[r] == ub[r] and k < cap:
            w_idx[k], w_side[k] = r, 1
            in_w[r] = 1
            k += 1
    for i in range(start_idx.size):
        r = start_idx[i]
        if 0 <= r < m and not in_w[r] and k < cap and (start_side[i] > 0 and ub[r] < _BIG
                                                      or start_side[i] < 0 and lb[r] > -_BIG):
            w_idx[k], w_side[k] = r, start_side[i]
            in_w[r] = 1
            k += 1
    if dual and u_start.size != n and K.shape[0] == m:
        w_dual[:k], s_dual[:k] = w_idx[:k], w_side[:k]
        ok, _, iterations, k_dual = gi_checked(C, CT, K, norms, lb, ub, v0, w_dual, s_dual, k, 10 * (n + m), v_dual,
                                               mult_dual, lg_dual, nw_dual, factor_rows, work_dual, in_w_dual)
        if ok:
            _matvec_t(Linv, v_dual, u)
            out_idx[:k_dual], out_side[:k_dual], out_mult[:k_dual] = w_dual[:k_dual], s_dual[:k_dual], \
                mult_dual[:k_dual]
            return STATUS_OPTIMAL, iterations, k_dual
    none = np.empty((0, 0))
    lg = np.empty((cap + 1, cap + 1))
    cw = np.empty((cap + 1, n + 1))
    k = _project(C, lb, ub, v, w_idx, w_side, k, lg, cw)
    cv = _matvec(C, v, np.empty(m))
    s = np.zeros(m)
    violated = False
    for r in range(m):
        # A violated row is relaxed a little past its bound, to a point inside its interval at a distance
        # distinct for each row, so that at sigma = 1 no row sits on a bound and the rows reach their bounds at
        # distinct sigma: a start on a degenerate vertex (every relaxed row active at once) makes the primal
        # active set cycle.
        frac = 0.5 * (r + 1) / m
        if cv[r] > ub[r] + 1e-12 * (1.0 + abs(ub[r])):
            s[r] = cv[r] - ub[r] + frac * min(cv[r] - ub[r], ub[r] - lb[r])
            violated = True
        elif cv[r] < lb[r] - 1e-12 * (1.0 + abs(lb[r])):
            s[r] = cv[r] - lb[r] - frac * min(lb[r] - cv[r], ub[r] - lb[r])
            violated = True
    mult = np.empty(cap + 1)
    elastic_iterations = 0
    if violated:
        # The elastic problem in units of alpha = max(1, |v0|, |v|) (v = alpha w), so that rho and the
        # certificate's residuals do not depend on the scale of p and the bounds.
        alpha = 1.0
        for j in range(n):
            alpha = max(alpha, abs(v0[j]), abs(v[j]))
        C1 = np.zeros((m + 1, n + 1))
        C1[:m, :n] = C
        C1[:m, n] = -s / alpha
        C1[m, n] = 1.0
        lb1, ub1 = np.empty(m + 1), np.empty(m + 1)
        for r in range(m):
            lb1[r] = lb[r] / alpha if lb[r] > -_BIG else -_BIG
            ub1[r] = ub[r] / alpha if ub[r] < _BIG else _BIG
        lb1[m], ub1[m] = 0.0, _BIG
        v1 = np.empty(n + 1)
        v1[:n], v1[n] = v / alpha, 1.0
        v01 = np.empty(n + 1)
        v01[:n] = v0 / alpha
        rho = 1e3 * (1.0 + _dot(v01[:n], v01[:n]) + _dot(v1[:n], v1[:n]))
        d1_index, d1_coef = _trivial_rows(m + 1)
        cap1 = min(m + 1, n + 1)
        cw1, lg1, mult1 = np.empty((cap1, n + 1)), np.empty((cap1, cap1)), np.empty(cap1)
        w1_idx, w1_side = np.empty(cap1, dtype=np.int64), np.empty(cap1, dtype=np.int64)
        w1_idx[:k], w1_side[:k] = w_idx[:k], w_side[:k]
        k1 = k
        found = False
        for _ in range(4):  # rho from ~1e3 to ~1e15 (a certificate needs rho >> |v0 - v| |v|, in units of alpha)
            v01[n] = -rho
            cv1 = _matvec(C1, v1, np.empty(m + 1))
            status, it, k1 = _ldp(C1, none, d1_index, d1_coef, lb1, ub1, v01, v01, v1, cv1, w1_idx, w1_side, k1,
                                  20 * (n + m + 1), np.bool_(True), tol, lg1, cw1, none, mult1, m)
            elastic_iterations += it
            if v1[n] <= 1e-14:  # sigma reached 0 (the kernel stopped at its bound): a feasible point of the QP
                found = True
                break
            if status != STATUS_ITERATION_LIMIT and _farkas(C, lb1, ub1, w1_idx, w1_side, mult1, k1, m, rho):
                j = 0  # the rows at fault: the working set's rows with positive multipliers
                for i in range(k1):
                    if w1_idx[i] < m and mult1[i] > 0.0:
                        w1_idx[j], w1_side[j], mult1[j] = w1_idx[i], w1_side[i], mult1[i] / rho
                        j += 1
                u[:] = 0.0
                out_idx[:j], out_side[:j], out_mult[:j] = w1_idx[:j], w1_side[:j], mult1[:j]
                return STATUS_INFEASIBLE, elastic_iterations, j
            rho *= 1e4
        if not found:  # neither a feasible point nor a proof: the caller referees (a linear program)
            u[:] = 0.0
            return _STATUS_NO_START, elastic_iterations, 0
        v = v1[:n] * alpha
        k = np.int64(0)
        for i in range(k1):  # the working set without sigma's bound
            if w1_idx[i] < m:
                w_idx[k], w_side[k] = w1_idx[i], w1_side[i]
                k += 1
    d_index, d_coef = _trivial_rows(m)
    cv = _matvec(C, v, np.empty(m))
    status, it, k = _ldp(C, none, d_index, d_coef, lb, ub, v0, v0, v, cv, w_idx, w_side, k, max_iter, exact, tol,
                         lg, cw[:, :n].copy(), none, mult, np.int64(-1))
    cv = _matvec(C, v, np.empty(m))
    vnorm = np.sqrt(_dot(v, v))
    for r in range(m):  # the answer is feasible (in distance: a row's scale does not matter), or the caller referees
        norm = np.sqrt(_dot(C[r], C[r]))
        bound = ub[r] if cv[r] > ub[r] else lb[r]  # the side it is nearer to crossing
        if norm == 0.0:
            bad_row = lb[r] > 0.0 or ub[r] < 0.0
        else:
            bad_row = max(cv[r] - ub[r], lb[r] - cv[r]) / norm > 1e-9 * (1.0 + vnorm + abs(bound) / norm)
        if bad_row:
            u[:] = 0.0
            return _STATUS_NO_START, it + elastic_iterations, 0
    _matvec_t(Linv, v, u)
    out_idx[:k], out_side[:k], out_mult[:k] = w_idx[:k], w_side[:k], mult[:k]
    return status, it + elastic_iterations, k


def pack(Q: np.ndarray, A: np.ndarray, Linv: np.ndarray, LT: np.ndarray, C: np.ndarray, K: np.ndarray,
         prim: np.ndarray, sec: np.ndarray, scale: np.ndarray, merged_of: np.ndarray,
         factor_of: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A solver's constants as the two flat buffers :func:`_solve` reads (one float64, one int64: two arguments
    instead of ten, ~1 us less per call): Q (n, n) and A (m_user, n) as given (the matrices a call is checked
    against), L^{-1}, L^{-T}, L^T, L (n, n), C (m, n), then C^T (n, m) and K (m, m) or none, then the rows' norms
    sqrt(K_rr) (m,) (or empty), the merged rows' scale (m,) and factor_of (m_user,); the int64 buffer holds the
    sizes, prim, sec (m,) and merged_of (m_user,); see :func:`_unpack`. The transposes serve
    :func:`pipeline.mpc.pldp._matvec_t`. The matrices with n columns come first, as one (rows, n) block, and C^T
    and K as one (n + m, m) block: :func:`_unpack` makes each matrix a slice of one of two reshapes (a reshape
    costs ~25 ns in compiled code, a slice ~1).

    The n-column block ends with a mutable part, the dual start's working-set factor kept between solves:
    the rows (g, n) and the factor (g, g, stored as its first g columns of g rows of n) of
    :func:`pipeline.mpc.dual.gi_solve`, g = min(m + 1, n); the int64 buffer ends with ``factor_rows`` (1 + 2 g,),
    which rows they hold (none at first). Both buffers end with a call's scratch (:func:`_work_sizes`), so that a
    solve allocates nothing on the dual start's path (a solver answers one call at a time: the compiled call holds
    the GIL)."""
    n, (m_user, m) = Q.shape[0], (A.shape[0], C.shape[0])
    g = _factor_size(n, m)
    norms = np.sqrt(np.diag(K)) if K.size else np.empty(0)
    floats, ints = _work_sizes(n, m)
    consts = np.concatenate([Q.ravel(), A.ravel(), Linv.ravel(), Linv.T.ravel(), LT.ravel(), LT.T.ravel(),
                             C.ravel(), np.zeros(2 * g * n), C.T.ravel(), K.ravel(), norms, scale,
                             factor_of, np.zeros(floats)]).astype(np.float64)
    index = np.concatenate([[n, m, m_user, K.shape[0]], prim, sec, merged_of, np.zeros(1 + 2 * g),
                            np.zeros(ints)]).astype(np.int64)
    return consts, index


@numba.njit(cache=True)
def _factor_size(n, m):  # pragma: no cover - compiled
    """Rows of the dual start's working-set factor: gi_solve's cap for a working set of min(m, n) + 1 entries."""
    return min(min(m, n) + 1, n)


@numba.njit(cache=True)
def _merged_work_sizes(n, m):  # pragma: no cover - compiled
    """(floats, ints) of :func:`_solve_merged`'s scratch: its vectors, then :func:`pipeline.mpc.dual.gi_checked`'s
    (floats); four working sets of min(m, n) + 1 entries and two row flags (m,) (ints)."""
    cap = min(m, n)
    return 2 * m + 3 * n + cap + 1 + gi_work_size(m, n, cap + 1), 4 * (cap + 1) + 2 * m


@numba.njit(cache=True)
def _work_sizes(n, m):  # pragma: no cover - compiled
    """(floats, ints) of a call's scratch, kept at the end of :func:`pack`'s buffers: :func:`_solve`'s multipliers
    (min(m, n) + 2,) and its warm start's and answer's rows and sides (4 (min(m, n) + 2),), then
    :func:`_merged_work_sizes`."""
    cap = min(m, n) + 2
    floats, ints = _merged_work_sizes(n, m)
    return cap + floats, 4 * cap + ints


@numba.njit(cache=True, inline="always")
def _unpack(consts, index):  # pragma: no cover - compiled
    """The views of :func:`pack`'s buffers: (n, m, m_user, Q, A, Linv, LinvT, LT, L, C, CT, K, norms, scale,
    factor_of, prim, sec, merged_of, lg, nw, factor_rows, work, iwork); K is (0, m) when the solver keeps none, lg
    (g, n) (the factor in its first g columns), work and iwork the scratch (:func:`_work_sizes`)."""
    n, m, m_user, m_k = index[0], index[1], index[2], index[3]
    g = _factor_size(n, m)
    rows = 5 * n + m_user + m + 2 * g
    by_n = consts[:rows * n].reshape((rows, n))
    Q, A = by_n[:n], by_n[n:n + m_user]
    o = n + m_user
    Linv, LinvT, LT, L = by_n[o:o + n], by_n[o + n:o + 2 * n], by_n[o + 2 * n:o + 3 * n], by_n[o + 3 * n:o + 4 * n]
    o += 4 * n
    C, nw, lg = by_n[o:o + m], by_n[o + m:o + m + g], by_n[o + m + g:o + m + 2 * g]
    o = rows * n
    by_m = consts[o:o + (n + m_k) * m].reshape((n + m_k, m))
    CT, K = by_m[:n], by_m[n:]
    o += (n + m_k) * m
    norms, scale, factor_of = consts[o:o + m_k], consts[o + m_k:o + m_k + m], consts[o + m_k + m:o + m_k + m + m_user]
    prim, sec, merged_of = index[4:4 + m], index[4 + m:4 + 2 * m], index[4 + 2 * m:4 + 2 * m + m_user]
    o_i = 4 + 2 * m + m_user + 1 + 2 * g
    factor_rows = index[4 + 2 * m + m_user:o_i]
    return (n, m, m_user, Q, A, Linv, LinvT, LT, L, C, CT, K, norms, scale, factor_of, prim, sec, merged_of, lg, nw,
            factor_rows, consts[o + m_k + m + m_user:], index[o_i:])


@numba.njit(cache=True)
def _same_bits(a, b):  # pragma: no cover - compiled
    """Whether the float64 matrices a and b (same shape, C-contiguous) hold the same bits (as the bytes of two
    arrays compare; -0.0 is not 0.0): an integer OR of XORs over their flat entries, which LLVM vectorises with
    one reduction at the end (3.4x a loop that exits at the first difference, measured on 10 800 entries; a loop
    by rows reduced each row, 2x slower on 16-column matrices)."""
    x, y = a.ravel().view(np.int64), b.ravel().view(np.int64)
    d = 0
    for i in range(x.size):
        d |= x[i] ^ y[i]
    return d == 0


_F1, _F2, _I1 = numba.float64[::1], numba.float64[:, ::1], numba.int64[::1]


@numba.njit(cache=True)
def _solve_core(consts, index, check, Q_check, A_check, p, lb_user, ub_user, u_start, start_rows, start_sides,
                max_iter, exact, tol, dual, out_f, out_i):  # pragma: no cover - compiled
    """One call in the user's rows: input checks, the warm start's rows to merged rows, :func:`_solve_merged`,
    and its active set back to the user's rows (of two merged rows, the one that sets the active bound; the first
    on a tie) with their own sides and multipliers.

    ``consts``, ``index``: the solver's buffers (:func:`pack`). ``check``: first check that ``Q_check`` and
    ``A_check``, the caller's matrices, are the solver's (:func:`pipeline.mpc.dense.solve_qp`; else they are not
    read). Writes u (n,) to ``out_f[:n]``, the k active rows' multipliers to ``out_f[n:n + k]``, the rows to
    ``out_i[:k]`` and their sides to ``out_i[k:2 k]`` (``out_f`` (n + cap,), ``out_i`` (2 cap,), cap =
    min(m, n) + 2; returning arrays would cost ~0.5 us each to box) and returns (status, iterations, k, bad): for
    the input errors, ``bad`` is the offending entry. It also writes the kept factor and its scratch in
    ``consts`` and ``index`` (:func:`pack`). Its arrays carry no reference count (views made by
    :func:`pipeline.mpc.borrow.borrowed` or over raw pointers): the two entries below make them."""
    n, m, m_user, Q, A, Linv, LinvT, LT, L, C, CT, K, norms, scale, factor_of, prim, sec, merged_of, lg, nw, \
        factor_rows, work, work_i = _unpack(consts, index)
    if check and not (Q_check.shape[0] == n and Q_check.shape[1] == n and A_check.shape[0] == m_user
                      and A_check.shape[1] == n and _same_bits(Q_check, Q) and _same_bits(A_check, A)):
        return _STATUS_OTHER_MATRICES, 0, 0, -1
    if p.size != n or lb_user.size != m_user or ub_user.size != m_user \
            or out_f.size < n + min(m, n) + 2 or out_i.size < 2 * (min(m, n) + 2):  # (outputs: the callers' own)
        return _STATUS_BAD_SHAPE, 0, 0, -1
    if start_rows.size != start_sides.size:
        return _STATUS_BAD_WARM, 0, 0, -1
    if u_start.size != 0:
        if u_start.size != n:
            return _STATUS_BAD_WARM, 0, 0, -1
        for i in range(n):
            if not np.isfinite(u_start[i]):
                return _STATUS_BAD_WARM, 0, 0, i
    bad_input = 0  # one pass with no exit, which vectorises; the entry at fault is looked for only if there is one
    for i in range(n):
        bad_input |= not (p[i] - p[i] == 0.0)  # inf and NaN
    for o in range(m_user):
        bad_input |= not (lb_user[o] <= ub_user[o])  # a NaN bound or an empty row
    if bad_input:
        for i in range(n):
            if not np.isfinite(p[i]):
                return _STATUS_BAD_P, 0, 0, i
        for o in range(m_user):
            if np.isnan(lb_user[o]) or np.isnan(ub_user[o]):
                return _STATUS_NAN_BOUND, 0, 0, o
            if lb_user[o] > ub_user[o]:
                return _STATUS_EMPTY_ROW, 0, 0, o
    cap = min(m, n) + 2
    starts = start_rows.size
    # the scratch's first 4 cap ints: the warm start's rows and sides (a longer list than a Solution's gets its own)
    iwork = work_i[:4 * cap] if starts <= cap else np.empty(2 * (starts + cap), dtype=np.int64)
    start_idx, start_side = iwork[:starts], iwork[starts:2 * starts]
    rows, sides = iwork[2 * starts:2 * starts + cap], iwork[2 * starts + cap:2 * (starts + cap)]
    for i in range(start_rows.size):
        if start_sides[i] != 1 and start_sides[i] != -1:
            return _STATUS_BAD_SIDE, 0, 0, i
        o = start_rows[i]
        inside = 0 <= o < m_user
        start_idx[i] = merged_of[o] if inside else -1
        start_side[i] = start_sides[i] * (1 if inside and factor_of[o] > 0 else -1)
    mult = work[:cap]
    status, iterations, k = _solve_merged(
        Linv, LinvT, LT, L, C, CT, K, norms, prim, sec, scale, lb_user, ub_user, p, u_start, start_idx, start_side,
        max_iter, exact, tol, dual, out_f[:n], rows, sides, mult, lg, nw, factor_rows, work[cap:], work_i[4 * cap:])
    for i in range(k):
        r = rows[i]
        o, o2 = prim[r], sec[r]
        lo, hi = lb_user[o], ub_user[o]
        lo2, hi2 = -np.inf, np.inf
        if o2 >= 0:
            c = scale[r]
            lo2, hi2 = (lb_user[o2] / c, ub_user[o2] / c) if c > 0 else (ub_user[o2] / c, lb_user[o2] / c)
        lam = sides[i] * mult[i]  # the signed multiplier of the merged row
        lo_m, hi_m = max(lo, lo2), min(hi, hi2)
        if hi_m - lo_m <= 1e-12 * max(1.0, abs(lo_m), abs(hi_m)):  # an equality (one row, or two that meet)
            if lb_user[o] == ub_user[o] or (o2 >= 0 and lb_user[o2] == ub_user[o2]):
                if lb_user[o] != ub_user[o]:
                    o = o2  # the user's equality row, with its signed multiplier
                out_i[i], out_i[k + i], out_f[n + i] = o, 1, lam / factor_of[o]
                continue
            side = 1 if lam >= 0.0 else -1  # two inequalities: the bound whose multiplier is >= 0
        else:
            side = sides[i]
        if o2 >= 0 and ((side > 0 and hi2 < hi) or (side < 0 and lo2 > lo)):
            o = o2  # of two merged rows, the one that sets the active bound (the first on a tie)
        f = factor_of[o]
        out_i[i] = o
        out_i[k + i] = -side if f < 0 else side
        out_f[n + i] = abs(lam) / abs(f)
    return status, iterations, k, -1


# No nogil and no parallel: the call holds the GIL, so one solver answers one call at a time (its kept factor and
# its scratch live in ``consts`` and ``index``).
@numba.njit((_F1, _I1, numba.boolean, _F2, _F2, _F1, _F1, _F1, _F1, _I1, _I1, numba.int64, numba.boolean,
             numba.float64, numba.boolean, _F1, _I1), cache=True)
def _solve(consts, index, check, Q_check, A_check, p, lb_user, ub_user, u_start, start_rows, start_sides, max_iter,
           exact, tol, dual, out_f, out_i):  # pragma: no cover - compiled
    """:func:`_solve_core` called from Python through numba's dispatcher (the entry when the C one,
    :mod:`pipeline.mpc._entry`, is not built or a call is not its plain case). The explicit signature makes any
    other argument type a TypeError (the caller converts and calls again) rather than a new compilation."""
    # every argument outlives the call: its views skip numba's reference counting (pipeline.mpc.borrow)
    return _solve_core(borrowed(consts), borrowed(index), check, borrowed(Q_check), borrowed(A_check), borrowed(p),
                       borrowed(lb_user), borrowed(ub_user), borrowed(u_start), borrowed(start_rows),
                       borrowed(start_sides), max_iter, exact, tol, dual, borrowed(out_f), borrowed(out_i))


DESCRIPTOR_FIELDS = ("consts", "consts_size", "index", "index_size", "check", "Q", "Q_rows", "Q_cols", "A", "A_rows",
                     "A_cols", "p", "p_size", "lb", "lb_size", "ub", "ub_size", "rows", "rows_size", "sides",
                     "sides_size", "max_iter", "exact", "dual", "out_f", "out_f_size", "out_i", "out_i_size",
                     "iterations", "k", "bad")
"""The int64 fields of the C entry's call descriptor, in order (addresses of C-contiguous arrays and their sizes;
the last three are written by :func:`_solve_c`): ``pipeline/mpc/_entry.c`` keeps the same list (a test compares
them)."""
(_D_CONSTS, _D_CONSTS_SIZE, _D_INDEX, _D_INDEX_SIZE, _D_CHECK, _D_Q, _D_Q_ROWS, _D_Q_COLS, _D_A, _D_A_ROWS,
 _D_A_COLS, _D_P, _D_P_SIZE, _D_LB, _D_LB_SIZE, _D_UB, _D_UB_SIZE, _D_ROWS, _D_ROWS_SIZE, _D_SIDES, _D_SIDES_SIZE,
 _D_MAX_ITER, _D_EXACT, _D_DUAL, _D_OUT_F, _D_OUT_F_SIZE, _D_OUT_I, _D_OUT_I_SIZE, _D_ITERATIONS, _D_K,
 _D_BAD) = range(len(DESCRIPTOR_FIELDS))


@numba.cfunc(numba.int64(numba.types.CPointer(numba.int64), numba.float64), cache=True)
def _solve_c(descriptor, tol):  # pragma: no cover - compiled
    """:func:`_solve_core` called from C (``pipeline/mpc/_entry.c``) with a descriptor of raw arrays
    (:data:`DESCRIPTOR_FIELDS`, int64 each) and the tolerance; returns the status and writes iterations, k and bad
    into the descriptor. No warm start point (the C entry leaves those calls to :func:`_solve`)."""
    d = numba.carray(descriptor, len(DESCRIPTOR_FIELDS))
    out_f = numba.carray(float_pointer(d[_D_OUT_F]), d[_D_OUT_F_SIZE])
    try:
        status, iterations, k, bad = _solve_core(
            numba.carray(float_pointer(d[_D_CONSTS]), d[_D_CONSTS_SIZE]),
            numba.carray(int_pointer(d[_D_INDEX]), d[_D_INDEX_SIZE]), d[_D_CHECK] != 0,
            numba.carray(float_pointer(d[_D_Q]), (d[_D_Q_ROWS], d[_D_Q_COLS])),
            numba.carray(float_pointer(d[_D_A]), (d[_D_A_ROWS], d[_D_A_COLS])),
            numba.carray(float_pointer(d[_D_P]), d[_D_P_SIZE]),
            numba.carray(float_pointer(d[_D_LB]), d[_D_LB_SIZE]),
            numba.carray(float_pointer(d[_D_UB]), d[_D_UB_SIZE]), out_f[:0],
            numba.carray(int_pointer(d[_D_ROWS]), d[_D_ROWS_SIZE]),
            numba.carray(int_pointer(d[_D_SIDES]), d[_D_SIDES_SIZE]), d[_D_MAX_ITER], d[_D_EXACT] != 0, tol,
            d[_D_DUAL] != 0, out_f, numba.carray(int_pointer(d[_D_OUT_I]), d[_D_OUT_I_SIZE]))
    except Exception:  # a C caller cannot receive it: numba's entry, called next, raises it to Python
        return STATUS_RAISED
    d[_D_ITERATIONS], d[_D_K], d[_D_BAD] = iterations, k, bad
    return status
