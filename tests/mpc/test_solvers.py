"""The baseline solver adapters of pipeline.mpc.solvers: one signature, the same answer on a QP solved by hand."""

import numpy as np
import pytest

from pipeline.mpc.solvers.daqp import daqp_solve
from pipeline.mpc.solvers.osqp import osqp_solve
from pipeline.mpc.solvers.proxqp import proxqp_solve, proxqp_solver
from pipeline.mpc.solvers.quadprog import quadprog_solve

# minimise 0.5 |u|^2 - u_1 - u_2 subject to -1 <= u_1 + u_2 <= 1, -3 <= u_1 - u_2 <= 3: unconstrained optimum (1, 1)
# violates the first row; on it, by symmetry, u = (0.5, 0.5) (the multiplier 0.5 >= 0); the second row is inactive.
Q, p = np.eye(2), np.array([-1.0, -1.0])
A, lb, ub = np.array([[1.0, 1.0], [1.0, -1.0]]), np.array([-1.0, -3.0]), np.array([1.0, 3.0])
SOLUTION = np.array([0.5, 0.5])


@pytest.mark.parametrize("solve, tol", [(quadprog_solve, 1e-12), (daqp_solve, 1e-10), (proxqp_solve, 1e-5),
                                        (osqp_solve, 1e-5)])
def test_every_adapter_solves_the_hand_worked_qp(solve, tol):
    np.testing.assert_allclose(solve(Q, p, A, lb, ub), SOLUTION, atol=tol)


def test_quadprog_with_the_factor_and_infeasible_qps():
    np.testing.assert_allclose(quadprog_solve(Q, p, A, lb, ub, factor=np.eye(2)), SOLUTION, atol=1e-12)
    with pytest.raises(ValueError, match="QP infeasible for quadprog"):
        quadprog_solve(Q, p, np.array([[1.0, 0.0], [1.0, 0.0]]), np.array([1.0, -3.0]), np.array([2.0, -2.0]))


def test_warm_proxqp_carries_the_previous_solution():
    solve = proxqp_solver(warm=True)
    assert solve.state == {}
    np.testing.assert_allclose(solve(Q, p, A, lb, ub), SOLUTION, atol=1e-5)
    np.testing.assert_allclose(solve.state["x"], SOLUTION, atol=1e-5)
    np.testing.assert_allclose(solve(Q, p, A, lb, ub), SOLUTION, atol=1e-5)  # from the carried start
