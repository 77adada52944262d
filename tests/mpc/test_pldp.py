"""PLDP against an exact reference solver (quadprog), its modes, the general entry and bad input."""

from dataclasses import dataclass

import numpy as np
import pytest

from pipeline.mpc.dense import solve_qp
from pipeline.mpc.lmpc import LMPC, LMPCParams, integrate, walk_plan
from pipeline.mpc.pldp import STATUS_ITERATION_LIMIT, InfeasibleQPError, WalkSolver
from pipeline.mpc.qp import QP, active_sides
from pipeline.mpc.solvers.quadprog import quadprog_solve


def _objective(Q, p, u):
    return 0.5 * u @ Q @ u + p @ u


@dataclass(frozen=True, eq=False)
class _RefQP(QP):
    """A walk's QP with its exact solution (quadprog)."""

    ref: np.ndarray | None = None


def _walk_qps(kind: str, push: tuple[float, float], ticks: int):
    prm = LMPCParams()
    mpc = LMPC(prm)
    plan = walk_plan(kind, prm)
    state = np.zeros((3, 2))
    qps = []
    for k in range(ticks):
        if k == 100:
            state[1] += push
        qp = mpc.qp(state, k * prm.period, plan)
        qp = _RefQP(**vars(qp), ref=quadprog_solve(mpc.Q, qp.p, qp.A, qp.lb, qp.ub))
        qps.append(qp)
        state = integrate(state, np.array([qp.ref[0], qp.ref[75]]), prm.period)
    return mpc, qps


@pytest.fixture(scope="module")
def pushed_walk():
    """QPs of a straight walk with a strong lateral push at 2 s (tens of active constraints)."""
    return _walk_qps("straight", (0.0, 0.3), 200)


def _run(mpc, qps, **kw):
    s = WalkSolver(mpc.Q, mpc.G, **kw)
    return [s.solve(qp.p, qp.D_index.astype(np.int64), qp.D_coef, qp.lb, qp.ub) for qp in qps]


def test_exact_mode_matches_the_reference_objective_on_every_qp(pushed_walk):
    mpc, qps = pushed_walk
    active_counts = []
    for qp, sol in zip(qps, _run(mpc, qps, exact=True, warm=False)):
        ref = _objective(mpc.Q, qp.p, qp.ref)
        assert abs(_objective(mpc.Q, qp.p, sol.u) - ref) <= 1e-8 * abs(ref)
        assert np.array_equal(np.sort(sol.active), np.flatnonzero(active_sides(qp.A, qp.lb, qp.ub, qp.ref)))
        active_counts.append(sol.active.size)
    assert max(active_counts) > 20  # the push really activates many constraints


@pytest.mark.parametrize("kw", [dict(exact=False, warm=False), dict(exact=False, warm=True),
                                dict(exact=False, warm=True, max_iter=2), dict(exact=False, warm=False, max_iter=1)])
def test_every_mode_returns_feasible_points(pushed_walk, kw):
    mpc, qps = pushed_walk
    for qp, sol in zip(qps, _run(mpc, qps, **kw)):
        r = qp.A @ sol.u
        scale = 1 + np.abs(qp.ub).max()
        assert np.all(r >= qp.lb - 1e-6 * scale) and np.all(r <= qp.ub + 1e-6 * scale)
        assert _objective(mpc.Q, qp.p, sol.u) >= _objective(mpc.Q, qp.p, qp.ref) - 1e-9 * (
            1 + abs(_objective(mpc.Q, qp.p, qp.ref))
        )


def test_paper_mode_gap_is_small_and_iteration_limit_is_respected(pushed_walk):
    mpc, qps = pushed_walk
    paper = _run(mpc, qps, exact=False, warm=False)
    gaps = [
        (_objective(mpc.Q, q.p, s.u) - _objective(mpc.Q, q.p, q.ref))
        / abs(_objective(mpc.Q, q.p, q.ref))
        for q, s in zip(qps, paper)
    ]
    assert max(gaps) < 1e-3  # no removal: slightly sub-optimal at worst
    limited = _run(mpc, qps, exact=False, warm=True, max_iter=2)
    assert all(s.iterations <= 2 for s in limited)
    assert any(s.status == STATUS_ITERATION_LIMIT for s in limited)


def test_general_entry_on_random_qps():
    rng = np.random.default_rng(1)
    for _ in range(20):
        n, m = 12, 18
        R = rng.normal(size=(n, n))
        Q = R @ R.T + n * np.eye(n)
        p = rng.normal(size=n)
        A = rng.normal(size=(m, n))
        center = rng.normal(size=n)
        r = A @ center
        lb, ub = r - rng.uniform(0.1, 1.0, m), r + rng.uniform(0.1, 1.0, m)
        ref = quadprog_solve(Q, p, A, lb, ub)
        u = solve_qp(Q, p, A, lb, ub)
        assert _objective(Q, p, u) == pytest.approx(_objective(Q, p, ref), rel=1e-8, abs=1e-10)
        u_warm = solve_qp(Q, p, A, lb, ub, warm_start=center)
        np.testing.assert_allclose(u_warm, u, atol=1e-7)


def test_infeasible_and_bad_qps_are_reported():
    Q, p = np.eye(2), np.zeros(2)
    A = np.array([[1.0, 0.0], [1.0, 0.0]])
    with pytest.raises(InfeasibleQPError):
        solve_qp(Q, p, A, np.array([1.0, -3.0]), np.array([2.0, -2.0]))  # x >= 1 and x <= -2
    with pytest.raises(InfeasibleQPError, match="lower bound 1.0 above upper bound 0.0"):
        solve_qp(Q, p, np.eye(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="shapes"):
        solve_qp(Q, p, np.eye(3), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match="non-finite"):
        solve_qp(Q, np.array([np.nan, 0.0]), np.eye(2), -np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match="positive definite"):
        solve_qp(-np.eye(2), p, np.eye(2), -np.ones(2), np.ones(2))


def test_walk_solver_agrees_with_the_general_entry_and_refuses_other_structures(pushed_walk):
    """The walk kernel (per-axis blocks, Gram entries from K = M M^T) against the general one (full C, Gram entries
    from the rows): two computations of the same exact QP solution."""
    mpc, qps = pushed_walk
    for qp, sol in zip(qps[95:110], _run(mpc, qps[95:110], exact=True, warm=False)):
        u = solve_qp(mpc.Q, qp.p, qp.A, qp.lb, qp.ub, exact=True)
        np.testing.assert_allclose(sol.u, u, atol=1e-8 * (1 + np.abs(u).max()))
    n = mpc.Q.shape[0]
    other = mpc.Q.copy()
    other[n // 2:, n // 2:] *= 2.0  # different weights per axis
    with pytest.raises(ValueError, match="same block for both axes"):
        WalkSolver(other, mpc.G)
    coupled = mpc.Q.copy()
    coupled[0, n - 1] = coupled[n - 1, 0] = 1e-3
    with pytest.raises(ValueError, match="solve_qp"):
        WalkSolver(coupled, mpc.G)


def test_exact_mode_multipliers_are_quadprogs_and_the_carried_set_drops_wrong_signs(pushed_walk):
    """KKT multipliers of the final working set against quadprog's Lagrangian (Goldfarb-Idnani, computed
    independently), and the warm start's carried set: only constraints with multipliers >= 0."""
    import quadprog

    mpc, qps = pushed_walk
    for qp, sol in zip(qps[100:130], _run(mpc, qps[100:130], exact=True, warm=False)):
        A, m = qp.A, qp.A.shape[0]
        lag = quadprog.solve_qp(mpc.Q, -qp.p, np.vstack([-A, A]).T, np.concatenate([-qp.ub, qp.lb]), 0)[4]
        expected = np.where(sol.sides > 0, lag[sol.active], lag[m + sol.active])
        assert sol.active.size > 0
        np.testing.assert_allclose(sol.multipliers, expected, rtol=1e-6, atol=1e-9 * (1 + np.abs(lag).max()))
    mpc, qps = _walk_qps("turning", (0.0, 0.15), 300)  # a walk where the no-removal mode keeps a few wrong signs
    s = WalkSolver(mpc.Q, mpc.G, exact=False, warm=True)
    wrong = 0
    for qp in qps:
        sol = s.solve(qp.p, qp.D_index.astype(np.int64), qp.D_coef, qp.lb, qp.ub)
        carried = set(zip(s._prev_idx.tolist(), s._prev_side.tolist()))
        kept = {(i, sd) for i, sd, mu in zip(sol.active.tolist(), sol.sides.tolist(), sol.multipliers) if mu >= -1e-10}
        assert carried == kept
        wrong += len(sol.active) - len(kept)
    assert wrong > 0


def test_an_infeasible_shift_is_repaired_from_its_first_violated_sample(pushed_walk):
    """When the shifted previous solution leaves a rectangle (a new footstep entering the horizon), the warm start
    keeps the shifted jerks before the first violated sample i0 and puts the ZMP at every rectangle's centre from
    i0 on: feasible, equal to the shift before i0 (G is causal), centred after (checked on A u = (lb + ub) / 2)."""
    from pipeline.mpc.pldp import _walk_solve

    mpc, qps = pushed_walk
    N = mpc.Q.shape[0] // 2
    s = WalkSolver(mpc.Q, mpc.G, exact=False, warm=True, max_iter=2)
    repaired = 0
    prev_u = None
    for qp in qps:
        d_index = qp.D_index.astype(np.int64)
        if prev_u is not None:
            shifted = np.concatenate([np.append(prev_u[o + 1:o + N], prev_u[o + N - 1]) for o in (0, N)])
            r = qp.A @ shifted
            bad = np.flatnonzero((r < qp.lb - 1e-10) | (r > qp.ub + 1e-10)) % N
            if bad.size:
                i0 = bad.min()
                u0 = _walk_solve(s.M, s.K, s.axis_t, qp.p, d_index, qp.D_coef, qp.lb, qp.ub, s._v_prev,
                                 s._prev_idx, s._prev_side, 0, True, 0, False, s.tol, s._lg, s._cw, s._kw,
                                 s._mult, s.carry_band)[0]  # no carried rows: the start point itself
                r0 = qp.A @ u0
                scale = 1 + np.abs(qp.ub).max()
                assert np.all(r0 >= qp.lb - 1e-9 * scale) and np.all(r0 <= qp.ub + 1e-9 * scale)
                for o in (0, N):
                    np.testing.assert_allclose(u0[o:o + i0], shifted[o:o + i0], atol=1e-8)
                tail = np.r_[i0:N, N + i0:2 * N]
                np.testing.assert_allclose(r0[tail], 0.5 * (qp.lb + qp.ub)[tail], atol=1e-8 * scale)
                repaired += 1
        prev_u = s.solve(qp.p, d_index, qp.D_coef, qp.lb, qp.ub).u
    assert repaired >= 3


def test_walk_solver_reports_an_empty_interval_and_keeps_its_state(pushed_walk):
    mpc, qps = pushed_walk
    s = WalkSolver(mpc.Q, mpc.G, exact=False, warm=True, max_iter=2)
    qp = qps[0]
    args = (qp.p, qp.D_index.astype(np.int64), qp.D_coef)
    s.solve(*args, qp.lb, qp.ub)
    state = s.snapshot()
    lb = qp.lb.copy()
    lb[7] = qp.ub[7] + 0.01
    with pytest.raises(InfeasibleQPError, match="row 7"):
        s.solve(*args, lb, qp.ub)
    after = s.snapshot()
    assert np.array_equal(after[0], state[0]) and np.array_equal(after[1], state[1]) and after[3] == state[3]


def test_a_perturbed_state_keeps_the_carried_rows_on_their_bounds(pushed_walk):
    """A state 0.1 mm / 1 mm/s off the prediction moves the shifted solution's active rows off their bounds; the
    warm start projects it back onto them (carried, on the bound to 1e-9) and stays feasible."""
    from pipeline.mpc.lmpc import integrate
    from pipeline.mpc.pldp import _walk_solve

    mpc, _ = pushed_walk
    prm = mpc.params
    s = WalkSolver(mpc.Q, mpc.G, exact=True, warm=True)
    state = np.zeros((3, 2))
    plan = walk_plan("turning", prm)
    for k in range(75):  # the turning walk at 1.5 s: ~14 active constraints
        qp = mpc.qp(state, k * prm.period, plan)
        sol = s.solve(qp.p, qp.D_index.astype(np.int64), qp.D_coef, qp.lb, qp.ub)
        state = integrate(state, np.array([sol.u[0], sol.u[75]]), prm.period)
    assert s._prev_idx.size >= 5
    noisy = state + np.array([[1e-4, -1e-4], [1e-3, 1e-3], [0.0, 0.0]])
    qp = mpc.qp(noisy, 75 * prm.period, plan)
    d_index = qp.D_index.astype(np.int64)
    out = _walk_solve(s.M, s.K, s.axis_t, qp.p, d_index, qp.D_coef, qp.lb, qp.ub, s._v_prev, s._prev_idx,
                      s._prev_side, s._prev_idx.size, True, 0, False, s.tol, s._lg, s._cw, s._kw, s._mult,
                      s.carry_band)
    u0, idx, side = out[0], out[2], out[3]
    r = qp.A @ u0
    scale = 1 + np.abs(qp.ub).max()
    assert np.all(r >= qp.lb - 1e-9 * scale) and np.all(r <= qp.ub + 1e-9 * scale)
    assert idx.size >= s._prev_idx.size - 1  # all carried (but a row whose sample left the horizon)
    np.testing.assert_allclose(r[idx], np.where(side > 0, qp.ub[idx], qp.lb[idx]), atol=1e-9 * scale)
    shifted = _walk_solve(s.M, s.K, s.axis_t, qp.p, d_index, qp.D_coef, qp.lb, qp.ub, s._v_prev,
                          s._prev_idx, s._prev_side, s._prev_idx.size, True, 0, False, s.tol, s._lg, s._cw, s._kw,
                          s._mult, 0.0)
    assert shifted[2].size < idx.size  # without the band the perturbed rows are not on their bounds: dropped


def test_a_factor_row_from_the_known_forward_solve_is_the_appended_row_to_the_bit():
    """_chol_append_solved (the dual start's join: the new row from the forward solve it already made) writes the
    bits _chol_append writes, and both grow numpy's Cholesky factor of the Gram matrix; a dependent row is refused
    by both."""
    from pipeline.mpc.pldp import _chol_append, _chol_append_solved, _gram_solve

    rng = np.random.default_rng(11)
    for k in (1, 3, 7, 12):
        rows = rng.standard_normal((k + 1, 15))
        gram = rows @ rows.T
        lg = np.zeros((k + 1, k + 1))
        for i in range(k):
            assert _chol_append(lg, i, gram[i, :i].copy(), gram[i, i])
        g = gram[k, :k].copy()
        y, out = np.empty(k), np.empty(k)
        _gram_solve(lg, k, g, y, out)  # its first half: y = L^-1 g
        a, b = lg.copy(), lg.copy()
        assert _chol_append(a, k, g, gram[k, k]) and _chol_append_solved(b, k, y, gram[k, k])
        assert a.tobytes() == b.tobytes()
        np.testing.assert_allclose(b, np.linalg.cholesky(gram), rtol=0, atol=1e-12 * np.abs(gram).max())
        dependent = rows[:k].T @ rng.standard_normal(k)  # in the span of the first k rows
        g = rows[:k] @ dependent
        _gram_solve(lg, k, g, y, out)
        assert not _chol_append(lg.copy(), k, g, dependent @ dependent)
        assert not _chol_append_solved(lg.copy(), k, y, dependent @ dependent)
