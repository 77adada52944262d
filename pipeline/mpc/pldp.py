"""PLDP: the Primal Least Distance Problem active-set solver of Dimitrov, Wieber, Stasse, Ferreau, Diedam (2009).

A QP  min 1/2 u^T Q u + p^T u  s.t.  lb <= A u <= ub  becomes, with Q = L L^T and v = L^T u (paper (17)-(20)),
the least distance problem  min 1/2 |v - v0|^2  s.t.  lb <= C v <= ub,  v0 = -L^{-1} p,  C = A L^{-T}.
For the walking LMPC, A_k = D_k G with G = blockdiag(P_zu, P_zu) constant and D_k two non-zeros per row, so
M = G L^{-T} is computed once per walk (offline) and every row of C_k is a combination of two rows of M:
forming C_k costs 2 m n flops instead of m n^2.

Primal active set in the range space of the active constraints (compiled with numba):

* the working set W holds active constraints with their side (upper or lower bound: double-sided rows are
  handled natively, never doubled); the Gram matrix C_W C_W^T has a Cholesky factor that is *updated* when a
  constraint enters (a forward substitution, k^2/2 flops, plus k n for the new Gram row), never refactorised;
* one iteration: multipliers from (C_W C_W^T) lam = C_W v0 - b_W (k^2 flops), the working-set optimum
  v* = v0 - C_W^T lam (k n), the direction d = v* - v, the ratio test over the other rows (C d = D (M d): n^2
  + 2 m flops), a step to the first blocking constraint, which enters W (its Gram row: k n). About
  n^2 + 2 k n + k^2 flops: ~26 kflop for n = m = 150 and k = 10, ~36 kflop for k = 40 (the counted flop: one
  multiply-add, as in the paper). At the end, the iterate is projected onto the active equalities twice
  (iterative refinement): with tens of active rows the Gram matrix is ill-conditioned and it would miss them by
  ~1e-6;
* paper mode (``exact=False``): no removal, multipliers are not checked; the iterate stays feasible, so an
  iteration limit returns a feasible, possibly sub-optimal point;
* exact mode (``exact=True``): at a working-set optimum the multipliers are checked and the most negative one
  leaves W (the Cholesky factor is then rebuilt from W: removals are rare);
* feasible start for any state: A u = (lb + ub) / 2 (every row at the middle of its interval; for the LMPC, the
  ZMP at the centre of every support rectangle), solved through P_zu, which is invertible (lower triangular with
  a non-zero diagonal); warm start: the previous solution shifted by one sample with the previous active set,
  moved towards the centre point just enough to be feasible if the shift is not.

``solve_qp`` is the general entry for one QP of that form (the factor of Q is cached per Q).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg

STATUS_OPTIMAL = 0
STATUS_ITERATION_LIMIT = 1
FEASIBILITY_TOL = 1e-9


class InfeasibleQPError(ValueError):
    """The constraints of the QP cannot all hold."""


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
def _ldp(M, d_index, d_coef, lb, ub, v0, v, mv, w_idx, w_side, n_w, max_iter, exact, tol, lg, cw):  # pragma: no cover
    """Primal active set for min 1/2|v - v0|^2, lb <= C v <= ub, C = D M (row r of C is
    d_coef[r, 0] M[d_index[r, 0]] + d_coef[r, 1] M[d_index[r, 1]]), from the feasible v and the working set W.

    C is never formed: C x = D (M x); ``mv`` is M v. v, w_idx, w_side are updated in place. ``lg`` (cap, cap)
    and ``cw`` (cap, n) are work arrays (the Gram factor and the working-set rows), allocated once by the caller:
    at 180 kB each, allocating them per call costs page faults. Returns (status, iterations, n_w).
    """
    m = d_index.shape[0]
    n = M.shape[1]
    cap = min(m, n)
    cwv0 = np.empty(cap)
    bw = np.empty(cap)
    lam = np.empty(cap)
    y = np.empty(cap)
    g_row = np.empty(cap)
    in_w = np.zeros(m, dtype=np.bool_)
    vstar = np.empty(n)
    d = np.empty(n)
    cv = np.empty(m)
    for r in range(m):
        cv[r] = d_coef[r, 0] * mv[d_index[r, 0]] + d_coef[r, 1] * mv[d_index[r, 1]]

    def add(row, side, k):
        a, b = d_index[row, 0], d_index[row, 1]
        ca, cb = d_coef[row, 0], d_coef[row, 1]
        diag = 0.0
        acc = 0.0
        for j in range(n):
            x = ca * M[a, j] + cb * M[b, j]
            cw[k, j] = x
            diag += x * x
            acc += x * v0[j]
        for i in range(k):
            g = 0.0
            for j in range(n):
                g += cw[i, j] * cw[k, j]
            g_row[i] = g
        if not _chol_append(lg, k, g_row, diag):
            return False
        cwv0[k] = acc
        bw[k] = ub[row] if side > 0 else lb[row]
        return True

    k = 0
    for i in range(n_w):
        if add(w_idx[i], w_side[i], k):
            w_idx[k] = w_idx[i]
            w_side[k] = w_side[i]
            in_w[w_idx[k]] = True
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
        for j in range(n):
            vstar[j] = v0[j]
        for i in range(n_w):
            li = lam[i]
            for j in range(n):
                vstar[j] -= li * cw[i, j]
        dn = 0.0
        for j in range(n):
            d[j] = vstar[j] - v[j]
            dn += d[j] * d[j]
        block = -1
        if dn > 1e-28:
            md = M @ d
            alpha = 1.0
            block_side = 0
            for r in range(m):
                if in_w[r]:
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
            for r in range(m):
                cv[r] += alpha * (d_coef[r, 0] * md[d_index[r, 0]] + d_coef[r, 1] * md[d_index[r, 1]])
        if block >= 0:
            if n_w < cap and add(block, block_side, n_w):
                w_idx[n_w] = block
                w_side[n_w] = block_side
                in_w[block] = True
                n_w += 1
            continue
        if not exact:  # the paper's mode: multipliers are not checked
            status = STATUS_OPTIMAL
            break
        worst = -1
        worst_val = -tol
        for i in range(n_w):
            val = w_side[i] * lam[i]
            if val < worst_val:
                worst_val = val
                worst = i
        if worst < 0:
            status = STATUS_OPTIMAL
            break
        in_w[w_idx[worst]] = False
        for i in range(worst, n_w - 1):
            w_idx[i] = w_idx[i + 1]
            w_side[i] = w_side[i + 1]
        old = n_w - 1
        k = 0
        for i in range(old):  # removal: rebuild the factor of the smaller working set
            if add(w_idx[i], w_side[i], k):
                w_idx[k] = w_idx[i]
                w_side[k] = w_side[i]
                k += 1
        n_w = k
    # Final projection onto the active equalities, twice (iterative refinement): with tens of active rows the
    # Gram matrix is ill-conditioned and the iterate misses them by ~1e-6 otherwise (2 (2 k n + k^2) flops).
    for _ in range(2):
        for i in range(n_w):
            acc = -bw[i]
            for j in range(n):
                acc += cw[i, j] * v[j]
            g_row[i] = acc
        _gram_solve(lg, n_w, g_row, y, lam)
        for i in range(n_w):
            li = lam[i]
            for j in range(n):
                v[j] -= li * cw[i, j]
    return status, iterations, n_w


@numba.njit(cache=True)
def _walk_solve(M, Linv, LinvT, H, S, p, d_index, d_coef, lb, ub, v_prev, prev_idx, prev_side, n_prev, per_block,
                use_warm, max_iter, exact, tol, lg, cw):  # pragma: no cover - compiled
    """The whole online work of one walk QP: v0, a feasible start (warm or centre), the LDP, u."""
    m, n = d_index.shape[0], M.shape[1]
    v0 = -(Linv @ p)
    w_idx = np.empty(min(m, n), dtype=np.int64)
    w_side = np.empty(min(m, n), dtype=np.int64)
    n_w = 0
    started = False
    if use_warm:
        v = S @ v_prev
        mv = M @ v
        started = True
        for r in range(m):
            c = d_coef[r, 0] * mv[d_index[r, 0]] + d_coef[r, 1] * mv[d_index[r, 1]]
            if c < lb[r] - tol or c > ub[r] + tol:
                started = False
                break
        if started:  # the shifted previous solution is feasible: keep its active set, shifted too
            for i in range(n_prev):
                row = prev_idx[i]
                if row % per_block == 0:
                    continue  # its sample left the horizon
                row -= 1
                c = d_coef[row, 0] * mv[d_index[row, 0]] + d_coef[row, 1] * mv[d_index[row, 1]]
                bound = ub[row] if prev_side[i] > 0 else lb[row]
                if abs(c - bound) <= 1e-9 * (1.0 + abs(bound)):
                    w_idx[n_w] = row
                    w_side[n_w] = prev_side[i]
                    n_w += 1
    if not started:
        # Centre point: D z = (lb + ub)/2; the two rows of a sample share two columns (a 2x2 system); v_c = H z.
        half = m // 2
        z = np.zeros(n)
        for r in range(half):
            r2 = r + half
            a, b = d_index[r, 0], d_index[r, 1]
            m1, m2 = 0.5 * (lb[r] + ub[r]), 0.5 * (lb[r2] + ub[r2])
            det = d_coef[r, 0] * d_coef[r2, 1] - d_coef[r, 1] * d_coef[r2, 0]
            z[a] = (m1 * d_coef[r2, 1] - m2 * d_coef[r, 1]) / det
            z[b] = (d_coef[r, 0] * m2 - d_coef[r2, 0] * m1) / det
        v_center = H @ z
        if use_warm:
            # The shift is infeasible: the point of [v_center, v_shift] closest to v_shift that is feasible.
            mvc = M @ v_center
            t = 1.0
            for r in range(m):
                ci = d_coef[r, 0] * mvc[d_index[r, 0]] + d_coef[r, 1] * mvc[d_index[r, 1]]
                cs = d_coef[r, 0] * mv[d_index[r, 0]] + d_coef[r, 1] * mv[d_index[r, 1]]
                dd = cs - ci
                if dd > 1e-14:
                    t = min(t, (ub[r] - ci) / dd)
                elif dd < -1e-14:
                    t = min(t, (lb[r] - ci) / dd)
            t = max(t, 0.0)
            for j in range(n):
                v[j] = v_center[j] + t * (v[j] - v_center[j])
            for j in range(mv.size):
                mv[j] = mvc[j] + t * (mv[j] - mvc[j])
        else:
            v = v_center
            mv = M @ v
    status, iterations, n_w = _ldp(M, d_index, d_coef, lb, ub, v0, v, mv, w_idx, w_side, n_w, max_iter, exact, tol,
                                   lg, cw)
    u = LinvT @ v
    return u, v, w_idx[:n_w].copy(), w_side[:n_w].copy(), status, iterations


@dataclass
class Solution:
    """A PLDP result: u, the active set (row indices and sides +1 upper / -1 lower), iterations, status."""

    u: np.ndarray
    active: np.ndarray
    sides: np.ndarray
    iterations: int
    status: int


class WalkSolver:
    """PLDP for the sequence of QPs of one walk: constant Q and G (A_k = D_k G), warm start between instants.

    Offline (once per walk): L = chol(Q), M = G L^{-T}, L^{-1}, L^{-T}, the centre map H = L^T G^{-1} and the
    shift map S = L^T (shift by one sample) L^{-T}. Online: everything in one compiled call.

    Args:
        Q: (n, n) constant Hessian; G: (n, n) the constant part of the constraint matrices (blockdiag(P_zu, P_zu)).
        exact: constraint removal with multiplier check (exact) or the paper's no-removal mode.
        max_iter: iteration limit per QP (None: 4 n, in practice never reached).
        warm: start from the previous solution shifted by one sample, with its active set.
    """

    def __init__(self, Q: np.ndarray, G: np.ndarray, *, exact: bool = False, max_iter: int | None = None,
                 warm: bool = True, tol: float = 1e-10):
        n = Q.shape[0]
        self.L = np.linalg.cholesky(Q)
        self.Linv = np.ascontiguousarray(scipy.linalg.solve_triangular(self.L, np.eye(n), lower=True))
        self.LinvT = np.ascontiguousarray(self.Linv.T)
        self.M = np.ascontiguousarray(G @ self.LinvT)
        self.H = np.ascontiguousarray(self.L.T @ np.linalg.inv(G))
        per_axis = n // 2
        shift = np.zeros((n, n))
        for a in range(2):
            o = a * per_axis
            shift[o + np.arange(per_axis - 1), o + np.arange(1, per_axis)] = 1.0
            shift[o + per_axis - 1, o + per_axis - 1] = 1.0
        self.S = np.ascontiguousarray(self.L.T @ shift @ self.LinvT)
        self.n, self.per_block = n, per_axis
        self.exact, self.warm, self.tol = exact, warm, tol
        self.max_iter = max_iter or 4 * n
        self._lg = np.empty((n, n))
        self._cw = np.empty((n, n))
        self.reset()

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
        u, v, idx, side, status, iterations = _walk_solve(
            self.M, self.Linv, self.LinvT, self.H, self.S, p, d_index, d_coef, lb, ub, self._v_prev, self._prev_idx,
            self._prev_side, self._prev_idx.size, self.per_block, self.warm and self._has_prev, self.max_iter,
            self.exact, self.tol, self._lg, self._cw)
        self._v_prev, self._prev_idx, self._prev_side, self._has_prev = v, idx, side, True
        return Solution(u, idx, side, int(iterations), int(status))


# ---------------------------------------------------------------------------------------------- general entry
_FACTORS: dict[str, np.ndarray] = {}


def _factor(Q: np.ndarray) -> np.ndarray:
    key = hashlib.sha1(np.ascontiguousarray(Q).tobytes()).hexdigest() + str(Q.shape)
    L = _FACTORS.get(key)
    if L is None:
        try:
            L = np.linalg.cholesky(Q)
        except np.linalg.LinAlgError:
            raise ValueError("Q must be symmetric positive definite") from None
        if len(_FACTORS) > 32:
            _FACTORS.clear()
        _FACTORS[key] = L
    return L


def _phase_one(A: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """A feasible u by linear programming (slow path for QPs without a known feasible point)."""
    from scipy.optimize import linprog

    res = linprog(np.zeros(A.shape[1]), A_ub=np.vstack([A, -A]), b_ub=np.concatenate([ub, -lb]),
                  bounds=[(None, None)] * A.shape[1], method="highs")
    if res.status != 0:
        raise InfeasibleQPError(f"the constraints lb <= A u <= ub cannot all hold ({res.message})")
    return res.x


def solve_qp(Q, p, A, lb, ub, *, warm_start=None, max_iter: int | None = None, exact: bool = True,
             return_solution: bool = False):
    """Solve min 1/2 u^T Q u + p^T u s.t. lb <= A u <= ub with PLDP; returns u (n,).

    The factor of Q is computed once and cached per Q. Starting point: ``warm_start`` if it is feasible, else
    A u = (lb + ub)/2 when A is square and invertible, else a phase-one linear program. An infeasible QP raises
    :class:`InfeasibleQPError`; ``max_iter`` stops early at a feasible point.
    """
    Q, p, A = (np.asarray(x, dtype=np.float64) for x in (Q, p, A))
    lb, ub = np.asarray(lb, dtype=np.float64), np.asarray(ub, dtype=np.float64)
    n = p.size
    if Q.shape != (n, n) or A.ndim != 2 or A.shape[1] != n or lb.shape != (A.shape[0],) or ub.shape != lb.shape:
        raise ValueError(f"shapes do not match: Q {Q.shape}, p {p.shape}, A {A.shape}, lb {lb.shape}, ub {ub.shape}")
    for name, x in (("Q", Q), ("p", p), ("A", A)):
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} has non-finite entries")
    if np.any(np.isnan(lb)) or np.any(np.isnan(ub)) or np.any(lb > ub):
        raise InfeasibleQPError("some lower bounds exceed their upper bounds (or are NaN)")
    L = _factor(Q)
    C = np.ascontiguousarray(scipy.linalg.solve_triangular(L, A.T, lower=True).T)
    v0 = -scipy.linalg.solve_triangular(L, p, lower=True)
    start = None
    if warm_start is not None:
        u0 = np.asarray(warm_start, dtype=np.float64)
        r = A @ u0
        if np.all(r >= lb - 1e-9) and np.all(r <= ub + 1e-9):
            start = u0
    if start is None and A.shape[0] == n and np.all(np.isfinite(lb)) and np.all(np.isfinite(ub)):
        try:
            start = np.linalg.solve(A, 0.5 * (lb + ub))
        except np.linalg.LinAlgError:
            start = None
    if start is None:
        start = _phase_one(A, np.where(np.isfinite(lb), lb, -1e12), np.where(np.isfinite(ub), ub, 1e12))
    v = np.ascontiguousarray(L.T @ start)
    cap = min(C.shape)
    w_idx, w_side = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
    lb_c = np.where(np.isfinite(lb), lb, -1e300)
    ub_c = np.where(np.isfinite(ub), ub, 1e300)
    rows = np.arange(A.shape[0], dtype=np.int32)
    d_index = np.stack([rows, rows], axis=1)
    d_coef = np.zeros((A.shape[0], 2))
    d_coef[:, 0] = 1.0  # C = I C: the generic case of the walk's C = D M
    status, iterations, n_w = _ldp(C, d_index, d_coef, lb_c, ub_c, v0, v, C @ v, w_idx, w_side, 0,
                                   max_iter or 10 * (n + A.shape[0]), exact, 1e-10, np.empty((cap, cap)),
                                   np.empty((cap, n)))
    u = scipy.linalg.solve_triangular(L.T, v, lower=False)
    if return_solution:
        return Solution(u, w_idx[:n_w].copy(), w_side[:n_w].copy(), int(iterations), int(status))
    return u
