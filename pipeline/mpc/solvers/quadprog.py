"""quadprog (Goldfarb-Idnani dual active set): the exact reference solver of the walks and the benchmark."""

from __future__ import annotations

import numpy as np


def quadprog_solve(Q: np.ndarray, p: np.ndarray, A: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                   factor: np.ndarray | None = None) -> np.ndarray:
    """The exact reference: quadprog (Goldfarb-Idnani dual active set) on the doubled one-sided constraints.

    ``factor``: R^{-1} with Q = R^T R (quadprog's ``factorized=True``). Raises ``ValueError`` if infeasible.
    """
    import quadprog

    C = np.vstack([A, -A]).T
    b = np.concatenate([lb, -ub])
    try:
        if factor is not None:
            return quadprog.solve_qp(factor, -p, C, b, 0, True)[0]
        return quadprog.solve_qp(Q, -p, C, b, 0)[0]
    except ValueError as exc:
        raise ValueError(f"QP infeasible for quadprog: {exc}") from None
