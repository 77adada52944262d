"""The walking LMPC: prediction matrices against step-by-step integration, constraints, closed loop."""

import numpy as np
import pytest

from pipeline.mpc.lmpc import LMPC, LMPCParams, integrate, prediction_matrices, walk_plan
from pipeline.mpc.solvers.quadprog import quadprog_solve


def test_prediction_matrices_match_integration():
    T, N, h = 0.02, 75, 0.814
    p_zs, p_zu, p_vs, p_vu = prediction_matrices(T, N, h)
    rng = np.random.default_rng(0)
    x0 = rng.normal(size=3)
    jerks = rng.normal(size=N)
    state = np.stack([x0, x0], axis=1)
    zmp, vel = [], []
    for j in jerks:
        state = integrate(state, np.array([j, j]), T)
        zmp.append(state[0, 0] - h / 9.81 * state[2, 0])
        vel.append(state[1, 0])
    np.testing.assert_allclose(p_zs @ x0 + p_zu @ jerks, zmp, atol=1e-12)
    np.testing.assert_allclose(p_vs @ x0 + p_vu @ jerks, vel, atol=1e-12)
    assert np.all(np.diag(p_zu) != 0) and np.allclose(np.triu(p_zu, 1), 0)  # lower triangular, invertible


def test_qp_structure_and_constraints_mean_zmp_in_the_rotated_rectangle():
    prm = LMPCParams()
    mpc = LMPC(prm)
    assert np.all(np.linalg.eigvalsh(mpc.Q) > 0)
    plan = walk_plan("turning", prm)
    state = np.zeros((3, 2))
    state[1] = (0.1, 0.05)
    qp = mpc.qp(state, 3.0, plan)
    n = 2 * prm.horizon
    assert qp.A.shape == (n, n) and qp.lb.shape == (n,)
    # A = D G with two non-zeros per row of D.
    D = np.zeros((n, n))
    for r in range(n):
        D[r, qp.D_index[r]] = qp.D_coef[r]
    np.testing.assert_allclose(qp.A, D @ mpc.G, atol=1e-14)
    # Any u: the predicted ZMPs satisfy the rows iff they lie in the rectangles (checked in the foot frames).
    u = quadprog_solve(mpc.Q, qp.p, qp.A, qp.lb, qp.ub)
    zx = mpc.p_zs @ state[:, 0] + mpc.p_zu @ u[:75]
    zy = mpc.p_zs @ state[:, 1] + mpc.p_zu @ u[75:]
    k = plan.at(3.0 + prm.period * np.arange(1, 76))
    c, s = np.cos(plan.yaw[k]), np.sin(plan.yaw[k])
    dx, dy = zx - plan.center[k, 0], zy - plan.center[k, 1]
    local = np.stack([c * dx + s * dy, -s * dx + c * dy], 1)
    assert np.all(np.abs(local) <= plan.half_size[k] + 1e-9)


@pytest.mark.parametrize("kind", ["straight", "turning", "lateral", "start_stop"])
def test_closed_loop_walks_follow_the_plan(kind):
    prm = LMPCParams()
    mpc = LMPC(prm)
    plan = walk_plan(kind, prm)
    state = np.zeros((3, 2))
    for k in range(500):
        qp = mpc.qp(state, k * prm.period, plan)
        u = quadprog_solve(mpc.Q, qp.p, qp.A, qp.lb, qp.ub)
        state = integrate(state, np.array([u[0], u[75]]), prm.period)
    final = plan.center[plan.at(np.array([10.0]))[0]]
    if kind == "start_stop":
        np.testing.assert_allclose(state[0], final, atol=0.02)  # stopped over the middle of the feet
        np.testing.assert_allclose(state[1], 0.0, atol=0.02)
    else:
        assert np.linalg.norm(state[0] - final) < 0.3  # keeps up with the footsteps


def test_bad_plan():
    with pytest.raises(ValueError, match="unknown walk"):
        walk_plan("moonwalk", LMPCParams())
    with pytest.raises(ValueError, match="horizon"):
        LMPCParams(horizon=0)
