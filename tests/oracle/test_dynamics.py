"""Multi-body ZMP against an independent centroidal computation; polygons; finite differences."""

import numpy as np
import pinocchio as pin

from pipeline.gait.walk import walk_step
from pipeline.oracle import dynamics as D


def test_static_zmp_is_the_com_projection(robot):
    q = np.tile(robot.reference_configuration(), (5, 1))
    zmp, fz = D.multibody_zmp(robot.model, q, np.zeros((5, 18)), np.zeros((5, 18)))
    com = pin.centerOfMass(robot.model, robot.model.createData(), q[0])
    np.testing.assert_allclose(zmp, np.broadcast_to(com[:2], zmp.shape), atol=1e-12)
    np.testing.assert_allclose(fz, robot.mass * 9.81, rtol=1e-9)


def test_multibody_zmp_matches_centroidal_dynamics(robot):
    """ZMP = c - z_c c_ddot / (g + z_c_ddot) - (ez x L_dot) / (m (g + z_c_ddot)), from Pinocchio's centroidal
    momentum."""
    traj = walk_step([0.0, 0.17, 0.2, 0.25])
    dt = traj.params.control_period
    v, a = D.finite_difference_derivatives(traj.q, dt)
    zmp, _ = D.multibody_zmp(robot.model, traj.q, v, a)
    model, data = robot.model, robot.model.createData()
    com = np.array([pin.centerOfMass(model, data, q) for q in traj.q])
    ang = np.array([pin.computeCentroidalMomentum(model, data, q, vk).angular for q, vk in zip(traj.q, v)])
    cdd = np.gradient(np.gradient(com, dt, axis=0), dt, axis=0)
    ldot = np.gradient(ang, dt, axis=0)
    g = 9.81 + cdd[:, 2]
    expected = np.stack([com[:, 0] - com[:, 2] * cdd[:, 0] / g - ldot[:, 1] / (robot.mass * g),
                         com[:, 1] - com[:, 2] * cdd[:, 1] / g + ldot[:, 0] / (robot.mass * g)], 1)
    inner = slice(3, -3)  # one-sided differences at the ends differ at first order
    np.testing.assert_allclose(zmp[inner], expected[inner], atol=5e-5)
    # It is not the cart-table ZMP: the swinging leg moves it by millimetres.
    assert 1e-3 < np.abs(zmp - traj.zmp_planned).max() < 0.05


def test_finite_differences_of_a_known_motion():
    t = np.arange(200) * 0.005
    q = np.zeros((200, 19))
    q[:, 6] = 1.0
    q[:, 0] = np.sin(t)
    q[:, 7] = t**2
    half = 0.5 * 0.3 * t  # base yaw 0.3 t: quaternion (0, 0, sin, cos)
    q[:, 5], q[:, 6] = np.sin(half), np.cos(half)
    v, a = D.finite_difference_derivatives(q, 0.005)
    inner = slice(2, -2)
    yaw = 0.3 * t
    np.testing.assert_allclose(v[inner, 0], (np.cos(t) * np.cos(yaw))[inner], atol=1e-4)  # in the base frame
    np.testing.assert_allclose(v[inner, 5], 0.3, atol=1e-6)
    np.testing.assert_allclose(v[inner, 6], (2 * t)[inner], atol=1e-9)
    np.testing.assert_allclose(a[3:-3, 6], 2.0, atol=1e-6)


def test_signed_distance_to_polygon():
    square = D.convex_polygon(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], dtype=float))
    assert len(square) == 4
    pts = np.array([[0.5, 0.5], [0.9, 0.5], [2.0, 0.5], [2.0, 2.0], [0.5, -0.25], [np.nan, 0]])
    d = D.signed_distance_to_polygon(pts, square)
    np.testing.assert_allclose(d[:5], [0.5, 0.1, -1.0, -np.sqrt(2), -0.25])
    assert np.isnan(d[5])


def test_convex_polygon_is_scipys_hull():
    """The compiled monotone chain against scipy's Qhull on random and degenerate point sets: the same vertices,
    counter-clockwise from the lowest-x (then lowest-y) one; fewer than 3 non-collinear points are refused."""
    import pytest
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(12)
    for trial in range(500):
        points = rng.normal(size=(int(rng.integers(3, 14)), 2))
        if trial % 3 == 0:  # two sole rectangles, as the support polygons are
            points = np.vstack([D.sole_corners(np.zeros(2), (-0.1, 0.12), (-0.07, 0.07)),
                                D.sole_corners(rng.normal(size=2) * 0.2, (-0.1, 0.12), (-0.07, 0.07))])
        ours = D.convex_polygon(points)
        hull = points[ConvexHull(points).vertices]  # counter-clockwise in 2-D
        start = np.lexsort((hull[:, 1], hull[:, 0]))[0]
        np.testing.assert_array_equal(ours, np.roll(hull, -start, axis=0))
    with pytest.raises(ValueError, match="no area"):
        D.convex_polygon(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))


def test_compiled_base_rotations_equal_the_array_formula():
    """quat_to_rot's compiled path for (n, 4) quaternions against its numpy path (other shapes), to the bit, and
    against Pinocchio's quaternion to rotation."""
    from pipeline.robot.kinematics import quat_to_rot

    q = np.random.default_rng(2).normal(size=(300, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    np.testing.assert_array_equal(quat_to_rot(q), quat_to_rot(q[None])[0])
    for k in range(0, 300, 37):
        np.testing.assert_allclose(quat_to_rot(q)[k], pin.Quaternion(q[k]).toRotationMatrix(), atol=1e-14)


def test_sole_corners_turn_about_the_sole_frame():
    # a corner (x, y) of the sole frame turned by yaw about the frame's origin, as complex numbers
    yaw, center = 0.3, np.array([0.1, 0.2])
    got = D.sole_corners(center, (-0.108, 0.097), (-0.062, 0.062), yaw)
    local = np.array([-0.108 - 0.062j, 0.097 - 0.062j, 0.097 + 0.062j, -0.108 + 0.062j]) * np.exp(1j * yaw)
    np.testing.assert_allclose(got, np.column_stack([local.real, local.imag]) + center, atol=1e-15)
    flat = D.sole_corners(center, (-0.108, 0.097), (-0.062, 0.062))
    np.testing.assert_array_equal(D.sole_corners(center, (-0.108, 0.097), (-0.062, 0.062), 0.0), flat)
