"""PLDP's general entry (pipeline.mpc.dense) against independent solvers (quadprog, DAQP, ProxQP through qpsolvers)
and against QPs solved by hand."""

import numpy as np
import pytest
import qpsolvers

from pipeline.mpc.dense import DenseSolver, cached_solver, solve_problem, solve_qp
from pipeline.mpc.pldp import STATUS_ITERATION_LIMIT, InfeasibleQPError
from pipeline.mpc.qpsets import lipm, wip


@pytest.fixture(autouse=True, params=["c_entry", "numba_entry"])
def entry(request, monkeypatch):
    """Every test of this module through both entries of the kernel: the C one (pipeline/mpc/_entry.c) and
    numba's dispatcher, which a build without a C compiler uses and which takes the calls the C one does not."""
    import pipeline.mpc.dense as dense

    if request.param == "c_entry" and dense._entry is None:
        pytest.skip("the C entry is not built (test_c_entry.py fails where a C compiler exists)")
    if request.param == "numba_entry":
        monkeypatch.setattr(dense, "_entry", None)
    monkeypatch.setattr(dense, "_SOLVERS", [])
    return request.param


@pytest.fixture(scope="module")
def sequences():
    return [lipm.sagittal_walk(), lipm.planar_walk(count=12), wip.balance(count=10),
            wip.balance(count=10, terminal=True)]


def test_cold_and_warm_solves_of_other_controllers_qps_match_quadprog(sequences):
    for seq in sequences:
        previous = None
        for k in range(len(seq)):
            problem = seq.problem(k)
            ref = qpsolvers.solve_problem(problem, solver="quadprog")
            cold = solve_problem(problem)
            warm = solve_problem(problem, warm_start=previous)
            for sol in (cold, warm):
                assert sol.found
                assert abs(sol.obj - ref.obj) <= 1e-9 * abs(ref.obj), (seq.name, k)
                assert sol.primal_residual() <= 1e-9 and sol.dual_residual() <= 1e-7 * np.abs(problem.q).max()
                assert abs(sol.duality_gap()) <= 1e-7 * abs(ref.obj)
            previous = cold


def test_one_sided_rows_pair_up_and_the_active_rows_are_the_users():
    seq = lipm.planar_walk(count=12)
    k = 8  # after the push: several ZMP rows active
    solver = DenseSolver(seq.P[k], seq.G[k])
    assert solver.m == seq.G.shape[1] // 2  # four rows per sample, two anti-parallel pairs
    lower = np.full(seq.h.shape[1], -np.inf)
    sol = solver.solve(seq.q[k], lower, seq.h[k])
    ref = qpsolvers.solve_problem(seq.problem(k), solver="quadprog")
    assert sol.active.size >= 3
    np.testing.assert_array_equal(sol.sides, 1)  # every user row is one-sided: its upper bound
    np.testing.assert_allclose(seq.G[k][sol.active] @ sol.u, seq.h[k][sol.active], atol=1e-10)
    z = np.zeros(seq.h.shape[1])
    z[sol.active] = sol.multipliers
    np.testing.assert_allclose(z, ref.z, atol=1e-7 * np.abs(ref.z).max())
    unpaired = DenseSolver(seq.P[k], seq.G[k], pair_rows=False)
    assert unpaired.m == seq.G.shape[1]
    assert unpaired.solve(seq.q[k], lower, seq.h[k]).u == pytest.approx(sol.u, abs=1e-9)


def test_equality_and_bounds_by_hand():
    # min 1/2 (x1^2 + x2^2)  s.t.  x1 + x2 = 2,  x1 <= 0.5:  x = (0.5, 1.5); P x + q + A^T y + z_box = 0 gives
    # y = -1.5 and z_box = (1.0, 0) (the upper bound of x1 active).
    problem = qpsolvers.Problem(np.eye(2), np.zeros(2), A=np.array([[1.0, 1.0]]), b=np.array([2.0]),
                                lb=np.array([-np.inf, -np.inf]), ub=np.array([0.5, np.inf]))
    sol = solve_problem(problem)
    np.testing.assert_allclose(sol.x, [0.5, 1.5], atol=1e-12)
    np.testing.assert_allclose(sol.y, [-1.5], atol=1e-12)
    np.testing.assert_allclose(sol.z_box, [1.0, 0.0], atol=1e-12)
    # the same with x1 >= 1.5 instead: x = (1.5, 0.5), z_box(x1) = -1.0 (a lower bound: negative), y = -0.5
    problem.lb, problem.ub = np.array([1.5, -np.inf]), np.array([np.inf, np.inf])
    sol = solve_problem(problem)
    np.testing.assert_allclose(sol.x, [1.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(sol.z_box, [-1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(sol.y, [-0.5], atol=1e-12)


def test_random_problems_against_qpsolvers_own_solvers():
    rng = np.random.default_rng(7)
    for trial in range(25):
        n = int(rng.integers(3, 25))
        R = rng.normal(size=(n, n))
        P = R @ R.T + 0.1 * np.eye(n)
        x_feasible = rng.normal(size=n)
        G = rng.normal(size=(2 * n, n))
        h = G @ x_feasible + rng.uniform(0.0, 1.0, 2 * n)
        A = rng.normal(size=(n // 3, n))
        b = A @ x_feasible
        lb, ub = x_feasible - rng.uniform(0.1, 2, n), x_feasible + rng.uniform(0.1, 2, n)
        problem = qpsolvers.Problem(P, rng.normal(size=n) * 10, G, h, A if A.size else None,
                                    b if A.size else None, lb, ub)
        ours = solve_problem(problem)
        ref = qpsolvers.solve_problem(problem, solver="quadprog")
        assert ours.found and abs(ours.obj - ref.obj) <= 1e-9 * max(1.0, abs(ref.obj)), trial
        for name in ("daqp", "proxqp"):
            other = qpsolvers.solve_problem(problem, solver=name, **({"eps_abs": 1e-9} if name == "proxqp" else {}))
            np.testing.assert_allclose(ours.x, other.x, atol=1e-5 * (1 + np.abs(other.x).max()))
        assert ours.dual_residual() <= 1e-8 * (1 + np.abs(problem.q).max())


def test_infeasible_problems_name_the_rows_at_fault():
    # x1 >= 1 (G[0]), x1 + x2 <= 0.5 (G[1]), x2 <= 10 (G[2], harmless), x2 >= 0 (lb[1]): the first, second and
    # fourth cannot hold together.
    G = np.array([[-1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    problem = qpsolvers.Problem(np.eye(2), np.zeros(2), G, np.array([-1.0, 0.5, 10.0]),
                                lb=np.array([-np.inf, 0.0]), ub=np.array([np.inf, np.inf]))
    sol = solve_problem(problem)
    assert not sol.found and sol.x is None
    assert sorted(sol.extras["infeasible_rows"]) == ["G[0]", "G[1]", "lb[1]"]
    A = np.vstack([G, [0.0, 1.0]])
    with pytest.raises(InfeasibleQPError, match="cannot all hold") as info:
        solve_qp(np.eye(2), np.zeros(2), A, np.array([-np.inf] * 3 + [0.0]), np.array([-1.0, 0.5, 10.0, np.inf]))
    assert sorted(info.value.rows) == [(0, 1), (1, 1), (3, -1)]
    with pytest.raises(InfeasibleQPError, match="row 1: lower bound"):
        solve_qp(np.eye(2), np.zeros(2), np.eye(2), np.array([0.0, 2.0]), np.array([1.0, 1.0]))
    # inconsistent equalities: x1 = 1 and x1 = 2 (parallel rows merged into one empty interval)
    with pytest.raises(InfeasibleQPError):
        solve_qp(np.eye(2), np.zeros(2), np.array([[1.0, 0.0], [2.0, 0.0]]), np.array([1.0, 4.0]),
                 np.array([1.0, 4.0]))
    # a zero row 0 u <= h with h < 0 holds for no u, at any scale of h (a review found the dual start taking
    # v0 as the optimum past |h| ~ 1e8, where the bound over a tiny norm overflowed to inf)
    for lb, ub in ((-np.inf, -1.0), (-np.inf, -1e9), (1e9, np.inf), (2e8, 2e8), (-1e300, -1e299)):
        for kw in ({}, {"max_iter": 100}):
            with pytest.raises(InfeasibleQPError):
                DenseSolver(np.eye(2), np.zeros((1, 2))).solve(np.zeros(2), np.array([lb]), np.array([ub]), **kw)
        with pytest.raises(InfeasibleQPError):
            solve_qp(np.eye(2), np.ones(2), np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([lb, -1.0]),
                     np.array([ub, 1.0]))


def test_non_convex_singular_and_asymmetric_q_are_refused():
    A, lo, hi = np.eye(2), -np.ones(2), np.ones(2)
    with pytest.raises(ValueError, match="non-convex"):
        solve_qp(np.diag([1.0, -1.0]), np.zeros(2), A, lo, hi)
    with pytest.raises(ValueError, match="singular"):
        solve_qp(np.diag([1.0, 0.0]), np.zeros(2), A, lo, hi)
    with pytest.raises(ValueError, match="symmetric"):
        solve_qp(np.array([[1.0, 0.5], [0.0, 1.0]]), np.zeros(2), A, lo, hi)
    with pytest.raises(ValueError, match="non-finite"):
        solve_qp(np.eye(2), np.array([np.inf, 0.0]), A, lo, hi)


def test_iteration_limit_returns_a_feasible_point_and_the_cache_follows_edits():
    seq = wip.balance(count=1)
    P, q, G, h = seq.P[0], seq.q[0], seq.G[0], seq.h[0]
    lower = np.full(h.size, -np.inf)
    sol = solve_qp(P, q, G, lower, h, max_iter=2, return_solution=True, warm_start=np.zeros(q.size))  # feasible
    assert sol.status == STATUS_ITERATION_LIMIT and np.all(G @ sol.u <= h + 1e-9)
    assert cached_solver(P, G) is cached_solver(P, G.copy())
    edited = G.copy()
    edited[0, 0] = 2.0  # a new matrix: a new solver, and the answer of the new QP
    assert cached_solver(P, edited) is not cached_solver(P, G)
    ref = qpsolvers.solve_qp(P, q, edited, h, solver="quadprog")
    np.testing.assert_allclose(solve_qp(P, q, edited, lower, h), ref, atol=1e-8)


def _quadprog(problem):
    return qpsolvers.solve_problem(problem, solver="quadprog")


def test_the_answer_does_not_depend_on_the_scale_of_q():
    # Review: with |q| ~ 1e4 the elastic phase used to fail on feasible QPs and to report infeasible ones feasible.
    G, h = np.array([[2.0, -4], [6, -2], [-4, 5]]), np.array([6.0, -2, -2])
    for scale in (1e-3, 1.0, 1e4, 1e6):
        problem = qpsolvers.Problem(np.eye(2), np.array([9.0, 0.0]) * scale, G, h)
        np.testing.assert_allclose(solve_problem(problem).x, _quadprog(problem).x, rtol=1e-9, atol=1e-9)
    # x1 <= 0 (by two rows) and x1 >= 1e-3: infeasible at every scale, the three rows named
    G = np.array([[1.0, 1], [1, -1], [-1, 0]])
    for scale in (1.0, 1e6):
        sol = solve_problem(qpsolvers.Problem(np.eye(2), np.array([-1.0, 0.0]) * scale, G, np.array([0, 0, -1e-3])))
        assert not sol.found and sorted(sol.extras["infeasible_rows"]) == ["G[0]", "G[1]", "G[2]"]


def test_random_qps_feasible_or_not_agree_with_quadprog_at_any_scale():
    rng = np.random.default_rng(11)
    for scale in (1e-3, 1.0, 1e4):
        for _ in range(60):
            n = int(rng.integers(2, 6))
            m = int(rng.integers(n + 1, 3 * n))
            R = rng.normal(size=(n, n))
            problem = qpsolvers.Problem(R @ R.T + 0.1 * np.eye(n), rng.normal(size=n) * scale,
                                        rng.normal(size=(m, n)), rng.normal(size=m))
            ours, ref = solve_problem(problem), _quadprog(problem)
            assert ours.found == ref.found
            if ref.found:
                assert abs(ours.obj - ref.obj) <= 1e-8 * max(1.0, abs(ref.obj))
                assert ours.primal_residual() <= 1e-9 * max(1.0, scale)


def test_degenerate_vertices_and_repeated_rows():
    # three constraint lines through the optimum (a wedge), as upper or as lower bounds
    A = np.array([[-1.0, -1], [0, 1], [-1, 0]])
    np.testing.assert_allclose(solve_qp(np.eye(2), np.array([1.0, -1]), A, np.full(3, -np.inf), np.zeros(3)),
                               [0, 0], atol=1e-12)
    np.testing.assert_allclose(solve_qp(np.eye(2), np.array([9.0, -6]), -A, np.zeros(3), np.full(3, np.inf)),
                               [0, 0], atol=1e-12)
    # the same row three times, and x1 <= 1 three times beside x2 <= 1: min 1/2 |x|^2 - 5 (x1 + x2)
    for G, h, x in ((np.array([[1.0, 1]] * 3), np.ones(3), [0.5, 0.5]),
                    (np.array([[1.0, 0], [1, 0], [2, 0], [0, 1]]), np.array([1.0, 1, 2, 1]), [1.0, 1.0])):
        sol = solve_problem(qpsolvers.Problem(np.eye(2), np.array([-5.0, -5.0]), G, h))
        np.testing.assert_allclose(sol.x, x, atol=1e-12)
        assert sol.dual_residual() <= 1e-12 and sol.z.min() >= 0
    # degenerate random vertices: every row through one point, some moved off
    rng = np.random.default_rng(5)
    for _ in range(100):
        n = int(rng.integers(2, 5))
        G = rng.normal(size=(int(rng.integers(n + 1, 2 * n + 3)), n))
        h = G @ rng.normal(size=n) + (rng.random(G.shape[0]) < 0.3)
        sol = solve_problem(qpsolvers.Problem(np.eye(n), rng.normal(size=n) * 5, G, h))
        assert sol.found and sol.primal_residual() < 1e-9 and sol.dual_residual() < 1e-8 and sol.z.min() > -1e-10


def test_an_equality_made_of_two_inequalities_reports_the_active_one():
    # x1 = 1 written as x1 <= 1 and -x1 <= -1: with q = (5, 0) the lower bound holds the optimum: z = (0, 6)
    G, h = np.array([[1.0, 0], [-1, 0]]), np.array([1.0, -1])
    np.testing.assert_allclose(solve_problem(qpsolvers.Problem(np.eye(2), np.array([5.0, 0]), G, h)).z, [0, 6],
                               atol=1e-12)
    # x1 >= 1 as a G row beside the equality x1 = 1: the multiplier goes to the user's equality (y = 4)
    sol = solve_problem(qpsolvers.Problem(np.eye(2), np.array([-5.0, 0]), G=np.array([[-1.0, 0]]),
                                          h=np.array([-1.0]), A=np.array([[1.0, 0]]), b=np.array([1.0])))
    np.testing.assert_allclose(sol.z, [0], atol=1e-12)
    np.testing.assert_allclose(sol.y, [4], atol=1e-12)
    # three parallel rows, two of them meeting at one value (G[1] = -3 G[0], bounds equal up to rounding)
    g = np.array([0.6, -1.1, 0.4])
    G = np.vstack([g, -3 * g, 6 * g, [0.0, 1, 1]])
    x0 = np.array([0.3, -0.2, 0.5])
    problem = qpsolvers.Problem(np.eye(3), np.array([2.0, -1, 3]), G, np.array([g @ x0, -3 * g @ x0, 10, 5]))
    ours, ref = solve_problem(problem), _quadprog(problem)
    np.testing.assert_allclose(ours.x, ref.x, atol=1e-10)
    assert ours.dual_residual() <= 1e-12 and ours.z.min() >= 0


def test_bad_warm_starts_and_bad_input_are_refused():
    from pipeline.mpc.pldp import Solution

    solver = DenseSolver(np.eye(2), np.array([[1.0, 0]]))
    with pytest.raises(ValueError, match="sides must be"):
        solver.solve(np.array([-5.0, 0]), [-np.inf], [1.0], warm_start=Solution(np.zeros(2), np.array([0]),
                                                                                 np.array([2]), 0, 0))
    # rows out of range (a Solution of another QP) are ignored
    sol = solver.solve(np.array([-5.0, 0]), [-np.inf], [1.0], warm_start=Solution(np.zeros(2), np.array([7]),
                                                                                   np.array([1]), 0, 0))
    np.testing.assert_allclose(sol.u, [1, 0])
    with pytest.raises(ValueError, match="NaN"):
        solver.solve(np.zeros(2), [np.nan], [1.0])
    with pytest.raises(ValueError, match="max_iter"):
        solver.solve(np.zeros(2), [0.0], [1.0], max_iter=-1)
    # a limit beyond int64 is no limit; a tolerance that is not a positive number, rows that are not integers
    np.testing.assert_allclose(solver.solve(np.array([-5.0, 0]), [-np.inf], [1.0], max_iter=2 ** 70).u, [1, 0])
    for tol in (None, "x", 0.0, np.nan):
        with pytest.raises(ValueError, match="tol"):
            DenseSolver(np.eye(2), np.array([[1.0, 0]]), tol=tol)
    for active, sides in ((np.array([0.5]), np.array([1])), (np.array([0]), np.array([1.5]))):
        with pytest.raises(ValueError, match="must hold integers"):
            solver.solve(np.array([-5.0, 0]), [-np.inf], [1.0], warm_start=Solution(np.zeros(2), active, sides, 0, 0))
    Q = np.array([[2.0, 1], [1 + 1e-15, 2]])  # symmetric to rounding: still one solver
    assert cached_solver(Q, np.eye(2)) is cached_solver(Q, np.eye(2))


def test_complex_numbers_and_an_exact_that_is_not_a_bool_are_refused(monkeypatch):
    """numpy turns complex arrays into float64 with only a warning (the imaginary part dropped) and bool(None) is
    False: both would have solved another QP than the one asked, silently."""
    import pipeline.mpc.dense as dense

    Q, A, p, lb, ub = np.eye(2), np.eye(2), np.array([1.0, -1.0]), -np.ones(2), np.ones(2)
    for with_cached_solver in (False, True):  # the first call of a (Q, A) and the cached solver's fast path
        monkeypatch.setattr(dense, "_SOLVERS", [])
        if with_cached_solver:
            solve_qp(Q, p, A, lb, ub)
        for args, name in (((Q + 1j, p, A, lb, ub), "Q"), ((Q, p, A + 1j, lb, ub), "A"),
                           ((Q, p + 1j, A, lb, ub), "p"), ((Q, p, A, lb + 0j, ub), "lb")):
            with pytest.raises(ValueError, match=f"{name} must be real numbers"):
                solve_qp(*args)
        for exact in (None, "yes", 0.5, 1):
            with pytest.raises(ValueError, match="exact must be True or False"):
                solve_qp(Q, p, A, lb, ub, exact=exact)
    problem = qpsolvers.Problem(Q, p + 1j, G=A, h=ub)
    with pytest.raises(ValueError, match="q must be real numbers"):
        solve_problem(problem)
    np.testing.assert_allclose(solve_qp(Q, p, A, lb, ub, exact=np.True_), [-1, 1])  # numpy's bools are bools


def test_without_the_dual_start_the_primal_start_gives_the_same_answers(monkeypatch):
    """Above _DUAL_MAX_ROWS merged rows the solver keeps no K and solves with the elastic primal start alone."""
    import pipeline.mpc.dense as dense

    seq = wip.balance(count=6)
    with_dual = [solve_problem(seq.problem(k)) for k in range(len(seq))]
    monkeypatch.setattr(dense, "_DUAL_MAX_ROWS", 10)
    monkeypatch.setattr(dense, "_SOLVERS", [])
    assert dense.cached_solver(seq.P[0], np.vstack([seq.G[0]])).K.size == 0
    for k, ref in enumerate(with_dual):
        primal = solve_problem(seq.problem(k))
        assert primal.found and abs(primal.obj - ref.obj) <= 1e-10 * abs(ref.obj)
        np.testing.assert_allclose(primal.z, ref.z, atol=1e-7 * np.abs(ref.z).max())


def test_a_row_scale_changes_neither_the_answer_nor_its_honesty():
    # Review: the dual start's tolerances were absolute, so x <= 1 - 5e-6 written with a row of norm 1e-6 was
    # under-enforced; and a row too small to join its working set lost its multiplier but was answered anyway.
    for scale in (1.0, 1e-6):
        sol = solve_problem(qpsolvers.Problem(np.eye(1), np.array([-1.0]), np.array([[scale]]),
                                              np.array([scale * (1 - 5e-6)])))
        np.testing.assert_allclose(sol.x, [1 - 5e-6], rtol=1e-12)
        np.testing.assert_allclose(sol.z * scale, [5e-6], rtol=1e-6)  # P x + q + G^T z = 0
    tiny = qpsolvers.Problem(np.eye(1), np.array([-1.0]), np.array([[1e-7]]), np.array([0.0]))
    try:
        sol = solve_problem(tiny)
    except ValueError:
        return  # refusing is honest
    assert sol.found and sol.dual_residual() <= 1e-6  # an answer must satisfy the KKT conditions


def test_inputs_the_compiled_signature_refuses_are_converted_to_the_same_answer():
    """Lists, float32, strided and read-only arrays, numpy integers and a Solution with int32 rows take the
    conversion path; the answer is the one of C-contiguous float64 arrays, to the bit."""
    from pipeline.mpc.pldp import Solution

    seq = lipm.planar_walk(count=10)
    k = 8
    P, q, G, h = seq.P[k], seq.q[k], seq.G[k], seq.h[k]
    lower = np.full(h.size, -np.inf)
    solver = DenseSolver(P, G)
    ref = solver.solve(q, lower, h)
    assert ref.active.size >= 3
    wide = np.zeros((h.size, 2))
    wide[:, 0] = h  # a strided column
    frozen = q.copy()
    frozen.flags.writeable = False
    for p_, lb_, ub_ in ((q.tolist(), lower.tolist(), h.tolist()), (frozen, lower, wide[:, 0]),
                         (q, lower.astype(np.float32).astype(np.float64), np.asfortranarray(h))):
        sol = solver.solve(p_, lb_, ub_, max_iter=np.int64(100))
        np.testing.assert_array_equal(sol.u, solver.solve(q, lower, h, max_iter=100).u)
        np.testing.assert_array_equal(solver.solve(p_, lb_, ub_).u, ref.u)
    warm = Solution(ref.u, ref.active.astype(np.int32), ref.sides.tolist(), 0, 0)
    np.testing.assert_array_equal(solver.solve(q, lower, h, warm_start=warm).u,
                                  solver.solve(q, lower, h, warm_start=ref).u)
    np.testing.assert_array_equal(solve_qp(P.tolist(), q, G.astype(np.float64, order="F"), lower, h), ref.u)
    for bad in (dict(max_iter=-1), dict(max_iter=True), dict(max_iter=2.0)):
        with pytest.raises(ValueError, match="max_iter"):
            solver.solve(q, lower, h, **bad)
    with pytest.raises(ValueError, match="shapes do not match"):
        solver.solve(q[:-1], lower, h)
    with pytest.raises(ValueError, match="shapes do not match"):
        solver.solve(q, lower[:, None], h)
    with pytest.raises(ValueError, match="numeric"):
        solver.solve(q, lower, "h")
    with pytest.raises(ValueError, match="warm_start must be a finite"):
        solver.solve(q, lower, h, warm_start=np.zeros(q.size + 1))
    with pytest.raises(ValueError, match="warm_start must be a finite"):
        solver.solve(q, lower, h, warm_start=np.full(q.size, np.nan))
    with pytest.raises(ValueError, match="differ in shape"):
        solver.solve(q, lower, h, warm_start=Solution(ref.u, ref.active, ref.sides[:-1], 0, 0))


def test_solve_qp_on_alternating_and_edited_matrices_answers_each_qp(monkeypatch):
    """solve_qp tries its most recent solver first and compares (Q, A) inside the compiled call: two sequences
    interleaved, a matrix edited in place between calls and a matrix one bit away each get their own QP's answer
    (quadprog's, independently)."""
    from pipeline.mpc import dense

    monkeypatch.setattr(dense, "_SOLVERS", [])
    walk, balance = lipm.sagittal_walk(count=4), wip.balance(count=4)
    for k in range(4):
        for seq in (walk, balance):
            lower = np.full(seq.h.shape[1], -np.inf)
            u = solve_qp(seq.P[k], seq.q[k], seq.G[k], lower, seq.h[k])
            ref = qpsolvers.solve_qp(seq.P[k], seq.q[k], seq.G[k], seq.h[k], solver="quadprog")
            np.testing.assert_allclose(u, ref, atol=1e-8 * max(1.0, np.abs(ref).max()))
    assert len(dense._SOLVERS) == 2
    P, q, G, h = (x.copy() for x in (walk.P[0], walk.q[0], walk.G[0], walk.h[0]))
    lower = np.full(h.size, -np.inf)
    before = solve_qp(P, q, G, lower, h)
    P[3, 3] *= 4.0  # in place: same array object, another QP
    G[5] = np.nextafter(G[5], np.inf)  # one ulp per entry of one row
    u = solve_qp(P, q, G, lower, h)
    ref = qpsolvers.solve_qp(P, q, G, h, solver="quadprog")
    np.testing.assert_allclose(u, ref, atol=1e-8 * np.abs(ref).max())
    assert np.abs(u - before).max() > 1e-6
    assert dense._SOLVERS[0].matches(P, G)


def _fields(sol):
    return sol.u, sol.active, sol.sides, sol.multipliers, sol.iterations


def test_the_kept_factor_changes_no_bit_whatever_the_solver_solved_before():
    """The dual start reuses the working-set factor of the solver's previous solve for the rows a warm start
    shares with it, from the first (a factor's row depends only on the rows before it): every answer is the one of
    a fresh solver, to the bit, after any history of solves (warm, cold, on other QPs, infeasible ones, a warm
    start with the same rows on other sides)."""
    from pipeline.mpc.pldp import Solution

    seq = lipm.planar_walk(count=12)
    lower = np.full(seq.h.shape[1], -np.inf)
    used = DenseSolver(seq.P[0], seq.G[0])
    previous = None
    rng = np.random.default_rng(3)
    for k in rng.permutation(len(seq)):
        a = used.solve(seq.q[k], lower, seq.h[k], warm_start=previous)
        b = DenseSolver(seq.P[0], seq.G[0]).solve(seq.q[k], lower, seq.h[k], warm_start=previous)
        for x, y in zip(_fields(a), _fields(b)):
            np.testing.assert_array_equal(x, y)
        sides = a.sides.copy()
        sides[sides.size // 2:] *= -1  # a's rows (the factor's now), half of them on their other side
        flipped = Solution(a.u, a.active, sides, 0, 0)
        for x, y in zip(_fields(used.solve(seq.q[k], lower, seq.h[k], warm_start=flipped)),
                        _fields(DenseSolver(seq.P[0], seq.G[0]).solve(seq.q[k], lower, seq.h[k],
                                                                      warm_start=flipped))):
            np.testing.assert_array_equal(x, y)
        with pytest.raises(InfeasibleQPError):  # an infeasible QP in between
            used.solve(seq.q[k], seq.h[k] + 1.0, seq.h[k] + 2.0, warm_start=a)
        used.solve(seq.q[k] * 0.5, lower, seq.h[k])
        used.solve(seq.q[k], lower, seq.h[k], warm_start=a)
        previous = a
    assert a.active.size >= 3


def test_scratch_left_by_earlier_solves_changes_no_answer():
    """The kernel solves in scratch kept at the end of the solver's buffers (pipeline.mpc.dense_kernel._work_sizes):
    scratch filled with garbage (NaN floats, ones and a huge row index in the ints) before each solve must change
    no bit of any answer against a fresh solver, on every path: cold, warm from a Solution, from a point, with an
    iteration limit, in the paper's mode, a warm start longer than the scratch holds, an infeasible QP."""
    from pipeline.mpc.dense_kernel import _work_sizes
    from pipeline.mpc.pldp import Solution

    seq = lipm.planar_walk(count=6)
    lower = np.full(seq.h.shape[1], -np.inf)
    used = DenseSolver(seq.P[0], seq.G[0])
    floats, ints = _work_sizes(used.n, used.m)

    def poison():
        used._consts[-floats:] = np.nan
        used._index[-ints:] = 1
        used._index[-ints::7] = 10 ** 9

    previous = None
    for k in range(len(seq)):
        q, h = seq.q[k], seq.h[k]
        long = None if previous is None else Solution(previous.u, np.r_[previous.active, np.arange(used._cap + 3)],
                                                      np.r_[previous.sides, np.ones(used._cap + 3, dtype=np.int64)],
                                                      0, 0)
        for kwargs in ({}, {"warm_start": previous}, {"warm_start": None if previous is None else previous.u},
                       {"max_iter": 2}, {"exact": False}, {"warm_start": long}):
            poison()
            a = used.solve(q, lower, h, **kwargs)
            b = DenseSolver(seq.P[0], seq.G[0]).solve(q, lower, h, **kwargs)
            for x, y in zip(_fields(a), _fields(b)):
                np.testing.assert_array_equal(x, y)
        previous = a
        poison()
        with pytest.raises(InfeasibleQPError):
            used.solve(q, np.full_like(h, 1e3), h)


def test_a_solver_with_no_rows_solves_the_unconstrained_qp_again_and_again():
    Q, p = np.diag([2.0, 4.0, 8.0]), np.array([2.0, -4.0, 8.0])
    solver = DenseSolver(Q, np.zeros((0, 3)))
    for _ in range(3):  # theory: u = -Q^-1 p
        solution = solver.solve(p, np.zeros(0), np.zeros(0))
        np.testing.assert_allclose(solution.u, [-1.0, 1.0, -1.0], rtol=1e-15)
        assert solution.active.size == 0


def test_the_compiled_call_returns_no_array():
    """Views borrowed from the arguments (pipeline.mpc.borrow) must never reach Python: the call returns only
    integers, its answers go into the caller's arrays."""
    from numba import types

    from pipeline.mpc.dense_kernel import _solve

    (signature,) = _solve.nopython_signatures
    assert isinstance(signature.return_type, types.BaseTuple)
    assert all(isinstance(t, types.Integer) for t in signature.return_type.types)
