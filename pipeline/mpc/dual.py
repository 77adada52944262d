"""The dual start of the general entry: Goldfarb and Idnani's dual active set (Math. Programming 27, 1983) on the
least-distance form min 1/2 |v - v0|^2, lb <= C v <= ub, in the same machinery as PLDP (rows of C, the working
set's Gram matrix and its Cholesky factor, appended one row at a time).

It needs no feasible start: it begins at the unconstrained optimum v0 (or at v0 projected onto a guessed working
set whose multipliers are made >= 0 by dropping the negative ones, the warm start), and adds the most violated
constraint, stepping in the primal (along z, the part of the row's normal outside the working set's span) and in
the dual (the multipliers r) until the row is active, dropping a row whose multiplier reaches 0 on the way. Every
iterate is dual feasible, so the first primal-feasible one is the optimum. When the violated row depends on the
working set (z = 0) and no multiplier can decrease, the rows are infeasible: the row and the working set's rows
with r != 0 are a Farkas certificate (n_p = sum r_i n_i with r_i <= 0 on the inequalities).

Rows are handled in their "<=" form n_i v <= b_i with n_i = side_i c_i (side +1: the upper bound, -1: the lower);
equality rows (lb = ub) are always in the working set and their multipliers are free.
"""

from __future__ import annotations

import numba
import numpy as np

from pipeline.mpc.pldp import (
    STATUS_INFEASIBLE,
    STATUS_ITERATION_LIMIT,
    STATUS_OPTIMAL,
    _chol_append,
    _chol_append_solved,
    _dot,
    _gram_solve,
    _matvec_t,
)


@numba.njit(cache=True, inline="always")
def _refactor(C, K, w_idx, w_side, k, lg, nw, start, g_row):  # pragma: no cover - compiled
    """Rows nw[i] = side_i C[w_idx[i]] and the Cholesky factor of their Gram matrix (entries from K = C C^T);
    dependent rows are dropped. Returns the number kept (w_idx, w_side compacted). ``g_row`` (>= k,): scratch.

    Rows before ``start`` are kept as they are: row i of a Cholesky factor depends on rows 0..i only, so after the
    working set loses its row ``start`` (the rest moved up by one) the rows before it are already the factor's,
    bit for bit, and only the rows from ``start`` on are rebuilt (half the work on average)."""
    n = C.shape[1]
    kept = start
    for i in range(start, k):
        row, side = w_idx[i], w_side[i]
        for j in range(n):
            nw[kept, j] = side * C[row, j]
        for j in range(kept):
            g_row[j] = w_side[j] * side * K[w_idx[j], row]
        if _chol_append(lg, kept, g_row, K[row, row]):
            w_idx[kept], w_side[kept] = row, side
            kept += 1
    return kept


@numba.njit(cache=True, inline="always")
def _multipliers(nw, k, lg, v0, bw, lam, rhs, y):  # pragma: no cover - compiled
    """lam = (N N^T)^{-1} (N v0 - b) for the working set's rows N = nw[:k] and bounds bw (the optimum on W is
    v0 - N^T lam). ``rhs``, ``y`` (>= k,): scratch."""
    for i in range(k):
        rhs[i] = _dot(nw[i], v0) - bw[i]
    _gram_solve(lg, k, rhs, y, lam)


@numba.njit(cache=True, inline="always")
def _primal(nw, k, lam, v0, v):  # pragma: no cover - compiled
    """v = v0 - N^T lam: the optimum on the working set whose rows are nw[:k], for its multipliers lam (row by row:
    the inner loop over v's entries vectorises; each entry's sum in the order i = 0..k-1)."""
    for j in range(v.size):
        v[j] = v0[j]
    for i in range(k):
        lam_i = lam[i]
        for j in range(v.size):
            v[j] -= lam_i * nw[i, j]


@numba.njit(cache=True, inline="always")
def _remember(w_idx, w_side, k, factor_rows):  # pragma: no cover - compiled
    """Record that the factor's first k rows are those of (w_idx, w_side): factor_rows = [k, rows (cap), sides
    (cap)]."""
    cap = (factor_rows.size - 1) // 2
    factor_rows[0] = k
    factor_rows[1:1 + k] = w_idx[:k]
    factor_rows[1 + cap:1 + cap + k] = w_side[:k]


@numba.njit(cache=True)
def gi_work_size(m, n, entries):  # pragma: no cover - compiled
    """The size of :func:`gi_checked`'s float scratch ``work`` for m rows, n columns and a working set of
    ``entries`` entries (``w_idx.size``); its int64 scratch ``in_w`` has m."""
    return 7 * min(entries, n) + 3 * n + 2 * m


@numba.njit(cache=True, inline="always")
def gi_solve(C, CT, K, norms, lb, ub, v0, w_idx, w_side, k, max_iter, v, mult, lg, nw,
             factor_rows, work, in_w):  # pragma: no cover - compiled
    """Goldfarb-Idnani on min 1/2 |v - v0|^2, lb <= C v <= ub (C (m, n) and CT = C^T (n, m), K = C C^T (m, m) once
    per matrix: the Gram entries of the working set are read from it; ``norms`` (m,) = sqrt(diag K), also once;
    bounds +-1e300 for none).

    ``w_idx``, ``w_side`` (cap + 1,) start with the k rows guessed active (equality rows must be among them,
    side +1); they end with the final working set. ``v`` (n,) receives the solution, ``mult`` (cap,) the
    multipliers of the final working set in the kernel's convention (>= 0 on inequalities: side * multiplier of
    the row). Returns (status, iterations, k, bad): for STATUS_INFEASIBLE the working set holds the rows at fault
    (their certificate weights in ``mult``) and ``bad`` the violated row that could not be added.

    ``lg`` (cap, cap) and ``nw`` (cap, n), cap = min(w_idx.size, n), are the working set's Cholesky factor and
    rows, kept by the caller between solves; ``factor_rows`` (1 + 2 cap,) says which rows they hold (see
    :func:`_remember`). A warm start guesses the previous solve's final working set, in the same order: the rows
    the guess shares with the factor's, from the first, are not refactored (the same bits as a refactorisation:
    a factor's row depends only on the rows before it and on K), which saves the k^3 / 6 of rebuilding the guess.

    ``work`` (7 cap + 2 n + m floats; :func:`gi_checked` needs :func:`gi_work_size`, m + n more) and ``in_w`` (m,)
    int64: scratch, the caller's (a kernel that allocates nothing on its hot path passes views it borrowed,
    :mod:`pipeline.mpc.borrow`); every entry is written before it is read.
    """
    m, n = C.shape
    cap = min(w_idx.size, n)  # at most n independent rows
    k = min(k, cap)
    bw, lam, r, y, g = work[:cap], work[cap:2 * cap], work[2 * cap:3 * cap], work[3 * cap:4 * cap], \
        work[4 * cap:5 * cap]
    o = 5 * cap
    z, n_plus, cv_all = work[o:o + n], work[o + n:o + 2 * n], work[o + 2 * n:o + 2 * n + m]
    o += 2 * n + m
    g_row, rhs = work[o:o + cap], work[o + cap:o + 2 * cap]  # the scratch of _refactor and _multipliers
    for row in range(m):
        in_w[row] = 0
    # the guess's rows shared with the factor's, from the first (np.int64: a literal would compile _refactor twice,
    # see dense_kernel._solve_merged)
    first_changed = np.int64(0)
    while first_changed < min(k, factor_rows[0]) and factor_rows[1 + first_changed] == w_idx[first_changed] \
            and factor_rows[1 + cap + first_changed] == w_side[first_changed]:
        first_changed += 1
    factor_rows[0] = 0  # until the solve ends: a factor being changed holds no known rows
    # the guessed working set, made dual feasible: drop the negative inequality multipliers until none is left
    while True:
        k = _refactor(C, K, w_idx, w_side, k, lg, nw, first_changed, g_row)
        for i in range(k):
            bw[i] = w_side[i] * (ub[w_idx[i]] if w_side[i] > 0 else lb[w_idx[i]])
        _multipliers(nw, k, lg, v0, bw, lam, rhs, y)
        kept = np.int64(0)  # every negative one at once: one refactorisation a round (usually one or two rounds)
        first_changed = -1
        for i in range(k):
            if lb[w_idx[i]] == ub[w_idx[i]] or lam[i] >= 0.0:
                w_idx[kept], w_side[kept] = w_idx[i], w_side[i]
                kept += 1
            elif first_changed < 0:
                first_changed = i
        if kept == k:
            break
        k = kept
    _primal(nw, k, lam, v0, v)
    for i in range(k):
        in_w[w_idx[i]] = 1
    iterations = 0
    status = STATUS_ITERATION_LIMIT
    bad = -1
    while iterations < max_iter:
        # the most violated row, by its distance (violation / |c|)
        p, p_side, p_val = -1, 0, 0.0
        vnorm = np.sqrt(_dot(v, v))
        _matvec_t(CT, v, cv_all)
        for row in range(m):
            if in_w[row] or norms[row] == 0.0 and lb[row] <= 0.0 <= ub[row]:
                continue
            if norms[row] == 0.0:  # 0 outside its interval: no v satisfies it (dividing by a tiny norm instead
                if p_val < np.inf:  # overflows past |bound| ~ 1e8 and then compares inf with inf); the first wins
                    p, p_side, p_val = row, 1 if ub[row] < 0.0 else -1, np.inf
                continue
            if lb[row] <= cv_all[row] <= ub[row]:  # inside: neither test below can pass (a division by the
                continue  # same norm keeps the order), so skip their three divisions
            norm = norms[row]
            cv = cv_all[row] / norm  # distances, so that a row's scale does not change its tolerance
            hi, lo = ub[row] / norm, lb[row] / norm
            if cv - hi > 1e-11 * (1.0 + vnorm) + 1e-12 * abs(hi):
                if cv - hi > p_val:
                    p, p_side, p_val = row, 1, cv - hi
            elif lo - cv > 1e-11 * (1.0 + vnorm) + 1e-12 * abs(lo):
                if lo - cv > p_val:
                    p, p_side, p_val = row, -1, lo - cv
        if p < 0:
            status = STATUS_OPTIMAL
            break
        iterations += 1
        for j in range(n):
            n_plus[j] = p_side * C[p, j]
        b_plus = p_side * (ub[p] if p_side > 0 else lb[p])
        lam_plus = 0.0
        while True:  # until row p is active (or proven infeasible)
            for i in range(k):
                g[i] = w_side[i] * p_side * K[w_idx[i], p]
            _gram_solve(lg, k, g, y, r)
            _primal(nw, k, r, n_plus, z)  # z = n_plus - N^T r
            zz = _dot(z, n_plus)
            t1, drop = np.inf, np.int64(-1)  # the dual step: the first inequality multiplier to reach 0
            for i in range(k):
                if r[i] > 1e-14 and lb[w_idx[i]] != ub[w_idx[i]]:
                    t = lam[i] / r[i]
                    if t < t1:
                        t1, drop = t, i
            dependent = zz <= 1e-12 * _dot(n_plus, n_plus)
            if dependent and drop < 0:
                status, bad = STATUS_INFEASIBLE, p
                _remember(w_idx, w_side, k, factor_rows)
                j = 0
                for i in range(k):  # the certificate: n_p = sum r_i n_i, r_i <= 0 on the inequalities
                    if abs(r[i]) > 1e-12:
                        w_idx[j], w_side[j], mult[j] = w_idx[i], w_side[i], -r[i]
                        j += 1
                return status, iterations, j, bad
            t2 = np.inf if dependent else (_dot(n_plus, v) - b_plus) / zz
            t = min(t1, t2)
            if not dependent:
                for j in range(n):
                    v[j] -= t * z[j]
            for i in range(k):
                lam[i] -= t * r[i]
            lam_plus += t
            if t2 <= t1:  # row p is active: it joins the working set
                joined = False
                if k < cap:  # y = L^{-1} g from the last _gram_solve: the factor's new row, without solving again
                    for j in range(n):
                        nw[k, j] = n_plus[j]
                    joined = _chol_append_solved(lg, k, y, K[p, p])
                if not joined:  # numerically dependent after all: its multiplier would be lost, so give up
                    _remember(w_idx, w_side, k, factor_rows)
                    status = STATUS_ITERATION_LIMIT
                    for i in range(k):
                        mult[i] = lam[i]
                    return status, iterations, k, p
                w_idx[k], w_side[k], lam[k], bw[k] = p, p_side, lam_plus, b_plus
                in_w[p] = 1
                k += 1
                break
            # a multiplier reached 0 first: that row leaves, the factor of the rows after it is rebuilt
            in_w[w_idx[drop]] = 0
            for i in range(drop, k - 1):
                w_idx[i], w_side[i], lam[i], bw[i] = w_idx[i + 1], w_side[i + 1], lam[i + 1], bw[i + 1]
            kept = _refactor(C, K, w_idx, w_side, k - 1, lg, nw, drop, g_row)
            if kept < k - 1:  # a row turned dependent once another left (rounding): lam and bw no longer line up
                _remember(w_idx, w_side, kept, factor_rows)  # with w_idx; give up (the caller's check fails)
                return STATUS_ITERATION_LIMIT, iterations, kept, p
            k = kept
    if status == STATUS_OPTIMAL and k > 0:
        # The optimum on the final working set from its factor, refined once (the multipliers carried through
        # the dual steps drift by rounding; with tens of rows the Gram matrix is ill-conditioned). With no dual
        # step, lam and v are already that optimum, bit for bit (the same factor, bounds and products).
        if iterations > 0:
            _multipliers(nw, k, lg, v0, bw, lam, rhs, y)
            _primal(nw, k, lam, v0, v)
        for i in range(k):
            g[i] = _dot(nw[i], v) - bw[i]
        _gram_solve(lg, k, g, y, r)
        _primal(nw, k, r, v, v)
        for i in range(k):
            lam[i] += r[i]
    for i in range(k):
        mult[i] = lam[i]
    _remember(w_idx, w_side, k, factor_rows)
    return status, iterations, k, bad


@numba.njit(cache=True, inline="always")  # (inlined: its call cost ~10 % of a 16-variable solve)
def gi_checked(C, CT, K, norms, lb, ub, v0, w_idx, w_side, k, max_iter, v, mult, lg, nw,
               factor_rows, work, in_w):  # pragma: no cover - compiled
    """:func:`gi_solve`, its optimum checked, the KKT conditions of the least-distance problem: every row's distance
    to its interval within 1e-9 (1 + |v| + |bound| / |c|) (a row's scale does not matter), every inequality
    multiplier >= -1e-9 of the largest, and stationarity v = v0 - sum lam_i n_i to 1e-9 (1 + |v0|) (a multiplier
    lost on the way fails it). False if not (an ill-conditioned working set: the caller falls back to the elastic
    primal start). Returns (ok, status, iterations, k). ``work`` (:func:`gi_work_size` floats) and ``in_w`` (m,)
    int64: scratch, as :func:`gi_solve`'s."""
    status, iterations, k, _ = gi_solve(C, CT, K, norms, lb, ub, v0, w_idx, w_side, k, max_iter, v, mult, lg, nw,
                                        factor_rows, work, in_w)
    if status != STATUS_OPTIMAL:
        return False, status, iterations, k
    if k == 0 and iterations == 0:  # v = v0 (a copy), no multiplier, and gi_solve's scan found every row within a
        return True, status, iterations, k  # tighter tolerance than below (zero rows: 0 inside their interval)
    n = C.shape[1]
    largest = 1.0
    for i in range(k):
        largest = max(largest, abs(mult[i]))
    for i in range(k):
        if lb[w_idx[i]] != ub[w_idx[i]] and mult[i] < -1e-9 * largest:
            return False, status, iterations, k
    vnorm = np.sqrt(_dot(v, v))
    m = C.shape[0]
    o = gi_work_size(m, n, w_idx.size) - m - n  # after gi_solve's part of the scratch
    cv_all, res = work[o:o + m], work[o + m:o + m + n]
    _matvec_t(CT, v, cv_all)
    for row in range(m):
        norm = norms[row]
        if norm == 0.0:
            if lb[row] > 0.0 or ub[row] < 0.0:
                return False, status, iterations, k
            continue
        if lb[row] <= cv_all[row] <= ub[row]:  # inside: the tests below cannot fail (as in gi_solve's scan)
            continue
        cv, hi, lo = cv_all[row] / norm, ub[row] / norm, lb[row] / norm
        if cv - hi > 1e-9 * (1.0 + vnorm + abs(hi)) or lo - cv > 1e-9 * (1.0 + vnorm + abs(lo)):
            return False, status, iterations, k
    for j in range(n):
        res[j] = v[j] - v0[j]
    for i in range(k):  # row by row (vectorised), each entry's sum in the order i = 0..k-1
        weight = mult[i] * w_side[i]
        for j in range(n):
            res[j] += weight * C[w_idx[i], j]
    residual = 0.0
    for j in range(n):
        residual = max(residual, abs(res[j]))
    if residual > 1e-9 * (1.0 + np.sqrt(_dot(v0, v0))):
        return False, status, iterations, k
    return True, status, iterations, k
