"""The QP formulas of pipeline.mpc.qp on small QPs worked out by hand."""

import numpy as np
import pytest

from pipeline.mpc.qp import active_sides, objective, violation

Q = np.diag([2.0, 4.0])


def test_objective_of_one_qp_and_of_several():
    # 0.5 (2 * 1 + 4 * 4) + (1 * 1 - 1 * 2) = 9 - 1 = 8;  0.5 (2 * 9 + 0) + (0 * 3 + 2 * 0) = 9
    assert objective(Q, np.array([1.0, -1.0]), np.array([1.0, 2.0])) == 8.0
    both = objective(Q, np.array([[1.0, -1.0], [0.0, 2.0]]), np.array([[1.0, 2.0], [3.0, 0.0]]))
    np.testing.assert_array_equal(both, [8.0, 9.0])


def test_objective_refuses_mismatched_shapes():
    with pytest.raises(ValueError, match="objective needs Q"):
        objective(Q, np.zeros((3, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="objective needs Q"):
        objective(np.eye(3), np.zeros(2), np.zeros(2))


def test_active_sides_and_violation():
    A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    lb, ub = np.array([0.0, -1.0, -5.0]), np.array([1.0, 2.0, 5.0])
    # A u = (1, -1, 0): row 0 at its upper bound, row 1 at its lower bound, row 2 inside
    assert active_sides(A, lb, ub, np.array([1.0, -1.0])).tolist() == [1, -1, 0]
    assert active_sides(A, lb, ub, np.array([1.0 + 1e-9, -1.0])).tolist() == [1, -1, 0]  # within the tolerance
    assert active_sides(A, lb, ub, np.array([0.5, 0.5])).tolist() == [0, 0, 0]
    # u = (1.5, -3): row 0 over by 0.5, row 1 under by 2, row 2 inside -> 2; u = (0.5, 0.5) feasible -> 0
    u = np.array([[1.5, -3.0], [0.5, 0.5]])
    np.testing.assert_array_equal(violation(np.stack([A, A]), np.stack([lb, lb]), np.stack([ub, ub]), u), [2.0, 0.0])
