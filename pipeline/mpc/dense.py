"""PLDP for any dense strictly convex QP, and for sequences of QPs that share their matrices.

    minimise 1/2 u^T Q u + p^T u   subject to   lb <= A u <= ub        (u (n,), A (m, n))

:class:`DenseSolver` holds what depends on (Q, A) only, computed once: the Cholesky factor Q = L L^T, L^{-1},
C = A L^{-T} (the least-distance form of :mod:`pipeline.mpc.pldp`: min 1/2 |v - v0|^2, lb <= C v <= ub with
v = L^T u, v0 = -L^{-1} p), and the pairing of parallel rows: rows of A that are multiples of one another
(``G u <= h`` written as ``[P; -P] u <= [h1; h2]``, as controllers write ZMP or input bounds) become one
double-sided row whose interval is the intersection of theirs. A sequence of MPC QPs changes only p and the
bounds, so each call costs the active-set iterations and a few n^2 products. Equality rows (lb = ub) are always in
the working set and never leave it; simple bounds are rows of the identity.

An exact solve without an iteration limit first runs the dual start of :mod:`pipeline.mpc.dual` (Goldfarb-Idnani
on the same least-distance form, from v0 or from v0 and a previous Solution's active set, Gram entries from
K = C C^T kept per solver); its optimum is checked (the least-distance KKT conditions: every row within 1e-9 of
its interval in distance, multipliers >= 0, stationarity) and taken. Otherwise (an iteration limit, the paper's
mode, a point given as warm start, or a dual optimum that fails its check) the primal start below runs.

The primal start, with no linear program: the unconstrained optimum v0, or the point u given as a warm start, projected
onto the equalities of the rows it carries: the equality rows and, for a warm start from a previous
:class:`Solution`, its active set (so v0 projected onto the guessed active set: the solution itself when the
guess is right. From the previous u instead, an MPC's unshifted jerks, the LIPM walks below take 5-10x more
iterations than cold; from its active set, 2-3x fewer). Rows the start still violates are relaxed by one
elastic variable sigma >= 0 (row i becomes c_i v - s_i sigma within its bounds, s_i a little more than its
violation, so (v, sigma = 1) is feasible) whose objective is rho sigma, in units where |v0|, |v| <= 1 (so that
nothing depends on the scale of p and the bounds). The same active-set kernel drives sigma down and stops the
moment sigma reaches 0: that point is feasible, and the kernel then runs on the QP itself from it, so the result
and its multipliers never depend on rho. If the kernel instead converges with sigma > 0, its multipliers / rho
are checked as a Farkas certificate (sum y_i a_i = 0 and sum y_i b_i < 0 in the rows' <= form, to 1e-9 of their
scales): the rows with positive y are the constraints that cannot hold together (:class:`InfeasibleQPError`).
Otherwise rho grows by 10^4 (at most 4 rounds). Should the phase end with neither a feasible point nor a proof, a
linear program referees (off the hot path: no QP of the test sequences, nor 1 500 random ones feasible or not at
scales 1e-3 to 1e6, needs it) and the solve restarts from its point. ``max_iter`` limits the second run only: the
point it returns is feasible. Parallel rows whose bounds meet at one value (an equality written as two
inequalities) become an equality; its multiplier goes back to whichever row's bound it holds.

:func:`solve_qp` keeps the last few solvers by the bytes of (Q, A), so a loop over a QP sequence that calls it
pays the factorisation once; :func:`solve_problem` takes and returns qpsolvers' ``Problem`` and ``Solution``.
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.linalg

from pipeline.mpc.dual import gi_checked
from pipeline.mpc.pldp import (
    STATUS_INFEASIBLE,
    STATUS_ITERATION_LIMIT,
    STATUS_OPTIMAL,
    InfeasibleQPError,
    Solution,
    _chol_append,
    _dot,
    _gram_solve,
    _ldp,
    _matvec,
)

__all__ = ["STATUS_ITERATION_LIMIT", "STATUS_OPTIMAL", "DenseSolver", "InfeasibleQPError", "solve_problem",
           "solve_qp"]

_BIG = 1e300
"""Infinite bounds inside the kernel (the ratio test never reaches them)."""
_PAIRING_MAX_ROWS = 4000
"""Above this many rows the parallel-row search (an m x m product) is skipped: rows are kept as given."""
_CACHE_SIZE = 8
_DUAL_MAX_ROWS = 2000
"""Merged rows up to which the solver keeps K = C C^T (32 MB at 2 000) for the dual start."""
_STATUS_NO_START = 7
"""The elastic phase found neither a feasible point nor an infeasibility proof, or the answer is not feasible:
the Python side referees with a linear program and, if it finds a point, solves again from it."""
_STATUS_BAD_P, _STATUS_NAN_BOUND, _STATUS_EMPTY_ROW, _STATUS_BAD_SIDE = 4, 5, 6, 8
"""Input errors found by the compiled call (p not finite, a NaN bound, a row with lb > ub, a warm start's side
other than +-1)."""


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
    k = 0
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
    """The D of C = D C: row r of C is 1 x row r (the walk kernel's two-term rows, second term zero)."""
    d_index = np.empty((m, 2), dtype=np.int64)
    d_coef = np.zeros((m, 2))
    for r in range(m):
        d_index[r, 0], d_index[r, 1] = r, r
        d_coef[r, 0] = 1.0
    return d_index, d_coef


@numba.njit(cache=True)
def _solve_merged(Linv, LinvT, LT, C, K, prim, sec, scale, lb_user, ub_user, p, u_start, start_idx, start_side,
                  max_iter, exact, tol, dual):  # pragma: no cover - compiled
    """The solve on the merged rows: bounds, start, the dual (Goldfarb-Idnani) solve if ``dual`` and, if it is
    not taken or its optimum fails its check, the elastic phase if needed and the kernel on the QP; u = L^{-T} v.

    Returns (u, status, iterations, active rows, sides, multipliers); status
    STATUS_INFEASIBLE with the rows at fault (and their sides and certificate weights) as the active set."""
    m, n = C.shape
    lb, ub = np.empty(m), np.empty(m)
    empty = _merged_bounds(lb_user, ub_user, prim, sec, scale, lb, ub)
    none = np.empty((0, 0))
    if empty >= 0:
        rows = np.array([empty, empty], dtype=np.int64)
        return (np.zeros(n), STATUS_INFEASIBLE, 0, rows, np.array([-1, 1], dtype=np.int64), np.ones(2))
    v0 = -_matvec(Linv, p, np.empty(n))
    v = _matvec(LT, u_start, np.empty(n)) if u_start.size == n else v0.copy()
    cap = min(m, n)
    w_idx = np.empty(cap + 1, dtype=np.int64)
    w_side = np.empty(cap + 1, dtype=np.int64)
    in_w = np.zeros(m, dtype=np.bool_)
    k = 0
    for r in range(m):  # equality rows first: they never leave
        if lb[r] == ub[r] and k < cap:
            w_idx[k], w_side[k] = r, 1
            in_w[r] = True
            k += 1
    for i in range(start_idx.size):
        r = start_idx[i]
        if 0 <= r < m and not in_w[r] and k < cap and (start_side[i] > 0 and ub[r] < _BIG
                                                      or start_side[i] < 0 and lb[r] > -_BIG):
            w_idx[k], w_side[k] = r, start_side[i]
            in_w[r] = True
            k += 1
    if dual and u_start.size != n and K.shape[0] == m:
        v_dual, mult_dual = np.empty(n), np.empty(cap + 1)
        w_dual, s_dual = w_idx.copy(), w_side.copy()
        ok, _, iterations, k_dual = gi_checked(C, K, lb, ub, v0, w_dual, s_dual, k, 10 * (n + m), v_dual, mult_dual)
        if ok:
            return (_matvec(LinvT, v_dual, np.empty(n)), STATUS_OPTIMAL, iterations, w_dual[:k_dual].copy(),
                    s_dual[:k_dual].copy(), mult_dual[:k_dual].copy())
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
                                  20 * (n + m + 1), True, tol, lg1, cw1, none, mult1, m)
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
                return (np.zeros(n), STATUS_INFEASIBLE, elastic_iterations, w1_idx[:j].copy(), w1_side[:j].copy(),
                        mult1[:j].copy())
            rho *= 1e4
        if not found:  # neither a feasible point nor a proof: the caller referees (a linear program)
            return (np.zeros(n), _STATUS_NO_START, elastic_iterations, w1_idx[:0].copy(), w1_side[:0].copy(),
                    mult1[:0].copy())
        v = v1[:n] * alpha
        k = 0
        for i in range(k1):  # the working set without sigma's bound
            if w1_idx[i] < m:
                w_idx[k], w_side[k] = w1_idx[i], w1_side[i]
                k += 1
    d_index, d_coef = _trivial_rows(m)
    cv = _matvec(C, v, np.empty(m))
    status, it, k = _ldp(C, none, d_index, d_coef, lb, ub, v0, v0, v, cv, w_idx, w_side, k, max_iter, exact, tol,
                         lg, cw[:, :n].copy(), none, mult)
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
            return (np.zeros(n), _STATUS_NO_START, it + elastic_iterations, w_idx[:0].copy(), w_side[:0].copy(),
                    mult[:0].copy())
    u = _matvec(LinvT, v, np.empty(n))
    return u, status, it + elastic_iterations, w_idx[:k].copy(), w_side[:k].copy(), mult[:k].copy()


@numba.njit(cache=True)
def _solve(consts, merged_of, lb_user, ub_user, p, u_start, start_rows, start_sides, max_iter, exact, tol, dual, out_u,
           out_rows, out_sides, out_mult):  # pragma: no cover - compiled
    """One call in the user's rows: input checks, the warm start's rows to merged rows, :func:`_solve_merged`,
    and its active set back to the user's rows (of two merged rows, the one that sets the active bound; the first
    on a tie) with their own sides and multipliers. ``consts``: the solver's (Linv, LinvT, LT, C, prim, sec, scale,
    factor_of). Writes u and the k active rows, sides and multipliers to the ``out_`` arrays (returning arrays
    would cost ~0.5 us each to box) and returns (status, iterations, k, bad): for _STATUS_BAD_P /
    _STATUS_NAN_BOUND / _STATUS_EMPTY_ROW, ``bad`` is the offending entry."""
    Linv, LinvT, LT, C, K, prim, sec, scale, factor_of = consts
    n = p.size
    for i in range(n):
        if not np.isfinite(p[i]):
            return _STATUS_BAD_P, 0, 0, i
    for o in range(lb_user.size):
        if np.isnan(lb_user[o]) or np.isnan(ub_user[o]):
            return _STATUS_NAN_BOUND, 0, 0, o
        if lb_user[o] > ub_user[o]:
            return _STATUS_EMPTY_ROW, 0, 0, o
    start_idx = np.empty(start_rows.size, dtype=np.int64)
    start_side = np.empty(start_rows.size, dtype=np.int64)
    for i in range(start_rows.size):
        if start_sides[i] != 1 and start_sides[i] != -1:
            return _STATUS_BAD_SIDE, 0, 0, i
        o = start_rows[i]
        inside = 0 <= o < merged_of.size
        start_idx[i] = merged_of[o] if inside else -1
        start_side[i] = start_sides[i] * (1 if inside and factor_of[o] > 0 else -1)
    u, status, iterations, rows, sides, mult = _solve_merged(
        Linv, LinvT, LT, C, K, prim, sec, scale, lb_user, ub_user, p, u_start, start_idx, start_side, max_iter, exact,
        tol, dual)
    out_u[:] = u
    for i in range(rows.size):
        r = rows[i]
        o, o2 = prim[r], sec[r]
        lo, hi = lb_user[o], ub_user[o]
        lo2, hi2 = -np.inf, np.inf
        if o2 >= 0:
            k = scale[r]
            lo2, hi2 = (lb_user[o2] / k, ub_user[o2] / k) if k > 0 else (ub_user[o2] / k, lb_user[o2] / k)
        lam = sides[i] * mult[i]  # the signed multiplier of the merged row
        lo_m, hi_m = max(lo, lo2), min(hi, hi2)
        if hi_m - lo_m <= 1e-12 * max(1.0, abs(lo_m), abs(hi_m)):  # an equality (one row, or two that meet)
            if lb_user[o] == ub_user[o] or (o2 >= 0 and lb_user[o2] == ub_user[o2]):
                if lb_user[o] != ub_user[o]:
                    o = o2  # the user's equality row, with its signed multiplier
                out_rows[i], out_sides[i], out_mult[i] = o, 1, lam / factor_of[o]
                continue
            side = 1 if lam >= 0.0 else -1  # two inequalities: the bound whose multiplier is >= 0
        else:
            side = sides[i]
        if o2 >= 0 and ((side > 0 and hi2 < hi) or (side < 0 and lo2 > lo)):
            o = o2  # of two merged rows, the one that sets the active bound (the first on a tie)
        f = factor_of[o]
        out_rows[i] = o
        out_sides[i] = -side if f < 0 else side
        out_mult[i] = abs(lam) / abs(f)
    return status, iterations, rows.size, -1


def _parallel_rows(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Merge rows of A that are multiples of one another, two by two.

    Returns (prim (r,), sec (r,), scale (r,), merged_of (m,), factor_of (m,)): merged row j is A[prim[j]], and
    A[sec[j]] = scale[j] A[prim[j]] when sec[j] >= 0; user row o is factor_of[o] times merged row merged_of[o].
    Rows are multiples when they agree to 4 ulps of their largest entry after scaling.
    """
    m = A.shape[0]
    norms = np.linalg.norm(A, axis=1)
    partner = np.full(m, -1)
    factor = np.ones(m)
    if 1 < m <= _PAIRING_MAX_ROWS:
        unit = np.divide(A, norms[:, None], out=np.zeros_like(A), where=norms[:, None] > 0)
        cos = np.abs(np.triu(unit @ unit.T, 1))
        for i, j in np.argwhere(cos > 1 - 1e-12):
            if partner[i] >= 0 or partner[j] >= 0 or i == j:
                continue
            k = float(A[j] @ A[i]) / float(A[i] @ A[i])
            if np.abs(A[j] - k * A[i]).max() <= 4 * np.finfo(float).eps * np.abs(A[j]).max():
                partner[i], partner[j], factor[j] = j, i, k
    prim = np.array([o for o in range(m) if partner[o] < 0 or partner[o] > o], dtype=np.int64)
    sec = np.array([partner[o] if partner[o] > o else -1 for o in prim], dtype=np.int64)
    scale = np.array([factor[s] if s >= 0 else 1.0 for s in sec])
    merged_of = np.empty(m, dtype=np.int64)
    merged_of[prim] = np.arange(prim.size)
    merged_of[sec[sec >= 0]] = np.flatnonzero(sec >= 0)
    return prim, sec, scale, merged_of, factor


class DenseSolver:
    """PLDP for the QPs  min 1/2 u^T Q u + p^T u  s.t.  lb <= A u <= ub  with this Q and A (any p and bounds).

    Args:
        Q: (n, n) symmetric positive definite Hessian (a non-convex or singular Q is refused: ``ValueError``).
        A: (m, n) constraint rows (m may be 0); parallel rows are merged into one double-sided row.
        pair_rows: merge parallel rows (False: every row as given, e.g. to measure what the merge saves).
        tol: multiplier tolerance of the optimality check (the kernel's).
    """

    def __init__(self, Q: np.ndarray, A: np.ndarray, *, pair_rows: bool = True, tol: float = 1e-10):
        Q, A = np.asarray(Q, dtype=np.float64), np.asarray(A, dtype=np.float64)
        n = Q.shape[0] if Q.ndim == 2 else -1
        if Q.ndim != 2 or Q.shape != (n, n) or n == 0:
            raise ValueError(f"Q must be a square (n, n) matrix with n >= 1, got shape {Q.shape}")
        if A.ndim != 2 or A.shape[1] != n:
            raise ValueError(f"shapes do not match: A {A.shape} for Q {Q.shape} (A must be (m, {n}))")
        for name, x in (("Q", Q), ("A", A)):
            if not np.all(np.isfinite(x)):
                raise ValueError(f"{name} has non-finite entries")
        scale = max(np.abs(Q).max(), 1e-300)
        if np.abs(Q - Q.T).max() > 1e-10 * scale:
            raise ValueError(f"Q must be symmetric (largest |Q - Q^T| = {np.abs(Q - Q.T).max():.3g})")
        self.Q_bytes = Q.tobytes()  # the caller's Q, for the cache; the factor is of its symmetric part
        Q = 0.5 * (Q + Q.T)
        smallest = float(np.linalg.eigvalsh(Q)[0])
        if smallest < -1e-12 * scale:
            raise ValueError(f"Q is not positive semidefinite (smallest eigenvalue {smallest:.3g}): the QP is "
                             "non-convex; PLDP solves convex QPs with Q positive definite")
        try:
            L = np.linalg.cholesky(Q)
        except np.linalg.LinAlgError:
            L = None
        if L is None or smallest <= 1e-14 * scale:
            raise ValueError(f"Q is singular (smallest eigenvalue {smallest:.3g}): PLDP needs Q positive definite "
                             "(a strictly convex QP); add a small multiple of the identity")
        self.n, self.m_user = n, A.shape[0]
        self.A_bytes = A.tobytes()
        self._Q_shape, self._A_shape = Q.shape, A.shape
        if pair_rows:
            self.prim, self.sec, self.scale, self.merged_of, self.factor_of = _parallel_rows(A)
        else:
            m = A.shape[0]
            self.prim, self.sec, self.scale = np.arange(m), np.full(m, -1), np.ones(m)
            self.merged_of, self.factor_of = np.arange(m), np.ones(m)
        self.tol = tol
        self.Linv = np.ascontiguousarray(scipy.linalg.solve_triangular(L, np.eye(n), lower=True))
        self.LinvT = np.ascontiguousarray(self.Linv.T)
        self.LT = np.ascontiguousarray(L.T)
        self.C = np.ascontiguousarray((A[self.prim] @ self.Linv.T).reshape(self.prim.size, n))
        # K = C C^T for the dual start's Gram entries (one lookup instead of an n-term product), up to
        # _DUAL_MAX_ROWS rows (m^2 doubles); beyond, the elastic start alone
        self.K = self.C @ self.C.T if self.m <= _DUAL_MAX_ROWS else np.empty((0, 0))
        self._consts = (self.Linv, self.LinvT, self.LT, self.C, self.K, self.prim, self.sec, self.scale,
                        self.factor_of)
        self._cap = min(self.m, n) + 2  # the working set, or the rows at fault of an infeasible QP
        self._no_start = np.empty(0)
        self._no_rows = np.empty(0, dtype=np.int64)

    @property
    def m(self) -> int:
        """Number of rows after merging parallel ones."""
        return self.C.shape[0]

    def matches(self, Q: np.ndarray, A: np.ndarray) -> bool:
        """Whether this solver is the one for (Q, A) (same shapes and bytes)."""
        return (Q.shape == self._Q_shape and A.shape == self._A_shape and Q.tobytes() == self.Q_bytes
                and A.tobytes() == self.A_bytes)

    def solve(self, p: np.ndarray, lb: np.ndarray, ub: np.ndarray, *, warm_start: Solution | np.ndarray | None = None,
              max_iter: int | None = None, exact: bool = True) -> Solution:
        """Solve the QP with linear term p (n,) and bounds lb, ub (m,) (+-inf allowed, lb = ub for an equality).

        ``warm_start``: the previous :class:`Solution` (its u and active set start this solve) or a point u (n,).
        Returns a :class:`Solution` whose ``active`` / ``sides`` / ``multipliers`` are in the user's rows (a row
        merged with a parallel one reports the row that sets the active bound). Raises
        :class:`InfeasibleQPError` (with ``rows``) if the constraints cannot all hold, ``ValueError`` for bad
        input.
        """
        p = np.asarray(p, dtype=np.float64)
        lb, ub = np.asarray(lb, dtype=np.float64), np.asarray(ub, dtype=np.float64)
        if p.shape != (self.n,) or lb.shape != (self.m_user,) or ub.shape != (self.m_user,):
            raise ValueError(f"shapes do not match: p {p.shape} for n = {self.n}, lb {lb.shape} and ub {ub.shape} "
                             f"for m = {self.m_user}")
        u_start, start_rows, start_sides = self._no_start, self._no_rows, self._no_rows
        if isinstance(warm_start, Solution):  # its active set, from the unconstrained optimum (see the module)
            if warm_start.active is not None and warm_start.sides is not None:
                start_rows = np.asarray(warm_start.active, dtype=np.int64)
                start_sides = np.asarray(warm_start.sides, dtype=np.int64)
                if start_rows.shape != start_sides.shape or start_rows.ndim != 1:
                    raise ValueError("warm_start: a Solution whose active and sides differ in shape")
        elif warm_start is not None:
            u_start = np.asarray(warm_start, dtype=np.float64)
        if u_start.size and (u_start.shape != (self.n,) or not np.all(np.isfinite(u_start))):
            raise ValueError(f"warm_start must be a finite ({self.n},) point or a Solution of this QP's size")
        u, rows, sides, mult = np.empty(self.n), np.empty(self._cap, np.int64), np.empty(self._cap, np.int64), \
            np.empty(self._cap)
        dual = exact and max_iter is None  # an iteration limit asks for a feasible point: the primal start
        if max_iter is None:
            max_iter = 10 * (self.n + self.m)
        elif not isinstance(max_iter, (int, np.integer)) or isinstance(max_iter, bool) or max_iter < 0:
            raise ValueError(f"max_iter must be a non-negative integer, got {max_iter!r}")
        status, iterations, k, bad = _solve(self._consts, self.merged_of, lb, ub, p, u_start, start_rows, start_sides,
                                            max_iter, exact, self.tol, dual, u, rows, sides, mult)
        if status == _STATUS_NO_START:  # the elastic phase could not decide: a linear program referees
            start = _lp_point(np.frombuffer(self.A_bytes).reshape(self._A_shape), lb, ub)
            if start is None:
                raise InfeasibleQPError("the constraints cannot all hold (a linear program finds no point; the "
                                        "rows at fault were not identified)")
            status, more, k, bad = _solve(self._consts, self.merged_of, lb, ub, p, start, self._no_rows,
                                          self._no_rows, max_iter, exact, self.tol, False, u, rows, sides, mult)
            iterations += more
        if status >= STATUS_INFEASIBLE:
            self._raise(status, rows[:k], sides[:k], bad, lb, ub, iterations)
        return Solution(u, rows[:k], sides[:k], iterations, status, mult[:k])

    @staticmethod
    def _raise(status: int, rows: np.ndarray, sides: np.ndarray, bad: int, lb: np.ndarray, ub: np.ndarray,
               iterations: int) -> None:
        """The one-line error of a failed call."""
        if status == _STATUS_BAD_P:
            raise ValueError(f"p has non-finite entries (p[{bad}])")
        if status == _STATUS_BAD_SIDE:
            raise ValueError(f"warm_start: a Solution's sides must be +1 or -1 (sides[{bad}])")
        if status == _STATUS_NAN_BOUND:
            raise ValueError(f"row {bad}: a bound is NaN (use -inf / inf for a free side)")
        if status == _STATUS_EMPTY_ROW:
            raise InfeasibleQPError(f"row {bad}: lower bound {lb[bad]} above upper bound {ub[bad]}: no feasible "
                                    "point", rows=((bad, -1), (bad, 1)))
        if status == _STATUS_NO_START:
            raise ValueError(f"PLDP found no feasible start in {iterations} iterations, not even from a linear "
                             "program's feasible point (ill-conditioned constraints?)")
        labels = ", ".join(f"{'upper' if s > 0 else 'lower'} bound of row {o}" for o, s in zip(rows, sides))
        raise InfeasibleQPError(f"the constraints cannot all hold: {labels or 'no row identified'} conflict",
                                rows=tuple(zip(rows.tolist(), sides.tolist())))



def _lp_point(A: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray | None:
    """A point with lb <= A u <= ub (HiGHS through scipy), or None if there is none: the referee when the elastic
    phase can neither reach a feasible point nor prove infeasibility (off the hot path: none of the test sequences
    needs it)."""
    from scipy.optimize import linprog

    finite_ub, finite_lb = np.isfinite(ub), np.isfinite(lb)
    res = linprog(np.zeros(A.shape[1]), A_ub=np.vstack([A[finite_ub], -A[finite_lb]]),
                  b_ub=np.concatenate([ub[finite_ub], -lb[finite_lb]]), bounds=[(None, None)] * A.shape[1],
                  method="highs")
    return np.asarray(res.x, dtype=np.float64) if res.status == 0 else None


_SOLVERS: list[DenseSolver] = []
"""The last few solvers :func:`solve_qp` built, most recent first."""


def cached_solver(Q: np.ndarray, A: np.ndarray) -> DenseSolver:
    """The :class:`DenseSolver` of (Q, A): one of the last ``_CACHE_SIZE`` built (compared byte for byte), or a
    new one."""
    for i, solver in enumerate(_SOLVERS):
        if solver.matches(Q, A):
            if i:
                _SOLVERS.insert(0, _SOLVERS.pop(i))
            return solver
    solver = DenseSolver(Q, A)
    _SOLVERS.insert(0, solver)
    del _SOLVERS[_CACHE_SIZE:]
    return solver


def solve_qp(Q, p, A, lb, ub, *, warm_start=None, max_iter: int | None = None, exact: bool = True,
             return_solution: bool = False):
    """Solve min 1/2 u^T Q u + p^T u s.t. lb <= A u <= ub with PLDP; returns u (n,) (or the :class:`Solution`).

    The solver of (Q, A) is kept between calls (:func:`cached_solver`), so a sequence of QPs with the same
    matrices pays the factorisation and the row pairing once. ``warm_start``: the previous :class:`Solution` or a
    point u. Raises :class:`InfeasibleQPError` (with ``rows``) if the constraints cannot all hold; ``max_iter``
    stops early at a feasible point (status ``STATUS_ITERATION_LIMIT``).
    """
    Q, A = np.asarray(Q, dtype=np.float64), np.asarray(A, dtype=np.float64)
    if Q.ndim != 2 or A.ndim != 2:
        raise ValueError(f"shapes do not match: Q {Q.shape} and A {A.shape} must be matrices")
    solution = cached_solver(Q, A).solve(p, lb, ub, warm_start=warm_start, max_iter=max_iter, exact=exact)
    return solution if return_solution else solution.u


def _stacked(problem) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """(P, q, rows, lower, upper, kinds) of a qpsolvers Problem in the double-sided form: the rows of G (at most
    h), of A (equal to b), then one identity row per variable if the problem has lb or ub."""
    P, q, G, h, A, b, lb, ub = (None if x is None else (x.toarray() if hasattr(x, "toarray") else np.asarray(x))
                                for x in problem.unpack())
    P = np.atleast_2d(np.asarray(P, dtype=np.float64))
    q = np.asarray(q, dtype=np.float64).reshape(-1)
    n = q.size
    blocks, lower, upper, kinds = [], [], [], []
    if G is not None:
        G = np.asarray(G, dtype=np.float64).reshape(-1, n)
        blocks.append(G)
        h = np.asarray(h, dtype=np.float64).reshape(-1)
        lower.append(np.full(h.size, -np.inf))
        upper.append(h)
        kinds += ["G"] * G.shape[0]
    if A is not None:
        A = np.asarray(A, dtype=np.float64).reshape(-1, n)
        b = np.asarray(b, dtype=np.float64).reshape(-1)
        blocks.append(A)
        lower.append(b)
        upper.append(b)
        kinds += ["A"] * A.shape[0]
    if lb is not None or ub is not None:
        blocks.append(np.eye(n))
        lower.append(np.full(n, -np.inf) if lb is None else np.asarray(lb, dtype=np.float64).reshape(-1))
        upper.append(np.full(n, np.inf) if ub is None else np.asarray(ub, dtype=np.float64).reshape(-1))
        kinds += ["box"] * n
    rows = np.vstack(blocks) if blocks else np.zeros((0, n))
    lo = np.concatenate(lower) if lower else np.zeros(0)
    hi = np.concatenate(upper) if upper else np.zeros(0)
    return P, q, rows, lo, hi, kinds


def solve_problem(problem, *, warm_start=None, max_iter: int | None = None, exact: bool = True):
    """Solve a ``qpsolvers.Problem`` with PLDP; returns a ``qpsolvers.Solution`` (x, obj, y, z, z_box, found).

    Multipliers follow qpsolvers: P x + q + G^T z + A^T y + z_box = 0, z >= 0, z_box < 0 where a lower bound is
    active. Sparse matrices are made dense (PLDP here is a dense solver). An infeasible problem returns
    ``found=False`` with ``extras["infeasible_rows"]`` naming the constraints at fault (``"G[3]"``, ``"A[0]"``,
    ``"lb[2]"``...); ``extras`` also holds ``iterations`` and ``status``. ``warm_start``: a previous Solution's x
    (or a point). A non-convex or singular P, or inconsistent shapes, raise ``ValueError``.
    """
    from qpsolvers import ProblemError
    from qpsolvers import Solution as QPSolution

    try:
        problem.check_constraints()
    except ProblemError as exc:
        raise ValueError(f"problem: {exc}") from None
    P, q, rows, lo, hi, kinds = _stacked(problem)
    if P.shape != (q.size, q.size) or lo.shape != (rows.shape[0],) or hi.shape != lo.shape:
        raise ValueError(f"problem: shapes do not match: P {P.shape}, q {q.shape}, {rows.shape[0]} constraint rows")
    if warm_start is not None and hasattr(warm_start, "x"):
        warm_start = warm_start.x
    result = QPSolution(problem)
    try:
        sol = cached_solver(P, rows).solve(q, lo, hi, warm_start=warm_start, max_iter=max_iter, exact=exact)
    except InfeasibleQPError as exc:
        start = {kind: kinds.index(kind) for kind in set(kinds)}
        labels = [(f"{'ub' if side > 0 else 'lb'}[{row - start['box']}]" if kinds[row] == "box"
                   else f"{kinds[row]}[{row - start[kinds[row]]}]") for row, side in exc.rows]
        result.found = False
        result.extras = {"infeasible_rows": labels, "message": str(exc)}
        return result
    signed = np.zeros(rows.shape[0])
    signed[sol.active] = sol.sides * sol.multipliers
    kinds_arr = np.array(kinds)
    result.found = True
    result.x = sol.u
    result.obj = float(0.5 * sol.u @ P @ sol.u + q @ sol.u)
    result.z = signed[kinds_arr == "G"] if problem.G is not None else np.empty(0)
    result.y = signed[kinds_arr == "A"] if problem.A is not None else np.empty(0)
    result.z_box = signed[kinds_arr == "box"] if (problem.lb is not None or problem.ub is not None) else np.empty(0)
    result.extras = {"iterations": sol.iterations, "status": sol.status}
    return result
