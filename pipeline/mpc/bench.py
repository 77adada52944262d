"""The solver benchmark on recorded walks: PLDP (cold, warm, warm with 2 iterations, exact) against quadprog
(plain and with the Hessian factor precomputed), DAQP, ProxQP (cold and warm-started) and OSQP, every solver on
every QP of every walk, in one run, through their own Python APIs.

Per solver: mean, median, p99 and max time per QP, the ratio to quadprog, the objective gap and the largest
constraint violation against the exact solution, and the number of active constraints against the exact
active set.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from pipeline.mpc.dense import solve_qp
from pipeline.mpc.pldp import WalkSolver
from pipeline.mpc.qp import QP, active_sides, objective, violation
from pipeline.mpc.solvers.daqp import daqp_solve
from pipeline.mpc.solvers.osqp import osqp_solve
from pipeline.mpc.solvers.proxqp import proxqp_solver
from pipeline.mpc.solvers.quadprog import quadprog_solve
from pipeline.mpc.walks import RecordedWalk, WalkSpec, run_walk


@dataclass
class SolverRun:
    name: str
    times: np.ndarray  # (K,) s, the first (single-pass) solve of every QP
    solutions: np.ndarray  # (K, n)
    best_times: np.ndarray | None = None  # (K,) s, the fastest of the repeats of every QP (from the same state)


@dataclass(frozen=True, eq=False)
class Quality:
    """Per QP (K,) of one solver's run against the exact solution: ``gap`` the relative objective gap,
    ``violation`` the largest constraint violation, ``active_diff`` the number of active constraints (tolerance
    1e-6) minus the exact one, ``active_exact`` the exact number."""

    gap: np.ndarray
    violation: np.ndarray
    active_diff: np.ndarray
    active_exact: np.ndarray


@dataclass(frozen=True, eq=False)
class ClosedLoopDrift:
    """A walk re-run with PLDP in the loop against the exact walk (:func:`closed_loop_drift`): distances in m,
    per QP of the loop (K,) the exact number of active constraints and PLDP's minus it."""

    max_iter: int | None
    max_com_m: float
    final_com_m: float
    max_zmp_m: float
    p95_zmp_m: float
    mean_zmp_m: float
    active_diff_min: int
    active_diff_max: int
    active_exact: np.ndarray
    active_diff: np.ndarray

    def summary(self) -> dict:
        """The scalar fields, in field order (the report's row)."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if not isinstance(getattr(self, f.name), np.ndarray)}


class Stateful:
    """A warm-started solver's call ``fn(k)`` with ``snapshot()`` / ``restore(state)`` of what it carries from one
    QP to the next, so that a QP can be re-solved from the same state when timing repeats."""

    def __init__(self, fn: Callable, snapshot: Callable, restore: Callable):
        self.fn, self.snapshot, self.restore = fn, snapshot, restore

    def __call__(self, k: int):
        return self.fn(k)


def warm_up(Q: np.ndarray, G: np.ndarray | None) -> None:
    """Compile and load every solver once on a throw-away QP, so that no solver pays that inside the timings."""
    n = Q.shape[0]
    A = G if G is not None else np.eye(n)
    lb, ub, p = -np.ones(n), np.ones(n), np.ones(n)
    quadprog_solve(Q, p, A, lb, ub)
    daqp_solve(Q, p, A, lb, ub)
    osqp_solve(Q, p, A, lb, ub)
    proxqp_solver(False)(Q, p, A, lb, ub)
    solve_qp(Q, p, A, lb, ub)
    if G is not None:
        rows = np.arange(n // 2)
        d_index = np.concatenate([np.stack([rows, rows + n // 2], 1)] * 2).astype(np.int64)
        d_coef = np.concatenate([np.tile([1.0, 0.0], (n // 2, 1)), np.tile([0.0, 1.0], (n // 2, 1))])
        for kw in (dict(exact=True, warm=False), dict(exact=False, warm=True, max_iter=2)):
            s = WalkSolver(Q, G, **kw)
            s.solve(p, d_index, d_coef, lb, ub)
            s.solve(p, d_index, d_coef, lb, ub)


def solver_functions(walk: RecordedWalk) -> dict[str, Callable]:
    """Solvers for one walk: each takes the QP index k and returns u. Walk-aware PLDP needs the LMPC fields."""
    Q = walk.Q
    R_inv = np.linalg.inv(np.linalg.cholesky(Q).T)  # Q = R^T R with R = L^T
    funcs: dict[str, Callable] = {
        "quadprog": lambda k: quadprog_solve(Q, walk.p[k], walk.A[k], walk.lb[k], walk.ub[k]),
        "quadprog_factorized": lambda k: quadprog_solve(
            Q, walk.p[k], walk.A[k], walk.lb[k], walk.ub[k], R_inv
        ),
        "daqp": lambda k: daqp_solve(Q, walk.p[k], walk.A[k], walk.lb[k], walk.ub[k]),
        "osqp": lambda k: osqp_solve(Q, walk.p[k], walk.A[k], walk.lb[k], walk.ub[k]),
    }
    for name, warm in (("proxqp", False), ("proxqp_warm", True)):
        f = proxqp_solver(warm)
        call = (lambda fn: lambda k: fn(Q, walk.p[k], walk.A[k], walk.lb[k], walk.ub[k]))(f)
        funcs[name] = Stateful(call, (lambda st: lambda: dict(st))(f.state),
                               (lambda st: lambda saved: (st.clear(), st.update(saved)))(f.state)) if warm else call
    if (walk.D_index is not None and walk.G is not None and WalkSolver.accepts(Q, walk.G)
            and walk.D_index.shape[1] == Q.shape[0] and np.all(walk.D_index == WalkSolver.row_layout(Q.shape[0]))):
        d_index = walk.D_index.astype(np.int64)
        for name, kw in (("pldp_exact", dict(exact=True, warm=False)), ("pldp_cold", dict(exact=False, warm=False)),
                         ("pldp_warm", dict(exact=False, warm=True)),
                         ("pldp_warm_2it", dict(exact=False, warm=True, max_iter=2))):
            s = WalkSolver(Q, walk.G, **kw)
            call = (
                lambda solver: lambda k: solver.solve(walk.p[k], d_index[k], walk.D_coef[k], walk.lb[k],
                                                      walk.ub[k]).u
            )(s)
            funcs[name] = Stateful(call, s.snapshot, s.restore) if kw["warm"] else call
    else:  # QPs from elsewhere (or without the walk's per-axis structure): the general entry
        funcs["pldp_exact"] = lambda k: solve_qp(
            Q, walk.p[k], walk.A[k], walk.lb[k], walk.ub[k], exact=True
        )
        funcs["pldp_cold"] = lambda k: solve_qp(
            Q, walk.p[k], walk.A[k], walk.lb[k], walk.ub[k], exact=False
        )
    return funcs


def run_solver(name: str, fn: Callable, K: int, repeats: int = 1) -> SolverRun:
    """Time ``fn(k)`` on every QP in order (the garbage collector is paused while timing, for every solver).

    With ``repeats`` > 1 every QP is solved that many times from the same solver state (warm-started solvers are
    restored before each repeat) and the fastest is kept in ``best_times`` (as ``timeit`` does: the minimum is
    the solver's cost, the rest is the machine); ``times`` always holds the first, single-pass solve.
    """
    times, best = np.empty(K), np.empty(K)
    sols = []
    gc.collect(1)  # the young generations: a full collection walks every object of the process (numba's,
    # matplotlib's: 0.13 s a call in a stage process, 66 calls), and pausing the collector is what keeps it
    # out of the timed loop
    gc.disable()
    try:
        for k in range(K):
            state = fn.snapshot() if isinstance(fn, Stateful) and repeats > 1 else None
            for r in range(repeats):
                if r and state is not None:
                    fn.restore(state)
                t0 = time.perf_counter()
                u = fn(k)
                dt = time.perf_counter() - t0
                if r == 0:
                    times[k] = best[k] = dt
                    first = u
                else:
                    best[k] = min(best[k], dt)
            sols.append(first)
    finally:
        gc.enable()
    return SolverRun(name, times, np.array(sols), best if repeats > 1 else None)


def closed_loop_drift(walk: RecordedWalk, max_iter: int | None = 2, exact: bool = False) -> ClosedLoopDrift | None:
    """Re-run the walk with PLDP (warm, at most ``max_iter`` iterations) in the loop; CoM and ZMP distance to the
    exact walk (max, and for the ZMP also p95 and mean: the ZMP jumps ~0.2 m in one sample at a change of support,
    so a walk that is a few mm behind shows its largest ZMP distance at those instants), and per QP of the loop the
    number of active constraints against the exact solution of the same QP (quadprog): ``active_exact``,
    ``active_diff`` (K,), the paper's Fig. 6 in its own setting, where every state follows from the solver's own
    controls (the replayed QPs of the benchmark carry the exact walk's states, which the warm start did not
    predict). ``exact``: PLDP's exact mode instead of the paper's no-removal one. None for walks without the LMPC
    fields."""
    if walk.lmpc is None or walk.state is None:
        return None
    lmpc = walk.lmpc
    spec = WalkSpec(walk.name, walk.plan_kind, walk.push, walk.K * lmpc.period)
    solver = None
    active_exact, active_diff = [], []

    def solve(qp: QP) -> np.ndarray:
        nonlocal solver
        if solver is None:
            solver = WalkSolver(qp.Q, walk.G, exact=exact, warm=True, max_iter=max_iter)
        u = solver.solve(qp.p, qp.D_index.astype(np.int64), qp.D_coef, qp.lb, qp.ub).u
        n_exact = np.count_nonzero(active_sides(qp.A, qp.lb, qp.ub, quadprog_solve(qp.Q, qp.p, qp.A, qp.lb, qp.ub)))
        active_exact.append(n_exact)
        active_diff.append(np.count_nonzero(active_sides(qp.A, qp.lb, qp.ub, u, 1e-6)) - n_exact)
        return u

    approx, _ = run_walk(spec, lmpc, solve)
    com = np.linalg.norm(approx.state[:, 0, :] - walk.state[:, 0, :], axis=1)
    zmp = np.linalg.norm(approx.zmp - walk.zmp, axis=1)
    diff = np.array(active_diff)
    return ClosedLoopDrift(
        max_iter=max_iter,
        max_com_m=float(com.max()),
        final_com_m=float(com[-1]),
        max_zmp_m=float(zmp.max()),
        p95_zmp_m=float(np.percentile(zmp, 95)),
        mean_zmp_m=float(zmp.mean()),
        active_diff_min=int(diff.min()),
        active_diff_max=int(diff.max()),
        active_exact=np.array(active_exact),
        active_diff=diff,
    )


def fixed_work_times(walk: RecordedWalk, K: int) -> np.ndarray:
    """(K,) s: the machine's timing noise in this run. One fixed piece of work (PLDP cold on the walk's first QP:
    the same arithmetic every time) timed K times as the solvers are; its spread (max against median) is jitter of
    the machine, not of any solver."""
    solve_first = solver_functions(walk)["pldp_cold"]
    return run_solver("fixed_work", lambda k: solve_first(0), K).times


def reference(walk: RecordedWalk) -> tuple[np.ndarray, np.ndarray]:
    """Exact solutions and objectives: the file's reference if present, else quadprog's."""
    if walk.reference_u is not None and walk.reference_objective is not None:
        return walk.reference_u, walk.reference_objective
    u = np.array(
        [quadprog_solve(walk.Q, walk.p[k], walk.A[k], walk.lb[k], walk.ub[k]) for k in range(walk.K)]
    )
    return u, objective(walk.Q, walk.p, u)


def quality(walk: RecordedWalk, run: SolverRun, ref_u: np.ndarray, ref_obj: np.ndarray) -> Quality:
    """Per-QP relative objective gap, max constraint violation and active-set size difference to the exact one."""
    u = run.solutions
    gap = (objective(walk.Q, walk.p, u) - ref_obj) / np.maximum(np.abs(ref_obj), 1e-12)
    viol = violation(walk.A, walk.lb, walk.ub, u)
    ref_active = walk.reference_active
    if ref_active is None:
        ref_active = np.array(
            [active_sides(walk.A[k], walk.lb[k], walk.ub[k], ref_u[k]) for k in range(walk.K)]
        )
    n_ref = np.count_nonzero(ref_active, axis=1)
    n_run = np.array([np.count_nonzero(active_sides(walk.A[k], walk.lb[k], walk.ub[k], u[k], 1e-6))
                      for k in range(walk.K)])
    return Quality(gap=gap, violation=viol, active_diff=n_run - n_ref, active_exact=n_ref)


def summarize(times: np.ndarray) -> dict[str, float]:
    return {
        "mean_us": 1e6 * times.mean(),
        "median_us": 1e6 * np.median(times),
        "p99_us": 1e6 * np.percentile(times, 99),
        "max_us": 1e6 * times.max(),
    }
