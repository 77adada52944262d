"""The C entry of the general solver (pipeline/mpc/_entry.c): built where a C compiler is, the same answers as
numba's entry to the bit, the calls it does not take left to numba's, no reference leaked."""

import pickle
import shutil
import sys

import numpy as np
import pytest

import pipeline.mpc.dense as dense
from pipeline.mpc import dense_kernel
from pipeline.mpc.dense import DenseSolver, solve_qp
from pipeline.mpc.pldp import STATUS_INFEASIBLE, InfeasibleQPError, Solution
from pipeline.mpc.qpsets import lipm, wip

NOT_PLAIN = -1

pytestmark = pytest.mark.skipif(dense._entry is None and shutil.which("cc") is None,
                                reason="no C compiler: the C entry cannot be built here")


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
        _same(c_solver.solve(q, lo, hi), numba_solver.solve(q, lo, hi))
        warm_c = c_solver.solve(q, lo, hi, warm_start=warm_c)
        warm_numba = numba_solver.solve(q, lo, hi, warm_start=warm_numba)
        _same(warm_c, warm_numba)
        _same(c_solver.solve(q, lo, hi, exact=False), numba_solver.solve(q, lo, hi, exact=False))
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
    assert entry.solve(True, P, G, q, lower, h, None, True) is not None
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
    entry = dense._entry.Entry(solver._consts.copy(), broken_index, 2, solver._cap, solver._max_iter, solver.tol,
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
    args = [solver._consts, solver._index, 2, solver._cap, solver._max_iter, solver.tol,
            dense_kernel._solve_c.address, Solution]
    frozen = solver._consts.copy()
    frozen.flags.writeable = False

    class Plain:
        u = active = sides = iterations = status = multipliers = None

    for i, bad, error in ((0, frozen, TypeError), (1, solver._index.astype(np.int32), TypeError), (2, 0, ValueError),
                          (6, 0, ValueError), (7, Plain, TypeError)):
        with pytest.raises(error):
            dense._entry.Entry(*args[:i], bad, *args[i + 1:])
