"""Turning steps (#15): the swing sole's yaw walked on Talos, checked with Pinocchio directly.

Expected values come from the request (landing pose), from the minimum-jerk profile's closed form (its peak rate
15/8 of the mean rate at mid-swing, zero rate at lift-off and touch-down) and from the waist rule (the mean of the
two soles' yaws), never from the code under test.
"""

import numpy as np
import pinocchio as pin
import pytest

from pipeline.gait.footsteps import Phase
from pipeline.gait.walk import walk_step
from pipeline.params import GaitParams

TURNING = [[0.0, 0.17, 0.1, 0.2, 0.2, 0.35], [-0.05, 0.2, -0.2, 0.15, 0.22, -0.3]]


def sole_poses(robot, q, frame):
    """(n, 3) world (x, y, yaw) of ``frame`` and (n,) its tilt (rad from vertical), by Pinocchio's own FK."""
    model, data = robot.model, robot.model.createData()
    out, tilt = np.empty((q.shape[0], 3)), np.empty(q.shape[0])
    for k in range(q.shape[0]):
        pin.framesForwardKinematics(model, data, q[k])
        placement = data.oMf[frame]
        rot = placement.rotation
        out[k] = (*placement.translation[:2], np.arctan2(rot[1, 0], rot[0, 0]))
        tilt[k] = np.arccos(np.clip(rot[2, 2], -1.0, 1.0))
    return out, tilt


@pytest.mark.parametrize("step", TURNING)
def test_turning_step_lands_where_asked_within_1_mm_and_1_mrad(robot, step):
    traj = walk_step(step)
    assert traj.ik_converged
    left, tilt = sole_poses(robot, traj.q, robot.left_sole_frame)
    right, _ = sole_poses(robot, traj.q, robot.right_sole_frame)
    for tick, (x, y, yaw) in ((0, step[:3]), (-1, step[3:])):
        assert np.hypot(left[tick, 0] - x, left[tick, 1] - y) < 1e-3
        assert abs(left[tick, 2] - yaw) < 1e-3
    assert tilt.max() < 1e-6  # flat soles throughout
    np.testing.assert_allclose(right, 0.0, atol=1e-6)  # the support sole stays at the origin, yaw 0
    model = robot.model
    assert np.all(traj.q[:, 7:] >= model.lowerPositionLimit[7:])
    assert np.all(traj.q[:, 7:] <= model.upperPositionLimit[7:])


def test_the_swing_yaw_is_minimum_jerk_and_the_waist_follows_the_mean_yaw(robot):
    step = TURNING[0]
    params = GaitParams()
    traj = walk_step(step, params)
    left, _ = sole_poses(robot, traj.q, robot.left_sole_frame)
    dt = params.control_period
    rate = np.gradient(left[:, 2], dt)
    swing = np.flatnonzero(traj.phase == Phase.SWING)
    mean_rate = (step[5] - step[2]) / params.single_support
    assert abs(rate[swing].max() - 15 / 8 * mean_rate) < 0.01 * abs(mean_rate)  # min-jerk peak at mid-swing
    # Lift-off and touch-down: zero rate. The central difference at the phase's first or last tick spans at most 3
    # ticks of the quintic's cubic start, 10 s^3: at most |dtheta| 10 (3 dt / T)^3 / (2 dt) (5 % of a flat start).
    edge_bound = abs(step[5] - step[2]) * 10 * (3 * dt / params.single_support) ** 3 / (2 * dt)
    for edge in (swing[0], swing[-1]):
        assert abs(rate[edge]) < edge_bound < 0.01 * abs(mean_rate)
    still = traj.phase != Phase.SWING  # and neither neighbour swings: the sole stands turned
    still[1:] &= traj.phase[:-1] != Phase.SWING
    still[:-1] &= traj.phase[1:] != Phase.SWING
    assert np.abs(rate[still]).max() < 1e-9
    quat = traj.q[:, 3:7]  # x y z w
    waist = np.array([pin.Quaternion(w, x, y, z).matrix() for x, y, z, w in quat])
    waist_yaw = np.arctan2(waist[:, 1, 0], waist[:, 0, 0])
    np.testing.assert_allclose(waist_yaw, 0.5 * (left[:, 2] + 0.0), atol=1e-9)  # right sole's yaw is 0
    np.testing.assert_allclose(waist[:, 2, 2], 1.0, atol=1e-12)  # upright


def test_a_turning_step_without_yaw_is_the_step_without_yaw_to_the_bit():
    flat = walk_step([0.0, 0.17, 0.2, 0.17])
    turning = walk_step([0.0, 0.17, 0.0, 0.2, 0.17, 0.0])
    for name in ("q", "com", "zmp_ref", "left_sole", "ik_residual", "sole_orientation_error"):
        np.testing.assert_array_equal(getattr(turning, name), getattr(flat, name))
    assert turning.left_yaw_planned is None and turning.base_yaw is None


def test_bad_turning_steps_are_refused():
    with pytest.raises(ValueError, match="6"):
        walk_step([0.0, 0.17, 0.1, 0.2, 0.2])
    with pytest.raises(ValueError, match="theta_e"):
        walk_step([0.0, 0.17, 0.1, 0.2, 0.2, np.nan])


