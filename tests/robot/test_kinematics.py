"""Batched kinematics against Pinocchio itself, and the closed-form leg IK against forward kinematics."""

import numpy as np
import pinocchio as pin
import pytest

from pipeline.robot import kinematics as K
from pipeline.robot.model import load_robot


@pytest.fixture(params=["talos", "romeo"], scope="module")
def any_robot(request):
    """Each robot whose legs take the closed-form IK (Romeo's layout checked by load_robot, not assumed)."""
    return load_robot(request.param)


def _random_configurations(robot, rng, n=40, base_rotation=True):
    q = np.tile(robot.q_ref, (n, 1))
    q[:, :3] += rng.normal(0, 0.2, (n, 3))
    if base_rotation:
        quat = rng.normal(size=(n, 4))
        q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    lo, hi = robot.model.lowerPositionLimit[7:], robot.model.upperPositionLimit[7:]
    q[:, 7:] = rng.uniform(lo, hi, (n, 12))
    return q


def test_forward_kinematics_and_com_match_pinocchio(any_robot, rng):
    robot = any_robot
    model, data = robot.model, robot.model.createData()
    q = _random_configurations(robot, rng)
    kin = K.forward_kinematics(model, q)
    com = K.center_of_mass(model, kin)
    waist = max(f for f in range(model.nframes) if model.frames[f].parentJoint == 1)  # a frame on the base
    for frame in (robot.left_sole_frame, robot.right_sole_frame, waist):
        rot, pos = K.frame_placement(model, kin, frame)
        for i in range(q.shape[0]):
            pin.framesForwardKinematics(model, data, q[i])
            np.testing.assert_allclose(pos[i], data.oMf[frame].translation, atol=1e-12)
            np.testing.assert_allclose(rot[i], data.oMf[frame].rotation, atol=1e-12)
    for i in range(q.shape[0]):
        np.testing.assert_allclose(com[i], pin.centerOfMass(model, data, q[i]), atol=1e-12)


def test_leg_ik_inverts_forward_kinematics(any_robot, rng):
    # Walking-range legs: knee bent (away from the straight/folded singularities) and the hip above the ankle
    # in the sole frame, the branch the closed form picks (ankle roll in (-pi/2, pi/2)).
    robot = any_robot
    q = _random_configurations(robot, rng, n=200)
    for leg in (robot.left, robot.right):
        i = leg.q_index
        q[:, i[1]] = rng.uniform(-0.5, 0.5, q.shape[0])
        q[:, i[2]] = rng.uniform(-1.2, 0.5, q.shape[0])
        q[:, i[3]] = rng.uniform(0.05, 2.0, q.shape[0])
        q[:, i[4]] = rng.uniform(-1.2, 0.7, q.shape[0])
    for leg in (robot.left, robot.right):
        i = leg.q_index
        hip_above_ankle = leg.thigh * np.cos(q[:, i[3]] + q[:, i[4]]) + leg.shank * np.cos(q[:, i[4]]) > 0.05
        q = q[hip_above_ankle]
    assert q.shape[0] > 100
    kin = K.forward_kinematics(robot.model, q)
    base_rot = kin.rotation[:, 1]
    for leg, frame in ((robot.left, robot.left_sole_frame), (robot.right, robot.right_sole_frame)):
        rot, pos = K.frame_placement(robot.model, kin, frame)
        joints, overreach = K.leg_ik(leg, q[:, :3], base_rot, pos, rot)
        np.testing.assert_array_equal(overreach, 0.0)
        np.testing.assert_allclose(joints, q[:, leg.q_index], atol=1e-9)


def test_leg_ik_reports_overreach(any_robot):
    robot = any_robot
    n = 3
    base = np.tile(robot.q_ref[:3], (n, 1))
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))
    leg = robot.left
    hip = base + leg.hip
    # Ankle targets straight below the hip at 0.9, 1.0 and 1.2 times the leg length.
    length = leg.thigh + leg.shank
    factors = np.array([0.9, 1.0, 1.2])
    sole = hip.copy()
    sole[:, 2] -= factors * length + leg.ankle_to_sole
    joints, overreach = K.leg_ik(leg, base, eye, sole, eye)
    np.testing.assert_allclose(overreach, np.maximum(factors - 1, 0) * length, atol=1e-12)
    assert joints[2, 3] == 0.0  # knee straight when clamped
    # The reachable one is exactly reached.
    q = np.tile(robot.q_ref, (n, 1))
    q[:, leg.q_index] = joints
    _, pos = K.frame_placement(robot.model, K.forward_kinematics(robot.model, q), robot.left_sole_frame)
    np.testing.assert_allclose(pos[0], sole[0], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(pos[2] - sole[2]), 0.2 * length, atol=1e-12)


def test_rotation_angle_is_accurate_near_identity():
    angles = np.array([0.0, 1e-12, 1e-9, 1e-4, 0.5, 3.0])
    np.testing.assert_allclose(K.rotation_angle(K.rot_z(angles)), angles, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(K.rotation_angle(K.rot_x(angles) @ K.rot_x(-angles)), 0.0, atol=1e-15)
