"""The closed-form gait IK and the textbook Gauss-Newton IK on Pinocchio Jacobians find the same q."""

import numpy as np

from pipeline.gait.walk import walk_step
from pipeline.params import GaitParams
from pipeline.robot import ik_numeric


def test_gauss_newton_and_closed_form_agree(robot):
    params = GaitParams(ik_tolerance=1e-10, ik_max_iterations=50)
    traj = walk_step([-0.05, 0.2, 0.15, 0.25], params)
    ticks = np.arange(0, traj.t.size, 40)
    q, res, _ = ik_numeric.solve_trajectory(robot, robot.reference_configuration(), traj.left_sole_planned[ticks],
                                            traj.right_sole_planned[ticks], traj.com_planned[ticks], tolerance=1e-10)
    assert res.max() <= 1e-10
    np.testing.assert_allclose(q, traj.q[ticks], atol=1e-7)
