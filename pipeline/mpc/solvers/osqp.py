"""OSQP (ADMM, sparse matrices), at eps 1e-7 without polishing."""

from __future__ import annotations

import numpy as np


def osqp_solve(Q: np.ndarray, p: np.ndarray, A: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """OSQP on the QP, set up anew (eps_abs = eps_rel = 1e-7, no polishing, at most 20 000 iterations)."""
    import osqp
    import scipy.sparse as sp

    prob = osqp.OSQP()
    prob.setup(sp.csc_matrix(np.triu(Q)), p, sp.csc_matrix(A), lb, ub, verbose=False, eps_abs=1e-7, eps_rel=1e-7,
               polishing=False, max_iter=20000)
    return np.asarray(prob.solve().x)
