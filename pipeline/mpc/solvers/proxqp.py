"""ProxQP (proxsuite, dense backend), cold or warm-started from the previous QP's solution."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def proxqp_solver(warm: bool) -> Callable:
    """ProxQP (dense, eps_abs 1e-6) as ``solve(Q, p, A, lb, ub) -> u``; warm: initialised with the previous QP's
    primal and dual (A changes every QP, so each QP is set up anew; proxsuite's ``update`` is not used: it crashed
    here with partial arguments). ``solve.state`` is the dict of what the warm start carries (``x``, ``z``)."""
    import proxsuite

    previous: dict = {}

    def solve(Q, p, A, lb, ub):  # noqa: D401
        qp = proxsuite.proxqp.dense.QP(p.size, 0, lb.size)
        # 1e-6: at 1e-9 ProxQP stops converging on the QPs right after a push (10^5-10^6 inner iterations).
        qp.settings.eps_abs = 1e-6
        qp.settings.max_iter = 10000
        qp.settings.verbose = False
        qp.init(Q, p, None, None, A, lb, ub)
        if warm and previous:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
            qp.solve(previous["x"], np.zeros(0), previous["z"])
        else:
            qp.solve()
        x = np.array(qp.results.x)
        if warm:
            previous["x"], previous["z"] = x, np.array(qp.results.z)
        return x

    solve.state = previous
    return solve


def proxqp_solve(Q: np.ndarray, p: np.ndarray, A: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """ProxQP cold on one QP."""
    return proxqp_solver(False)(Q, p, A, lb, ub)
