"""The C entry of the general solver (pipeline/mpc/_entry.c): built where a C compiler is, the same answers as
numba's entry to the bit, the calls it does not take left to numba's, no reference leaked."""

import copy
import inspect
import pickle
import shutil
import sys
import sysconfig
import types
from pathlib import Path

import numpy as np
import pytest

import pipeline.mpc.dense as dense
from pipeline.mpc import dense_kernel
from pipeline.mpc.dense import DenseSolver, solve_qp
from pipeline.mpc.pldp import STATUS_INFEASIBLE, InfeasibleQPError, Solution
from pipeline.mpc.qpsets import lipm, wip

NOT_PLAIN = -1

CAN_BUILD = shutil.which("cc") is not None and (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file()
pytestmark = pytest.mark.skipif(dense._entry is None and not CAN_BUILD,
                                reason="no C compiler or no Python headers: the C entry cannot be built here")


def test_the_c_entry_is_built_and_its_descriptor_is_the_kernels():
    assert dense._entry is not None, "pip install -e . did not build pipeline/mpc/_entry.c (see its warning)"
    assert dense._entry.DESCRIPTOR_FIELDS == dense_kernel.DESCRIPTOR_FIELDS


def _numba_twin(solver: DenseSolver) -> DenseSolver:
    twin = DenseSolver(solver.Q, solver.A)
    twin._entry = None
    return twin


def _same(a: Solution, b: Solution) -> None:
    for name in ("u", "active", "sides", "multipliers"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape
        assert x.tobytes() == y.tobytes(), name
    assert (a.iterations, a.status) == (b.iterations, b.status)


@pytest.mark.parametrize("make", [lipm.sagittal_walk, lambda: lipm.planar_walk(count=12),
                                  lambda: wip.balance(count=10, terminal=True)])
def test_both_entries_give_the_same_bits_cold_and_warm(make):
    seq = make()
    problems = [seq.problem(k) for k in range(len(seq))]
    forms = [dense._stacked(problem) for problem in problems]
    P, _, rows, _, _, _ = forms[0]
    c_solver = DenseSolver(P, rows)
    numba_solver = _numba_twin(c_solver)
    assert c_solver._entry is not None
    warm_c = warm_numba = None
    largest = 0
    for _, q, _, lo, hi, _ in forms:
        cold = c_solver.solve(q, lo, hi)
        _same(cold, numba_solver.solve(q, lo, hi))
        _same(c_solver._entry.solve(False, None, None, q, lo, hi, warm_c, True),
              numba_solver.solve(q, lo, hi, warm_start=warm_numba))  # the C entry itself answers: a Solution
        warm_c = c_solver.solve(q, lo, hi, warm_start=warm_c)
        warm_numba = numba_solver.solve(q, lo, hi, warm_start=warm_numba)
        _same(warm_c, warm_numba)
        paper = c_solver._entry.solve(False, None, None, q, lo, hi, warm_c, False)
        _same(paper, numba_solver.solve(q, lo, hi, warm_start=warm_numba, exact=False))
        # the C entry answered (its arrays are its own; numba's entry returns views of one output buffer)
        assert cold.u.base is None and warm_c.u.base is None and warm_numba.u.base is not None
        largest = max(largest, warm_c.active.size)
    assert largest >= 2  # warm starts with active rows were compared, not only unconstrained optima


def test_calls_the_c_entry_does_not_take_go_to_numbas_entry():
    """The C entry answers plain calls only; anything else returns -1 (or the kernel's status) and the solver
    answers through numba's entry, the same answer."""
    seq = lipm.planar_walk(count=10)
    P, q, G, h = seq.P[8], seq.q[8], seq.G[8], seq.h[8]
    lower = np.full(h.size, -np.inf)
    solver = DenseSolver(P, G)
    entry = solver._entry
    ref = solver.solve(q, lower, h)
    assert isinstance(entry.solve(False, None, None, q, lower, h, None, True), Solution)
    frozen = q.copy()
    frozen.flags.writeable = False  # read-only inputs are plain: the kernel does not write them
    _same(entry.solve(False, None, None, frozen, lower, h, ref, True), solver.solve(q, lower, h, warm_start=ref))

    class Derived(Solution):
        __slots__ = ()

    derived = Derived(ref.u, ref.active, ref.sides, 0, 0, None)
    for args in ((False, None, None, q.tolist(), lower, h, None, True),
                 (False, None, None, q.astype(np.float32), lower, h, None, True),
                 (False, None, None, np.repeat(q, 2)[::2], lower, h, None, True),  # strided
                 (False, None, None, q.astype(">f8"), lower, h, None, True),
                 (False, None, None, q, lower, h, ref.u, True),  # a warm start point
                 (False, None, None, q, lower, h, derived, True),
                 (False, None, None, q, lower, h, Solution(ref.u, ref.active.astype(np.int32), ref.sides, 0, 0),
                  True),
                 (False, None, None, q, lower, h, None, np.True_),
                 (1, None, None, q, lower, h, None, True),
                 (True, P.tolist(), G, q, lower, h, None, True)):
        assert entry.solve(*args) == NOT_PLAIN
    assert isinstance(entry.solve(True, P, G, q, lower, h, None, True), Solution)
    assert entry.solve(True, P + 1.0, G, q, lower, h, None, True) == dense_kernel._STATUS_OTHER_MATRICES
    assert entry.solve(False, None, None, q, h + 1.0, h + 2.0, None, True) == STATUS_INFEASIBLE
    with pytest.raises(InfeasibleQPError):
        solver.solve(q, h + 1.0, h + 2.0)
    assert entry.solve(False, None, None, q[:-1], lower, h, None, True) == dense_kernel._STATUS_BAD_SHAPE
    with pytest.raises(ValueError, match="shapes do not match"):
        solver.solve(q[:-1], lower, h)
    with pytest.raises(TypeError, match="8 arguments"):
        entry.solve(q, lower, h)
    for args in ((q.tolist(), lower, h), (q.astype(">f8"), lower, h)):  # the same values, not plain
        _same(solver.solve(*args), ref)
    np.testing.assert_array_equal(solve_qp(P, q, G, lower, h), ref.u)


def test_a_kernel_that_raises_hands_the_call_back_and_numbas_entry_raises_it():
    """_solve_c catches what the kernel raises (a C caller cannot receive it) and returns STATUS_RAISED: here a
    solver's buffers made inconsistent (its n doubled: the kernel's reshape of them fails)."""
    solver = DenseSolver(np.eye(2), np.eye(2))
    broken_index = solver._index.copy()
    broken_index[0] = 4
    entry = dense._entry.Entry(solver._consts.copy(), broken_index, solver._max_iter, solver.tol,
                               dense_kernel._solve_c.address, Solution)
    p, lb, ub = np.zeros(2), -np.ones(2), np.ones(2)
    assert entry.solve(False, None, None, p, lb, ub, None, True) == dense_kernel.STATUS_RAISED
    with pytest.raises(ValueError):
        dense_kernel._solve(solver._consts.copy(), broken_index, False, np.empty((0, 0)), np.empty((0, 0)), p, lb, ub,
                            np.empty(0), np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64), 10, True,
                            solver.tol, True, np.empty(4), np.empty(8, dtype=np.int64))


def test_the_answers_own_their_memory_and_no_reference_leaks():
    seq = lipm.sagittal_walk()
    P, q, rows, lo, hi, _ = dense._stacked(seq.problem(6))
    solver = DenseSolver(P, rows)
    warm = solver.solve(q, lo, hi)
    assert warm.active.size >= 1
    arguments = (P, rows, q, lo, hi, warm, warm.active, warm.sides)
    before = [sys.getrefcount(x) for x in arguments]
    answers = [solver._entry.solve(True, P, rows, q, lo, hi, warm, True) for _ in range(200)]
    assert [sys.getrefcount(x) for x in arguments] == before
    int_rows = Solution(warm.u.copy(), warm.active.astype(np.int32), warm.sides.copy(), 0, 0)  # read, not plain
    rows_before = [sys.getrefcount(x) for x in (int_rows.active, int_rows.sides)]
    for _ in range(200):  # the calls left to numba's entry, and the kernel's failures
        assert solver._entry.solve(True, P, rows, q, lo, hi, int_rows, True) == NOT_PLAIN
        assert solver._entry.solve(True, P, rows, q, hi + 1.0, hi + 2.0, warm, True) == STATUS_INFEASIBLE
        assert solver._entry.solve(True, P + 1.0, rows, q, lo, hi, warm, True) == dense_kernel._STATUS_OTHER_MATRICES
    assert [sys.getrefcount(x) for x in arguments] == before
    assert [sys.getrefcount(x) for x in (int_rows.active, int_rows.sides)] == rows_before
    first, second = answers[0], answers[1]
    for name in ("u", "active", "sides", "multipliers"):
        a, b = getattr(first, name), getattr(second, name)
        assert a.flags.owndata and a.flags.writeable and a.flags.c_contiguous
        assert not np.shares_memory(a, b)
    u = first.u.copy()
    solver.solve(q * 2.0, lo, hi)
    np.testing.assert_array_equal(first.u, u)  # a later solve writes no earlier answer
    held = sys.getrefcount(first.u)  # (outside the assert: pytest's rewriting keeps its operands)
    assert held == 2  # by the Solution only, and getrefcount's argument
    assert pickle.loads(pickle.dumps(first)).u.tobytes() == first.u.tobytes()


def test_the_entry_refuses_what_it_cannot_use():
    solver = DenseSolver(np.eye(2), np.eye(2))
    args = [solver._consts, solver._index, solver._max_iter, solver.tol, dense_kernel._solve_c.address, Solution]
    frozen = solver._consts.copy()
    frozen.flags.writeable = False
    no_variables = solver._index.copy()
    no_variables[0] = 0

    class Plain:
        u = active = sides = iterations = status = multipliers = None

    for i, bad, error in ((0, frozen, TypeError), (1, solver._index.astype(np.int32), TypeError),
                          (1, no_variables, ValueError), (4, 0, ValueError), (5, Plain, TypeError)):
        with pytest.raises(error):
            dense._entry.Entry(*args[:i], bad, *args[i + 1:])
    with pytest.raises(TypeError, match="already initialised"):
        solver._entry.__init__(*args)
    with pytest.raises(RuntimeError, match="not initialised"):
        dense._entry.Entry.__new__(dense._entry.Entry).solve(False, None, None, np.zeros(2), -np.ones(2),
                                                              np.ones(2), None, True)
    with pytest.raises(RuntimeError, match="not initialised"):
        dense._entry.SolveQP.__new__(dense._entry.SolveQP)(np.eye(2), np.zeros(2), np.eye(2), -np.ones(2),
                                                           np.ones(2))
    with pytest.raises(AttributeError):
        solver.tol = 1e-3  # the C entry keeps the tolerance it was made with


def test_a_pickled_or_copied_solver_makes_its_own_entry():
    seq = lipm.sagittal_walk()
    P, q, rows, lo, hi, _ = dense._stacked(seq.problem(6))
    solver = DenseSolver(P, rows)
    ref = solver.solve(q, lo, hi)
    for twin in (pickle.loads(pickle.dumps(solver)), copy.deepcopy(solver)):
        assert twin._entry is not None and twin._entry is not solver._entry
        _same(twin.solve(q, lo, hi), ref)
        twin._consts[-1] = np.nan  # its buffers are its own: the original's scratch is untouched
        _same(solver.solve(q, lo, hi), ref)


def test_solve_qp_from_c_answers_as_the_python_function(monkeypatch):
    """solve_qp's plain calls are answered in C (SolveQP); every other call goes to the Python function with the
    same arguments: the same answers, the same errors, the same cache."""
    monkeypatch.setattr(dense, "_SOLVERS", [])
    assert type(solve_qp) is dense._entry.SolveQP and solve_qp.__wrapped__ is dense._solve_qp_python
    assert solve_qp.__name__ == "solve_qp" and "PLDP" in solve_qp.__doc__
    seq = lipm.planar_walk(count=8)
    lower = np.full(seq.h.shape[1], -np.inf)
    python = dense._solve_qp_python
    previous = None
    for k in range(len(seq)):
        P, q, G, h = seq.P[k], seq.q[k], seq.G[k], seq.h[k]
        for kwargs in ({}, {"warm_start": previous}, {"exact": False}, {"max_iter": 3}, {"exact": np.True_},
                       {"warm_start": None if previous is None else previous.u}):
            for whole in ({}, {"return_solution": True}, {"return_solution": 1}):
                a, b = solve_qp(P, q, G, lower, h, **kwargs, **whole), python(P, q, G, lower, h, **kwargs, **whole)
                if whole:
                    _same(a, b)
                else:
                    assert a.tobytes() == b.tobytes()
        previous = solve_qp(P, q, G, lower, h, warm_start=previous, return_solution=True)
    matrices = len({(seq.P[k].tobytes(), seq.G[k].tobytes()) for k in range(len(seq))})
    assert len(dense._SOLVERS) == matrices  # a solver for each (Q, A), none made twice
    other = np.eye(2), np.zeros(2), np.eye(2), -np.ones(2), np.ones(2)
    np.testing.assert_array_equal(solve_qp(*other), np.zeros(2))
    assert len(dense._SOLVERS) == min(matrices + 1, dense._CACHE_SIZE)
    assert dense._SOLVERS[0].matches(np.eye(2), np.eye(2))
    monkeypatch.setattr(dense, "_SOLVERS", [])  # a replaced cache is the one read
    np.testing.assert_array_equal(solve_qp(*other), np.zeros(2))
    assert len(dense._SOLVERS) == 1
    with pytest.raises(TypeError, match="warm"):
        solve_qp(*other, warm=None)
    with pytest.raises(TypeError):
        solve_qp(*other[:4])
    with pytest.raises(InfeasibleQPError):
        solve_qp(np.eye(2), np.zeros(2), np.eye(2), np.ones(2) * 2, np.ones(2), warm_start=None)
    with pytest.raises(ValueError, match="exact must be True or False"):
        solve_qp(*other, exact=None)
    np.testing.assert_array_equal(solve_qp(*other, **{"".join(["ex", "act"]): True}), np.zeros(2))  # not interned


def test_solve_qp_answers_its_plain_calls_in_c_and_leaks_nothing(monkeypatch):
    """A SolveQP whose fallback records its calls: the plain calls never reach it, the others always do (with the
    same arguments); the arguments' reference counts are unchanged after many calls of each kind."""
    monkeypatch.setattr(dense, "_SOLVERS", [])
    seen = []

    def spy(*args, **kwargs):
        seen.append(sorted(kwargs))  # the keywords only: holding the arguments would change their counts
        return dense._solve_qp_python(*args, **kwargs)

    fast = dense._entry.SolveQP(spy, vars(dense))
    seq = lipm.sagittal_walk()
    P, q, rows, lo, hi, _ = dense._stacked(seq.problem(6))
    warm = fast(P, q, rows, lo, hi, return_solution=True)  # the first call of a (Q, A): no solver yet
    assert len(seen) == 1 and isinstance(warm, Solution)
    arguments = (P, q, rows, lo, hi, warm, warm.active, warm.sides)
    before = [sys.getrefcount(x) for x in arguments]
    for _ in range(200):
        fast(P, q, rows, lo, hi, warm_start=warm)
        fast(P, q, rows, lo, hi, warm_start=warm, exact=False, return_solution=True)
    assert len(seen) == 1 and [sys.getrefcount(x) for x in arguments] == before
    for _ in range(50):
        fast(P, q, rows, lo, hi, warm_start=warm, max_iter=5)
        fast(P, q, rows, lo, hi, warm_start=warm.u)
        with pytest.raises(InfeasibleQPError):
            fast(P, q, rows, hi + 1.0, hi + 2.0)
    assert len(seen) == 151 and seen[-3] == ["max_iter", "warm_start"]
    assert [sys.getrefcount(x) for x in arguments] == before


def test_solve_qp_pickles_copies_and_shows_its_signature():
    assert pickle.loads(pickle.dumps(solve_qp)) is solve_qp
    assert copy.copy(solve_qp) is solve_qp and copy.deepcopy(solve_qp) is solve_qp
    assert solve_qp.__module__ == "pipeline.mpc.dense" and solve_qp.__qualname__ == "solve_qp"
    assert list(inspect.signature(solve_qp).parameters) == ["Q", "p", "A", "lb", "ub", "warm_start", "max_iter",
                                                            "exact", "return_solution"]


def test_a_build_of_another_version_is_not_used():
    """A stale build (another VERSION or call descriptor) would be called with other arguments: refused, with a
    warning, and the solver falls back to numba's entry."""
    assert dense._usable_entry(dense._entry) is dense._entry
    assert dense._usable_entry(None) is None
    for fake in (types.SimpleNamespace(VERSION=dense.ENTRY_VERSION - 1, DESCRIPTOR_FIELDS=dense.DESCRIPTOR_FIELDS),
                 types.SimpleNamespace(VERSION=dense.ENTRY_VERSION, DESCRIPTOR_FIELDS=dense.DESCRIPTOR_FIELDS[:-1]),
                 types.SimpleNamespace(DESCRIPTOR_FIELDS=dense.DESCRIPTOR_FIELDS)):
        with pytest.warns(RuntimeWarning, match="another version"):
            assert dense._usable_entry(fake) is None
