"""DAQP (dual active set, double-sided constraints)."""

from __future__ import annotations

import numpy as np


def daqp_solve(Q: np.ndarray, p: np.ndarray, A: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """DAQP on the QP; ``ValueError`` with its exit flag if it fails."""
    import daqp

    x, _, exitflag, _ = daqp.solve(Q, p, A, ub, lb)
    if exitflag < 0:
        raise ValueError(f"daqp exit flag {exitflag}")
    return np.asarray(x)
