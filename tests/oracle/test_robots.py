"""Every shipped robot walks a nominal step for real and refuses the steps it cannot make, checked with Pinocchio
directly (#14): landing pose from Pinocchio's frame placements, joint limits on q, the multi-body ZMP from
``pinocchio.rnea`` inside the support polygon (scipy's hull), a step across the support leg infeasible by collision,
a step beyond the leg's reach infeasible."""

import numpy as np
import pinocchio as pin
import pytest

from pipeline.gait.footsteps import Phase
from pipeline.gait.walk import walk_step
from pipeline.oracle import dynamics
from pipeline.oracle.feasibility import evaluate
from pipeline.params import TERM_NAMES
from pipeline.robot.model import load_robot
from tests.oracle.test_feasibility_independent import polygon_distance, preset_params

T = {name: i for i, name in enumerate(TERM_NAMES)}
# nominal step, a step across the support leg, a step beyond the reach of the leg, per robot (m; feet start
# under the hips: Talos 0.17 m apart, Romeo 0.192 m; G1 0.18 m, narrower than its straight legs' 0.237 m)
STEPS = {
    "talos": ([0.0, 0.17, 0.2, 0.17], [0.0, 0.17, 0.05, -0.12], [0.0, 0.17, 0.45, 0.17]),
    "romeo": ([0.0, 0.192, 0.15, 0.192], [0.0, 0.192, 0.05, -0.12], [0.0, 0.192, 0.376, 0.192]),
    "g1": ([0.0, 0.18, 0.15, 0.18], [0.0, 0.18, 0.05, -0.12], [0.0, 0.18, 0.384, 0.18]),
}


@pytest.mark.parametrize("robot_name", sorted(STEPS))
def test_a_nominal_step_lands_within_limits_and_balanced(robot_name):
    robot = load_robot(robot_name)
    gait, _ = preset_params(robot_name)
    step = np.array(STEPS[robot_name][0])
    traj = walk_step(step, gait, robot_name)
    model, data = robot.model, robot.model.createData()
    q = traj.q
    # the left sole lands where asked, flat, and the right one never moves
    pin.framesForwardKinematics(model, data, q[-1])
    assert np.linalg.norm(data.oMf[robot.left_sole_frame].translation - [*step[2:], 0.0]) < 1e-3
    assert np.linalg.norm(pin.log3(data.oMf[robot.left_sole_frame].rotation)) < 1e-3
    assert np.linalg.norm(data.oMf[robot.right_sole_frame].translation) < 1e-6
    # joint limits
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    assert np.all(q[:, 7:] >= lo) and np.all(q[:, 7:] <= hi)
    # multi-body ZMP from the base wrench of RNEA, inside the support polygon of every tick
    v, a = dynamics.finite_difference_derivatives(q, gait.control_period)
    zmp = np.empty((q.shape[0], 2))
    for k in range(q.shape[0]):
        tau = pin.rnea(model, data, q[k], v[k], a[k])
        pin.forwardKinematics(model, data, q[k])
        world = data.oMi[1].act(pin.Force(tau[:6]))
        zmp[k] = (-world.angular[1] / world.linear[2], world.angular[0] / world.linear[2])
    (x0, x1), (y0, y1) = robot.sole_x, robot.sole_y

    def sole(center):
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) + center

    right, start, end = sole([0.0, 0.0]), sole(step[:2]), sole(step[2:])
    for mask, corners in ((traj.phase <= Phase.TRANSFER_IN, np.vstack([right, start])),
                          (traj.phase == Phase.SWING, right),
                          (traj.phase >= Phase.TRANSFER_OUT, np.vstack([right, end]))):
        assert polygon_distance(zmp[mask], corners).min() > 0
    _, oracle = preset_params(robot_name)
    assert evaluate(step, gait, oracle, robot_name).f[0] > 0


@pytest.mark.parametrize("robot_name", sorted(STEPS))
def test_a_step_across_the_support_leg_collides(robot_name):
    gait, oracle = preset_params(robot_name)
    batch = evaluate(STEPS[robot_name][1], gait, oracle, robot_name)
    assert batch.f[0] < 0 and batch.margins[0, T["collision"]] < 0  # the feet interpenetrate


@pytest.mark.parametrize("robot_name", sorted(STEPS))
def test_a_step_beyond_reach_is_infeasible(robot_name):
    robot = load_robot(robot_name)
    gait, oracle = preset_params(robot_name)
    step = STEPS[robot_name][2]
    # farther than the stretched leg reaches from the hip at the reference CoM height
    hip_height = robot.com_height - robot.base_to_com[2] + robot.left.hip[2]
    assert np.hypot(step[2], hip_height - robot.left.ankle_to_sole) > robot.left.thigh + robot.left.shank
    batch = evaluate(step, gait, oracle, robot_name)
    assert batch.f[0] < 0 and batch.terms[0, T["reach"]] < 0
