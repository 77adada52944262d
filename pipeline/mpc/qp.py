"""The QP of the benchmark and its formulas, in one place:

    minimise 0.5 u^T Q u + p^T u   subject to   lb <= A u <= ub

(u (n,), m double-sided rows). :class:`QP` is one instance; :func:`objective`, :func:`active_sides` and
:func:`violation` are the formulas every solver's result is measured with (vectorised over the K QPs of a walk
where it helps).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ACTIVE_TOL = 1e-7
"""Relative tolerance of :func:`active_sides` for an exact solution."""


@dataclass(frozen=True, eq=False)
class QP:
    """One QP: ``Q`` (n, n) Hessian, ``p`` (n,) linear term, ``A`` (m, n), ``lb``, ``ub`` (m,) bounds of A u.

    ``D_index`` (m, 2) int32 and ``D_coef`` (m, 2): the two non-zeros of every row of D with A = D G (the LMPC's
    constraint rows, :meth:`pipeline.mpc.lmpc.LMPC.qp`; None for QPs without that structure).
    """

    Q: np.ndarray
    p: np.ndarray
    A: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    D_index: np.ndarray | None = None
    D_coef: np.ndarray | None = None


def objective(Q: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray | float:
    """0.5 u^T Q u + p^T u: of one QP (p, u (n,): a float) or of K QPs with the same Q (p, u (K, n): (K,))."""
    u, p = np.asarray(u, dtype=np.float64), np.asarray(p, dtype=np.float64)
    if u.ndim == 1:
        return float(objective(Q, p[None, :], u[None, :])[0])
    if u.ndim != 2 or p.shape != u.shape or Q.shape != (u.shape[1], u.shape[1]):
        raise ValueError(f"objective needs Q (n, n) and p, u both (n,) or (K, n), got {Q.shape}, {p.shape}, {u.shape}")
    return 0.5 * np.einsum("kn,nm,km->k", u, Q, u) + np.einsum("kn,kn->k", p, u)


def active_sides(A: np.ndarray, lb: np.ndarray, ub: np.ndarray, u: np.ndarray, tol: float = ACTIVE_TOL) -> np.ndarray:
    """(m,) +1 where A u is at its upper bound, -1 at its lower bound, 0 otherwise (relative tolerance)."""
    r = A @ u
    scale = 1.0 + np.maximum(np.abs(lb), np.abs(ub))
    return np.where(np.abs(r - ub) <= tol * scale, 1, np.where(np.abs(r - lb) <= tol * scale, -1, 0)).astype(np.int8)


def violation(A: np.ndarray, lb: np.ndarray, ub: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(K,) the largest constraint violation max(lb - A u, A u - ub, 0) of each of K QPs: A (K, m, n), lb, ub
    (K, m), u (K, n)."""
    r = np.einsum("kmn,kn->km", A, u)
    return np.maximum(np.maximum(lb - r, r - ub), 0.0).max(axis=1)
